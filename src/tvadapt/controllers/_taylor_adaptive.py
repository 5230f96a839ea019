"""``taylor-adaptive``: the paper's controller, (10) and (15)-(17): orders p_j and r, the interval T with its boundary
rule, the robust term from the residue bounds (5), (7), (9)."""

from __future__ import annotations

from ._family import Family

TAYLOR_ADAPTIVE = Family("taylor-adaptive", "the paper's law (10), (15)-(17): piecewise Taylor estimates on intervals T, "
                         "robust term (5)-(9)", adaptive=True, taylor_orders=True, intervals=True, robust="taylor",
                         colour="#1f77b4",  # blue
                         paper_figures=(("states", "Fig. 4"), ("torque", "Fig. 5")))
FAMILIES = (TAYLOR_ADAPTIVE,)
