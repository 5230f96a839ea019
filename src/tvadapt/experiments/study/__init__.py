"""The study of the interval T, the orders p and r and the boundary rule (``tvadapt study``).

Modules: :mod:`._gains` (the gains rule that designs one controller per (T, p, r)), :mod:`._design`
(the scenario variants, the axes, each grid point's settings), :mod:`._run` (the sub-studies as
resumable sweeps, the manifest), :mod:`._maps` (the heat maps and the summary). Users:
docs/recommendation.md.
"""

from ._design import RULES, VARIANTS, Axes, hand_made
from ._run import study

__all__ = ["study", "Axes", "RULES", "VARIANTS", "hand_made"]
