"""The paper's equations as plain array functions, compiled into the engine's kernel unchanged.

Modules: :mod:`._taylor` (the Taylor basis, the residue bounds (5), (7), (9), the Taylor shift),
:mod:`._projection` (the smooth projection (14)), :mod:`._law` (the arithmetic of law (10) and the
update (15)-(17)). They import nothing else of tvadapt.
"""

from ._projection import projection_function, smooth_projection
from ._taylor import Sines, derivative_bound_numeric, residue_bound, residue_rate_bound

__all__ = ["residue_bound", "residue_rate_bound", "derivative_bound_numeric", "Sines", "projection_function",
           "smooth_projection"]
