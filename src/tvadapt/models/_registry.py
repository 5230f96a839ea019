"""The registry of mechanical models by name: ``get_model(name)``, ``register_model(name, model)``.

``MODELS`` maps a name to a factory (a class, or a function) returning the model; a factory may be lazy
(called on first use, its model kept).
"""

from __future__ import annotations

from collections.abc import Callable

from ._base import MechanicalModel
from ._single_link import SingleLink
from ._two_link import TwoLink

MODELS: dict[str, Callable[[], MechanicalModel]] = {"single-link": SingleLink, "two-link": TwoLink}
_INSTANCES: dict[str, MechanicalModel] = {}


def register_model(name: str, model: MechanicalModel | Callable[[], MechanicalModel], replace: bool = True) -> None:
    """Make ``get_model(name)`` return ``model`` (an instance, or a factory called on first use)."""
    if not isinstance(name, str) or not name:
        raise ValueError("register_model: name must be a non-empty string")
    if name in ("single-link", "two-link"):
        raise ValueError(f"register_model: {name!r} is a built-in model")
    if not replace and name in MODELS:
        raise ValueError(f"register_model: a model {name!r} is already registered")
    _INSTANCES.pop(name, None)
    if isinstance(model, MechanicalModel):
        _INSTANCES[name] = model
        MODELS[name] = lambda: _INSTANCES[name]
    else:
        def factory(make=model, name=name):
            if name not in _INSTANCES:
                _INSTANCES[name] = make()
            return _INSTANCES[name]
        MODELS[name] = factory


def get_model(name: str) -> MechanicalModel:
    """The model registered as ``name`` (built-in, or added with :func:`register_model`); made once, on first use."""
    try:
        factory = MODELS[name]
    except KeyError:
        raise ValueError(f"model must be one of {sorted(MODELS)}, got {name!r}") from None
    return factory()
