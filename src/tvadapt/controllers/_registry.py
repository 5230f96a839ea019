"""The registry of named controllers: each module below holds its ``FAMILIES``; this list is the one place that names them.

A new controller is one module (its :class:`~tvadapt.controllers._family.Family`, and whatever its data needs) and
its test, listed here once; a user's own family is registered with :func:`register_family` (or passed as it is
wherever a controller is named: :func:`family` returns it). ``CONTROLLER_NAMES`` (the built-in controllers) keeps
this order, the order of every table and figure; :func:`controller_names` adds the registered ones after them.
"""

from __future__ import annotations

from .._errors import ScenarioError
from .._palette import set_style
from . import _pd_ff as pd_ff
from . import _robust as robust
from . import _slotine_li as slotine_li
from . import _taylor_adaptive as taylor_adaptive
from ._family import Family

MODULES = (taylor_adaptive, robust, slotine_li, pd_ff)
# the order of the tables and figures (a module's families not listed here come after these, in the modules' order)
_ORDER = (taylor_adaptive.TAYLOR_ADAPTIVE, robust.ROBUST, slotine_li.SLOTINE_LI, slotine_li.SLOTINE_LI_BIAS, pd_ff.PD_FF,
          slotine_li.SLOTINE_LI_BIAS_RATE)
_BUILTIN = sorted((f for m in MODULES for f in m.FAMILIES), key=lambda f: _ORDER.index(f) if f in _ORDER else len(_ORDER))
FAMILIES: dict[str, Family] = {f.name: f for f in _BUILTIN}  # the built-in families, then the registered ones
CONTROLLER_NAMES: tuple[str, ...] = tuple(FAMILIES)
for _f in _BUILTIN:
    set_style(_f.name, _f.colour, _f.paper_figures)


def family(name: str | Family) -> Family:
    """The :class:`Family` of controller ``name`` (a registered name, or a Family, returned as it is); an unknown name
    is a one-line ScenarioError listing the names."""
    if isinstance(name, Family):
        return name
    try:
        return FAMILIES[name]
    except (KeyError, TypeError):
        raise ScenarioError(f"controller: unknown name {name!r}; allowed: {', '.join(FAMILIES)}") from None


def controller_names() -> tuple[str, ...]:
    """Every controller a scenario may name: the built-in ones (``CONTROLLER_NAMES``), then the registered ones."""
    return tuple(FAMILIES)


def register_family(fam: Family, replace: bool = False) -> None:
    """Make ``fam`` a controller a scenario, ``simulate``, ``tvadapt design`` and the figures know by its name.

    Its name may not be a built-in controller's; a name registered before is refused unless ``replace``. The family's
    choices are all its data (:class:`Family`): ``build_design`` makes its :class:`~tvadapt.controllers.Design`
    from them, and ``tvadapt design`` designs its gains from the same choices."""
    if not isinstance(fam, Family):
        raise ValueError(f"register_family: needs a tvadapt.controllers.Family, got {type(fam).__name__}")
    if not isinstance(fam.name, str) or not fam.name or fam.name != fam.name.strip() or "," in fam.name:
        raise ValueError(f"register_family: name must be a non-empty string without commas or surrounding spaces, got {fam.name!r}")
    if fam.name in CONTROLLER_NAMES:
        raise ValueError(f"register_family: {fam.name!r} is a built-in controller")
    if fam.name in FAMILIES and not replace:
        raise ValueError(f"register_family: a controller {fam.name!r} is already registered (replace=True to replace it)")
    FAMILIES[fam.name] = fam
    set_style(fam.name, fam.colour, fam.paper_figures)


__all__ = ["CONTROLLER_NAMES", "FAMILIES", "Family", "controller_names", "family", "register_family"]
