"""The study of the interval T, the orders p and r and the boundary rule (``tvadapt study``).

Modules: :mod:`.gains` (the gains rule that designs one controller per (T, p, r)), :mod:`.design`
(the scenario variants, the axes, each grid point's settings), :mod:`.run` (the sub-studies as
resumable sweeps, the manifest), :mod:`.maps` (the heat maps and the summary). Users:
docs/recommendation.md.
"""

from .design import RULES, VARIANTS, Axes
from .run import study

__all__ = ["study", "Axes", "RULES", "VARIANTS"]
