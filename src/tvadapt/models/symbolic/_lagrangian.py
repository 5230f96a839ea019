"""``lagrangian_model``: a model from kinetic and potential energy, derived once, generated, cached, registered."""

from __future__ import annotations

import json

from ..._errors import ScenarioError
from .._registry import register_model
from . import _codegen as codegen

DERIVATIONS = 0  # how many derivations this process ran (a cached build does none; tested)


def _sympy():
    try:
        import sympy
    except ImportError:
        raise ScenarioError("tvadapt.models.symbolic needs SymPy: pip install 'tvadapt[symbolic]'") from None
    return sympy


def lagrangian_model(name: str, q, T, V=0, parameters=(), time_varying=(), known=None, dq=None,
                     physical=None, base: bool = True, register: bool = True, key_text: str | None = None):
    """A model from kinetic energy ``T`` and potential energy ``V`` (SymPy), linear in ``parameters``.

    ``q``: the generalised coordinates, SymPy functions ``q_i(t)`` (velocities are their time
    derivatives) or plain symbols (then ``dq`` lists the velocity symbols). ``parameters``: the
    unknown parameter symbols; T and V must be linear in them. ``known``: ``{symbol: number}``,
    substituted (their terms form the column of the extra parameter ``known``, true value 1).
    ``time_varying``: the parameters that vary in time (never folded into base parameters).
    ``physical``: ``{parameter: expression}`` affine in named physical quantities, so that a
    scenario can give ``[plant] physical = { m_p = ... }``. ``base``: reduce to identifiable
    base parameters (``model.base_parameters`` says what each one is). The model is registered
    under ``name`` unless ``register=False``.
    """
    sp = _sympy()
    if key_text is None:
        key_text = json.dumps({
            "name": name, "q": [sp.srepr(x) for x in q], "dq": None if dq is None else [sp.srepr(x) for x in dq],
            "T": sp.srepr(sp.sympify(T)), "V": sp.srepr(sp.sympify(V)), "parameters": [sp.srepr(p) for p in parameters],
            "time_varying": [str(p) for p in time_varying], "known": sorted((str(k), float(v)) for k, v in (known or {}).items()),
            "physical": None if physical is None else sorted((str(k), sp.srepr(sp.sympify(v))) for k, v in physical.items()),
            "base": bool(base)}, sort_keys=True)
    key = codegen.cache_key(key_text)
    path = codegen.module_path(name, key)
    if not path.exists():
        source = _derive_source(name, key, q, T, V, parameters, time_varying, known, dq, physical, base)
        codegen.write_module(path, source)
    model = codegen.load_module(path).Model()
    if register:
        register_model(name, model)
    return model


def _derive_source(name, key, q, T, V, parameters, time_varying, known, dq, physical, base) -> str:
    global DERIVATIONS
    DERIVATIONS += 1
    from ._base import reduce_to_base
    from ._derive import derive, physical_map
    d = derive(q, T, V, parameters, known=known, dq=dq, time_varying=time_varying)
    physical_map(d, physical)
    if base:
        d = reduce_to_base(d)
    return codegen.generate_source(d, name, key)


def cached_model(name: str, key_text: str):
    """The model of a cached build with this key text, or None (no SymPy needed)."""
    path = codegen.module_path(name, codegen.cache_key(key_text))
    return codegen.load_module(path).Model() if path.exists() else None
