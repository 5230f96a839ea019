"""Specialise the kernel on a model pair, compiled by numba (cached on disk) or run by Python.

numba binds the globals of a compiled function when it compiles it, so the kernel is specialised
on a (plant model, design model) pair by executing its functions in a namespace of their own:
every plain function of the core modules (Taylor basis, projection, law, friction regressor,
reduction, kernel) is cloned with that namespace as its globals, ``pm_*``/``dm_*`` bound to the
models' own functions (themselves cloned with the rest of their module), and, when compiling,
each clone wrapped in ``numba.njit``. Run by Python, the very same clones are the uncompiled
path: one numerical core.

On-disk cache: numba caches a function next to the file its code comes from, keyed by that
file's time stamp, and does not notice a change in the functions it calls. The entry points
are therefore defined in a small generated file per model pair,
``<cache>/engine/loop_<plant>__<design>_<key>.py``, whose name carries a hash of the sources of
every module involved (kernel, core, models) and of the numba, NumPy and Python versions; any
change gives a new file and a fresh compile, an unchanged one loads in a fraction of a second
in a new process. ``<cache>`` is :func:`tvadapt.cache.cache_root`.
"""

from __future__ import annotations

import ast
import hashlib
import inspect
import os
import platform
import sys
import textwrap
import types
from pathlib import Path

import numpy as np

from .. import projection, reduction, taylor
from ..cache import cache_root
from ..controllers import core
from ..models import base, two_link
from . import borrow, faults, kernel, pack

# model-independent modules, each calling only its own functions: compiled once, cached by numba
# next to their own files (their time stamps key their caches)
SHARED_MODULES = (taylor, projection, core, base)
# per model pair: the loop, the reduction (which calls the two-link model's link-1 functions)
CORE_MODULES = SHARED_MODULES + (two_link, reduction, kernel)
_SHARED: dict = {}
# kernel functions that take the Design or loop struct: passing a struct of ~40 arrays to a compiled call costs a
# reference-count update per array, so these are inlined into their callers (measured: docs/engine.md)
INLINE = ("realtime_step", "design_view", "state_view", "_fvec", "_fmat", "_ivec", "_fsc", "_isc",
          "control_step", "control_step_into", "interval_reset_into", "_take",
          "residues", "interval_reset", "estimated_functions", "rk4_substep", "plant_acceleration", "solve_small", "power",
          "reexpansion_drift", "smooth_polynomial")
# the core modules' per-sample functions, inlined into the specialised kernel too: a compiled call costs a
# reference-count update per array argument (the law and the projection pass many), which numba prunes once
# inlined (measured: docs/engine.md). Their rare paths (a point outside its projection set, groups not stored
# contiguously) stay calls to the shared functions, compiled once and cached.
INLINE_CORE = ("basis", "basis_integral_into", "taylor_shift_into",
               "qpower", "projection_function", "smooth_projection_into", "metric_projection_into", "project_step_into",
               "clip_to_set_into", "_contiguous",
               "tracking_errors_into", "design_regressor", "robust_gain", "switching", "law_torque_into", "law_increment_into",
               "friction_regressor_into")
MODEL_FUNCTIONS = ("mass_matrix", "coriolis_matrix", "gravity", "regressor", "inertia_regressor")
ENTRIES = ("run_loop", "realtime_step", "realtime_step_flat", "control_step")

_NAMESPACES: dict = {}


class NotCompilable(Exception):
    """The model's functions are not plain functions numba can compile (e.g. they call a C++ library)."""


def numba_available() -> bool:
    if os.environ.get("TVADAPT_NO_COMPILE"):
        return False
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def cache_dir() -> Path:
    return cache_root() / "engine"


