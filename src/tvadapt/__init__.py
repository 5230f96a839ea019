"""tvadapt: adaptive control of mechanical systems with time-varying parameters and disturbances.

The public API::

    import tvadapt
    sc = tvadapt.scenario("paper-single-link")      # or a path to a scenario TOML file
    result = tvadapt.simulate(sc)                   # the sampled-data closed loop
    result.metrics(); result.plot(); result.to_netcdf("run.nc")
    ctrl = tvadapt.make_controller(sc)              # for your own real-time loop
    tau = ctrl.step(t, q, dq)
"""

from ._errors import ScenarioError
from ._version import __version__
from .controllers._registry import CONTROLLER_NAMES
from .experiments.design import design  # tvadapt design: the function (the package is tvadapt.experiments.design)
from .experiments.sweep import sweep  # noqa: E402 - after simulate: the function shadows the subpackage's name on purpose
from .experiments.tuning import tune  # the package is tvadapt.experiments.tuning, so the function shadows nothing
from .output.report import report  # noqa: E402 - the function shadows the subpackage's name, as sweep does
from .scenarios import Scenario, builtin_names, scenario, scenario_for
from .simulation._loop import simulate
from .simulation._realtime import Controller, make_controller
from .simulation._result import Result, load_result

__all__ = ["scenario", "simulate", "make_controller", "Controller", "Scenario", "ScenarioError", "Result",
           "load_result", "CONTROLLER_NAMES", "builtin_names", "scenario_for", "sweep", "report", "tune", "design",
           "__version__"]
