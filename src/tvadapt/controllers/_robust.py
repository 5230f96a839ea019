"""``robust``: the paper's robust controller (22): nothing adapts (Gamma = 0), the estimates fixed at the nominal values,
the robust term from worst-case bounds on the parameter error, its rate and the disturbance."""

from __future__ import annotations

from ._family import Family

ROBUST = Family("robust", "the paper's robust controller (22): nominal estimates, worst-case robust term",
                adaptive=False, robust="worst-case", colour="#d62728",  # red
                paper_figures=(("states", "Fig. 1"), ("torque", "Fig. 3")))
FAMILIES = (ROBUST,)
