"""Controllers: one law (10), many data. :mod:`.registry` names them (one module per family: :mod:`.taylor_adaptive`,
:mod:`.robust`, :mod:`.slotine_li`, :mod:`.pd_ff`), :mod:`.build` makes the :class:`~.design.Design` of one from a
scenario, :mod:`.lyapunov` evaluates V (18) along a run."""

from .build import build_design, effective_gains
from .design import ControllerState, Design, init_state
from .family import Family
from .registry import CONTROLLER_NAMES, family

__all__ = ["CONTROLLER_NAMES", "family", "Family", "build_design", "effective_gains", "Design", "ControllerState",
           "init_state"]
