"""Controllers: one law (10), many data. :mod:`._registry` names them (one module per family: :mod:`._taylor_adaptive`,
:mod:`._robust`, :mod:`._slotine_li`, :mod:`._pd_ff`), :mod:`._build` makes the :class:`.Design` of one from a
scenario, :mod:`._lyapunov` evaluates V (18) along a run."""

from ._build import build_design, effective_gains
from ._design import ControllerState, Design, init_state
from ._family import Family
from ._registry import CONTROLLER_NAMES, controller_names, family, register_family

__all__ = ["CONTROLLER_NAMES", "controller_names", "family", "register_family", "Family", "build_design", "effective_gains",
           "Design", "ControllerState", "init_state"]
