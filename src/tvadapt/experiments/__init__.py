"""Experiments built on many runs: the paper's reproduction and its claims, robustness and margins, the
separation study, the filling arm, the study of T, p, r, parameter sweeps and automatic tuning."""

from .tuning import tune

# every other experiment is the function of the module or package of its name (tvadapt.experiments._robustness.robustness,
# .margins.margins, .separation.separation, .sweep.sweep, .study.study, .reproduce.reproduce; tvadapt.sweep is the
# sweep's): imported here, the functions would hide the modules' names
__all__ = ["tune"]
