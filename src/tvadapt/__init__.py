"""tvadapt: adaptive control of mechanical systems with time-varying parameters and disturbances.

The public API::

    import tvadapt
    sc = tvadapt.scenario("paper-single-link")      # or a path to a scenario TOML file
    result = tvadapt.simulate(sc)                   # the sampled-data closed loop
    result.metrics(); result.plot(); result.to_netcdf("run.nc")
    ctrl = tvadapt.make_controller(sc)              # for your own real-time loop
    tau = ctrl.step(t, q, dq)
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("tvadapt")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0+src"

from .api import Controller, make_controller
from .design import design  # noqa: E402 - the function shadows the subpackage's name, as sweep does
from .errors import ScenarioError
from .report import report  # noqa: E402 - the function shadows the subpackage's name, as sweep does
from .scenarios import CONTROLLER_NAMES, Scenario, builtin_names, scenario
from .simulate import simulate
from .sweep import sweep  # noqa: E402 - after simulate: the function shadows the subpackage's name on purpose
from .tuning import tune  # the package is tvadapt.tuning, so the function shadows nothing

__all__ = ["scenario", "simulate", "make_controller", "Controller", "Scenario", "ScenarioError",
           "CONTROLLER_NAMES", "builtin_names", "sweep", "report", "tune", "design", "__version__"]
