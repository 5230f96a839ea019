"""Experiments built on many runs: the paper's reproduction and its claims, robustness and margins, the
separation study, the filling arm, the study of T, p, r, parameter sweeps and automatic tuning."""

from .margins import margins
from .robustness import robustness
from .separation import separation
from .tuning import tune

# the sweep and the study are the functions of their packages (tvadapt.experiments.sweep.sweep, .study.study; also
# tvadapt.sweep): imported here, they would hide the packages' names; tvadapt.experiments.reproduce.reproduce is a
# layer above (it ends with the report of its folder, docs/architecture.md)
__all__ = ["robustness", "margins", "separation", "tune"]