def model_functions(model, compiled: bool = True) -> dict:
    """The model's five functions; to compile, they must be plain Python functions (the model contract)."""
    fns = {}
    for name in MODEL_FUNCTIONS:
        f = getattr(model, name, None)
        if compiled and not inspect.isfunction(f):
            raise NotCompilable(f"model {model.name!r}: {name} is not a plain function, so it cannot be compiled")
        if not callable(f):
            raise TypeError(f"model {model.name!r}: {name} is not callable")
        fns[name] = f
    return fns


def _clone_module(mod, ns: dict, jit) -> None:
    """Copy ``mod``'s globals into ``ns``, its plain functions cloned to resolve their globals in ``ns``."""
    for name, v in vars(mod).items():
        if name.startswith("__"):
            continue
        if inspect.isfunction(v) and v.__module__ == mod.__name__:
            f = types.FunctionType(v.__code__, ns, name, v.__defaults__, v.__closure__)
            f.__kwdefaults__ = v.__kwdefaults__
            f.__qualname__ = v.__qualname__
            f.__doc__ = v.__doc__
            ns[name] = jit(f) if jit else f
        elif name not in ns:
            ns[name] = v


def _shared_namespace(mod, compiled: bool) -> dict:
    """A model-independent module's functions, compiled with numba's on-disk cache (or plain)."""
    key = (mod.__name__, compiled)
    if key not in _SHARED:
        jit = None
        if compiled:
            import numba
            jit = numba.njit(cache=True, fastmath=False, error_model="numpy")
        module = _module(f"tvadapt.engine._shared_{_safe(mod.__name__)}_{'compiled' if compiled else 'python'}")
        _clone_module(mod, module.__dict__, jit)
        _SHARED[key] = {k: v for k, v in module.__dict__.items() if not k.startswith("__")}
    return _SHARED[key]


def _alloc_kind(node):
    """'empty' or 'zeros' for a call ``np.empty(...)``/``np.zeros(...)``, else None."""
    if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr in ("empty", "zeros")
            and isinstance(node.func.value, ast.Name) and node.func.value.id in ("np", "numpy")):
        return node.func.attr
    return None


def into_source(f) -> str:
    """Source of ``<f>_into(*args, _out)``: ``f`` writing its result into ``_out`` instead of allocating it.

    The model contract's functions allocate their result (``X = np.empty(shape)``, fill it, ``return
    X``; or ``return np.zeros(shape)``); a compiled allocation costs about as much as the arithmetic of
    a 2x2 model, so the loop calls this form with preallocated arrays. The rewrite is mechanical (the
    allocation becomes ``X = _out``, plus ``_out.fill(0.0)`` for ``zeros``) and keeps every other
    statement; a function of any other form gets a wrapper that copies its result into ``_out``.
    """
    src = textwrap.dedent(inspect.getsource(f))
    fn = ast.parse(src).body[0]
    args = ", ".join(a.arg for a in fn.args.args)
    wrapper = f"def {f.__name__}_into({args}, _out):\n    _out[:] = {f.__name__}({args})\n    return _out\n"
    if not isinstance(fn, ast.FunctionDef) or fn.decorator_list or fn.args.vararg or fn.args.kwarg or fn.args.kwonlyargs:
        return wrapper
    body, ret = fn.body, fn.body[-1]
    if not isinstance(ret, ast.Return) or ret.value is None or sum(isinstance(n, ast.Return) for n in ast.walk(fn)) != 1:
        return wrapper
    if _alloc_kind(ret.value) == "zeros":
        fn.body = body[:-1] + ast.parse("_out.fill(0.0)\nreturn _out").body
    elif isinstance(ret.value, ast.Name):
        name = ret.value.id
        binds = [n for n in ast.walk(fn) if isinstance(n, ast.Name) and n.id == name and isinstance(n.ctx, ast.Store)]
        top = [i for i, st in enumerate(body) if isinstance(st, ast.Assign) and len(st.targets) == 1
               and isinstance(st.targets[0], ast.Name) and st.targets[0].id == name and _alloc_kind(st.value)]
        if len(binds) != 1 or len(top) != 1:
            return wrapper
        i = top[0]
        kind = _alloc_kind(body[i].value)
        fn.body = body[:i] + ast.parse(f"{name} = _out" + ("\n_out.fill(0.0)" if kind == "zeros" else "")).body + body[i + 1:]
    else:
        return wrapper
    fn.name = f"{f.__name__}_into"
    fn.args.args.append(ast.arg(arg="_out"))
    return ast.unparse(ast.fix_missing_locations(fn)) + "\n"


