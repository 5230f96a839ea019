"""The registry of named controllers: each module below holds its ``FAMILIES``; this list is the one place that names them.

A new controller is one module (its :class:`~tvadapt.controllers._family.Family`, and whatever its data needs) and
its test, listed here once. ``CONTROLLER_NAMES`` keeps this order (the order of every table and figure).
"""

from __future__ import annotations

from .._errors import ScenarioError
from . import _pd_ff as pd_ff
from . import _robust as robust
from . import _slotine_li as slotine_li
from . import _taylor_adaptive as taylor_adaptive
from ._family import Family

MODULES = (taylor_adaptive, robust, slotine_li, pd_ff)
_ORDER = ("taylor-adaptive", "robust", "slotine-li", "slotine-li-bias", "pd-ff", "slotine-li-bias-rate")
FAMILIES: dict[str, Family] = {f.name: f for m in MODULES for f in m.FAMILIES}
CONTROLLER_NAMES: tuple[str, ...] = tuple(sorted(FAMILIES, key=lambda n: _ORDER.index(n) if n in _ORDER else len(_ORDER)))


def family(name: str) -> Family:
    """The named controller's :class:`Family`; an unknown name is a one-line ScenarioError listing the names."""
    try:
        return FAMILIES[name]
    except KeyError:
        raise ScenarioError(f"controller: unknown name {name!r}; allowed: {', '.join(CONTROLLER_NAMES)}") from None


__all__ = ["CONTROLLER_NAMES", "FAMILIES", "Family", "family"]