def _model_namespace(fns: dict, jit) -> dict:
    """The five model functions (and their ``_into`` forms), each resolving its module's globals
    (helpers included) in a clone of the module."""
    out = {}
    for name, f in fns.items():
        if not inspect.isfunction(f):  # a method or other callable: run by Python as it is
            out[name] = f
            out[name + "_into"] = _into_wrapper(f)
            continue
        mod = sys.modules[f.__module__]
        module = _module(f"tvadapt.engine._model_{_safe(mod.__name__)}_{'compiled' if jit else 'python'}")
        ns = module.__dict__
        _clone_module(mod, ns, jit)
        if f.__name__ not in ns:
            raise NotCompilable(f"model function {name} is not a module-level function of {mod.__name__}")
        out[name] = ns[f.__name__]
        try:
            src = into_source(f)
        except (OSError, TypeError, SyntaxError):
            raise NotCompilable(f"model function {name}: no source") from None
        _exec_generated(_generated_file(f"into_{_safe(mod.__name__)}_{f.__name__}", src), ns)
        g = ns[f"{f.__name__}_into"]
        # inlined into the RK4 stages and the law (numba IR): the generated forms are short and a call per stage
        # costs a reference-count update per array argument (measured: docs/engine.md)
        out[name + "_into"] = ns[f"{f.__name__}_into"] = numba_inline(g) if jit else g
    return out


def numba_inline(f):
    """``f`` compiled by numba and inlined into its compiled callers (numba IR)."""
    import numba
    return numba.njit(inline="always", fastmath=False, error_model="numpy")(f)


def _into_wrapper(f):
    def into(*args):
        out = args[-1]
        out[:] = f(*args[:-1])
        return out
    return into


def _source_key(plant_fns: dict, design_fns: dict) -> str:
    h = hashlib.sha256()
    mods = {m.__name__: m for m in CORE_MODULES + (pack, faults, borrow, sys.modules[__name__])}
    for f in list(plant_fns.values()) + list(design_fns.values()):
        mods[f.__module__] = sys.modules[f.__module__]
    for name in sorted(mods):
        try:
            src = inspect.getsource(mods[name])
        except (OSError, TypeError):
            raise NotCompilable(f"module {name}: no source to key the compiled cache on") from None
        h.update(name.encode())
        h.update(src.encode())
    import numba
    h.update(f"{numba.__version__} {np.__version__} {sys.version} {platform.machine()}".encode())
    return h.hexdigest()[:16]


def _entry_file(label: str, key: str, params: dict) -> Path:
    """The generated file that hosts the cached entry points (written once, atomically)."""
    d = cache_dir()
    d.mkdir(parents=True, exist_ok=True)
    path = d / f"loop_{label}_{key}.py"
    if path.exists():
        return path
    lines = [f'"""Generated by tvadapt.engine.build: the compiled loop for {label}; key {key}.',
             "", "Executed in the namespace of the specialised kernel (whose functions these call); do not edit.", '"""', ""]
    for name, args in params.items():
        lines += [f"def entry_{name}({args}):", f"    return {name}({args})", "", ""]
    from ..result import write_text_atomic
    write_text_atomic(path, "\n".join(lines).rstrip() + "\n")  # if another process wrote it meanwhile: the same text
    return path


def kernel_namespace(plant_model, design_model, compiled: bool) -> types.SimpleNamespace:
    """The kernel's entry points specialised on the two models: compiled (cached) or Python."""
    plant_model = plant_model or design_model
    key = (type(plant_model), plant_model.name, type(design_model), design_model.name, compiled)
    got = _NAMESPACES.get(key)
    if got is not None:
        return got
    pf = model_functions(plant_model, compiled)
    dfn = model_functions(design_model, compiled)
    jit = None
    if compiled:
        import numba
        jit = numba.njit(cache=False, fastmath=False, error_model="numpy")
    label = f"{_safe(plant_model.name)}__{_safe(design_model.name)}"
    # the namespace is a registered module's dict: numba's cache re-imports it by name on loading
    ns = _module(f"tvadapt.engine._specialised_{label}_{'compiled' if compiled else 'python'}").__dict__
    for mod in SHARED_MODULES:
        ns.update(_shared_namespace(mod, compiled))
    for mod in (two_link, reduction, kernel):
        _clone_module(mod, ns, jit)
    if compiled:  # inlined into their callers (numba IR): no call boundary for the design/loop structs
        import numba
        borrow.register()
        for name in INLINE:
            ns[name] = numba.njit(inline="always", fastmath=False, error_model="numpy")(ns[name].py_func)
        for name in INLINE_CORE:  # re-cloned to resolve in ns: what they call is inlined too, or the shared (cached) function
            f = ns[name].py_func
            ns[name] = numba.njit(inline="always", fastmath=False, error_model="numpy")(
                types.FunctionType(f.__code__, ns, name, f.__defaults__, f.__closure__))
    pm = _model_namespace(pf, jit)
    dm = _model_namespace(dfn, jit)
    ns.update(pm_mass_matrix=pm["mass_matrix"], pm_coriolis_matrix=pm["coriolis_matrix"], pm_gravity=pm["gravity"],
              dm_mass_matrix=dm["mass_matrix"], dm_regressor=dm["regressor"], dm_inertia_regressor=dm["inertia_regressor"],
              pm_mass_matrix_into=pm["mass_matrix_into"], pm_coriolis_matrix_into=pm["coriolis_matrix_into"],
              pm_gravity_into=pm["gravity_into"], dm_mass_matrix_into=dm["mass_matrix_into"], dm_regressor_into=dm["regressor_into"],
              dm_inertia_regressor_into=dm["inertia_regressor_into"])
    entries = {}
    if compiled:
        import numba
        params = {name: ", ".join(inspect.signature(getattr(kernel, name)).parameters) for name in ENTRIES}
        path = _entry_file(label, _source_key(pf, dfn), params)
        _exec_generated(path, ns)
        for name in ENTRIES:
            entries[name] = numba.njit(cache=True, fastmath=False, error_model="numpy")(ns[f"entry_{name}"])
    else:
        entries = {name: ns[name] for name in ENTRIES + ("interval_reset", "estimated_functions")}
    out = types.SimpleNamespace(compiled=compiled, **entries)
    _NAMESPACES[key] = out
    return out


def _generated_file(stem: str, src: str) -> Path:
    """``src`` (generated here from a model's own source, never from scenario text) in the cache, named by its hash."""
    from ..result import write_text_atomic
    path = cache_dir() / f"{stem}_{hashlib.sha256(src.encode()).hexdigest()[:16]}.py"
    if not path.exists():
        write_text_atomic(path, src)
    return path


def _exec_generated(path: Path, ns: dict) -> None:
    """Execute a file this module generated (the kernel's entry points, a model's ``_into`` forms) into ``ns``."""
    exec(compile(path.read_text(), str(path), "exec"), ns)


def _module(name: str) -> types.ModuleType:
    """A module registered in ``sys.modules`` (numba's cache re-imports a compiled function's module by name)."""
    module = sys.modules.get(name)
    if module is None:
        module = types.ModuleType(name)
        sys.modules[name] = module
    return module


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in name)
