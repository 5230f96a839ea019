"""A model's functions in the form the generic kernel calls: ``_into`` forms, compiled on their own as C functions.

The kernel (:mod:`tvadapt.engine._kernel`) writes every model result into arrays it preallocated,
so each of the model contract's five functions (:mod:`tvadapt.models._base`) is given an ``_into``
form (:func:`into_source`: the function's own statements with its allocation replaced by the
output argument). Run by Python, the kernel calls those forms directly. Compiled, each becomes a
numba ``cfunc`` ``void f(double *ctx, double *in1, ..., double *out)`` over ``carray`` views of the
model's fixed shapes (``ctx`` unused), and the kernel calls it through a (function, data) pair
(:mod:`tvadapt.engine._fnptr`). A model that is data for one generic set of functions (a robot from its
URDF: it has a ``context`` array) is compiled once for every such model (:mod:`tvadapt.engine._context`).

Each model is compiled on its own, in a small generated file
``<cache>/engine/model_<name>_<key>.py`` (numba caches a function next to its source file); the
key hashes the model module's source, this module's source and the numba, NumPy and Python
versions, so any change gives a new file and a fresh compile, and an unchanged model loads from
numba's cache in a new process. Nothing of the kernel is compiled again for a new model.
"""

from __future__ import annotations

import ast
import hashlib
import importlib.util
import inspect
import os
import platform
import sys
import textwrap
import types
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .._cache import cache_root
from ._notice import compiling

FUNCTIONS = ("mass_matrix", "coriolis_matrix", "gravity", "regressor", "inertia_regressor")
# each function's inputs after q, and its output's shape in terms of the model's n and m
_ARGS = {"mass_matrix": ("phi",), "coriolis_matrix": ("dq", "phi"), "gravity": ("phi",),
         "regressor": ("dq", "dqr", "ddqr"), "inertia_regressor": ("x",)}
_OUT = {"mass_matrix": "(n, n)", "coriolis_matrix": "(n, n)", "gravity": "(n,)", "regressor": "(n, m)",
        "inertia_regressor": "(n, m)"}
TEMPLATE_VERSION = "3"


def numba_available() -> bool:
    """numba is importable and ``TVADAPT_NO_COMPILE`` is unset (here, below the kernel's build and the generic
    functions of :mod:`._context`, which both ask)."""
    if os.environ.get("TVADAPT_NO_COMPILE"):
        return False
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


class NotCompilable(Exception):
    """The model's functions are not plain functions numba can compile (e.g. they call a C++ library)."""


class ModelFunctions(NamedTuple):
    """A model's five functions as the kernel calls them: ``_into`` forms (Python) or C addresses (compiled)."""
    name: str
    n: int
    m: int
    compiled: bool
    mass_matrix: object
    coriolis_matrix: object
    gravity: object
    regressor: object
    inertia_regressor: object
    plant_terms: object  # (q, dq, phi, M, C, g): mass_matrix, coriolis_matrix and gravity in one call (the plant's RK4 stage)


_CACHE: dict = {}


def cache_dir() -> Path:
    return cache_root() / "engine"


def model_functions(model, compiled: bool) -> ModelFunctions:
    """The model's functions for the kernel; compiled (and cached on disk) when ``compiled``.

    Raises :class:`NotCompilable` when ``compiled`` and the functions are not plain module-level
    functions with source (a method, a closure, a function calling Pinocchio)."""
    if getattr(model, "context", None) is not None:  # the model is data for generic functions (a robot from a URDF)
        from ._context import context_functions
        return context_functions(model, compiled)
    fns = {}
    for name in FUNCTIONS:
        f = getattr(model, name, None)
        if not callable(f):
            raise TypeError(f"model {model.name!r}: {name} is not callable")
        if compiled and not inspect.isfunction(f):
            raise NotCompilable(f"model {model.name!r}: {name} is not a plain function, so it cannot be compiled")
        fns[name] = f
    modules = {f.__module__ for f in fns.values() if inspect.isfunction(f)}
    key = (model.name, int(model.n), int(model.m), compiled, tuple((f.__module__, f.__qualname__) if inspect.isfunction(f)
                                                                   else id(f) for f in fns.values()))
    got = _CACHE.get(key)
    if got is not None:
        return got
    if compiled:
        if len(modules) != 1:
            raise NotCompilable(f"model {model.name!r}: its five functions must be defined in one module to be compiled")
        handles = _compiled(model, fns, modules.pop())
    else:
        handles = {name: _python_into(f) for name, f in fns.items()}
        handles["plant_terms"] = plant_terms(handles)
    out = ModelFunctions(model.name, int(model.n), int(model.m), compiled, **handles)
    _CACHE[key] = out
    return out


# --------------------------------------------------------------------------------------------
# the _into forms
# --------------------------------------------------------------------------------------------

def _alloc_kind(node):
    """'empty' or 'zeros' for a call ``np.empty(...)``/``np.zeros(...)``, else None."""
    if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr in ("empty", "zeros")
            and isinstance(node.func.value, ast.Name) and node.func.value.id in ("np", "numpy")):
        return node.func.attr
    return None


def into_source(f, name: str | None = None) -> str:
    """Source of ``<name>_into(*args, _out)``: ``f`` writing its result into ``_out`` instead of allocating it.

    The model contract's functions allocate their result (``X = np.empty(shape)``, fill it, ``return
    X``; or ``return np.zeros(shape)``); the kernel calls this form with preallocated arrays. The
    rewrite is mechanical (the allocation becomes ``X = _out``, plus ``_out.fill(0.0)`` for ``zeros``)
    and keeps every other statement; a function of any other form gets a wrapper that copies its
    result into ``_out``.
    """
    name = name or f.__name__
    src = textwrap.dedent(inspect.getsource(f))
    fn = ast.parse(src).body[0]
    args = ", ".join(a.arg for a in fn.args.args)  # type: ignore[attr-defined]  # a def (a model function's source)
    wrapper = f"def {name}_into({args}, _out):\n    _out[:] = {f.__name__}({args})\n"
    if not isinstance(fn, ast.FunctionDef) or fn.decorator_list or fn.args.vararg or fn.args.kwarg or fn.args.kwonlyargs:
        return wrapper
    body, ret = fn.body, fn.body[-1]
    if not isinstance(ret, ast.Return) or ret.value is None or sum(isinstance(n, ast.Return) for n in ast.walk(fn)) != 1:
        return wrapper
    if _alloc_kind(ret.value) == "zeros":
        fn.body = body[:-1] + ast.parse("_out.fill(0.0)").body
    elif isinstance(ret.value, ast.Name):
        var = ret.value.id
        binds = [n for n in ast.walk(fn) if isinstance(n, ast.Name) and n.id == var and isinstance(n.ctx, ast.Store)]
        top = [i for i, st in enumerate(body) if isinstance(st, ast.Assign) and len(st.targets) == 1
               and isinstance(st.targets[0], ast.Name) and st.targets[0].id == var and _alloc_kind(st.value)]
        if len(binds) != 1 or len(top) != 1:
            return wrapper
        i = top[0]
        kind = _alloc_kind(body[i].value)  # type: ignore[attr-defined]  # body[i] is the ast.Assign found above
        fn.body = body[:i] + ast.parse(f"{var} = _out" + ("\n_out.fill(0.0)" if kind == "zeros" else "")).body + body[i + 1:-1]
    else:
        return wrapper
    fn.name = f"{name}_into"
    fn.args.args.append(ast.arg(arg="_out"))
    return ast.unparse(ast.fix_missing_locations(fn)) + "\n"


def _python_into(f):
    """``f``'s ``_into`` form run by Python: its rewritten source (:func:`into_source`, written once into the cache
    so that tracebacks show it) executed in a copy of its module's globals."""
    src = None
    if inspect.isfunction(f):
        try:
            src = into_source(f)
        except (OSError, TypeError, SyntaxError):
            pass
    if src is None:  # a method or a function without source: called, its result copied
        def into(*args):
            args[-1][:] = f(*args[:-1])
        return into
    path = _generated_file(f"into_{_safe(f.__module__)}_{f.__name__}", src)
    ns = dict(f.__globals__)
    exec(compile(path.read_text(), str(path), "exec"), ns)
    return ns[f"{f.__name__}_into"]


def _generated_file(stem: str, src: str) -> Path:
    """``src`` (generated here from a model's own source, never from scenario text) in the cache, named by its hash."""
    from .._files import write_text_atomic
    path = cache_dir() / f"{stem}_{hashlib.sha256(src.encode()).hexdigest()[:16]}.py"
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        write_text_atomic(path, src)
    return path


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in name)


# --------------------------------------------------------------------------------------------
# compiled: one generated file of cfuncs per model
# --------------------------------------------------------------------------------------------

def clone_module_into(ns: dict, modname: str, path: str, **options) -> None:
    """The globals of the model's module ``modname`` (imported, or loaded from ``path``) into ``ns``, each of its plain
    functions cloned to resolve its globals in ``ns`` and wrapped in ``numba.njit`` (called by the generated files;
    ``options``: more of njit's, e.g. ``_nrt=False`` for functions that allocate nothing)."""
    import numba
    mod = sys.modules.get(modname)
    if mod is None:
        if path:
            spec = importlib.util.spec_from_file_location(modname, path)
            assert spec is not None and spec.loader is not None  # a .py file's spec always has a loader
            mod = importlib.util.module_from_spec(spec)
            sys.modules[modname] = mod
            spec.loader.exec_module(mod)
        else:
            mod = importlib.import_module(modname)
    jit = numba.njit(fastmath=False, error_model="numpy", **options)
    for name, v in vars(mod).items():
        if name.startswith("__") or name in ns:
            continue
        if inspect.isfunction(v) and v.__module__ == mod.__name__:
            f = types.FunctionType(v.__code__, ns, name, v.__defaults__, v.__closure__)
            f.__kwdefaults__ = v.__kwdefaults__
            f.__qualname__ = v.__qualname__
            ns[name] = jit(f)
        else:
            ns[name] = v


def _module_source(mod) -> str:
    try:
        return inspect.getsource(mod)
    except (OSError, TypeError):
        raise NotCompilable(f"module {mod.__name__}: no source to compile the model from") from None


def model_key(model, fns: dict, modname: str) -> str:
    import numba
    h = hashlib.sha256()
    h.update(_module_source(sys.modules[modname]).encode())
    h.update(Path(__file__).read_bytes())
    h.update(Path(inspect.getfile(compiling)).read_bytes())
    h.update(f"{TEMPLATE_VERSION} {model.n} {model.m} {[(k, f.__name__) for k, f in fns.items()]}".encode())
    h.update(f"{numba.__version__} {np.__version__} {sys.version} {platform.machine()}".encode())
    return h.hexdigest()[:16]


def model_source(model, fns: dict, modname: str, key: str) -> str:
    """The generated file: the model's ``_into`` forms and one cfunc per function."""
    n, m = int(model.n), int(model.m)
    path = "" if _importable(modname) else sys.modules[modname].__file__
    lines = [f'"""Generated by tvadapt.engine._models: the model {model.name!r} (module {modname}) as C functions; key {key}.',
             "", "Do not edit: a changed model gives a new file.", '"""', "",
             "import numba as _numba",
             "from numba import carray as _carray",
             "from numba import types as _types",
             "",
             "from tvadapt.engine._models import clone_module_into as _clone",
             "from tvadapt.engine._views import local_copy as _local_copy",
             "from tvadapt.engine._views import register as _register_views",
             "",
             "_register_views()",
             "",
             f"_clone(globals(), {modname!r}, {str(path)!r})",
             "_P = _types.CPointer(_types.float64)",
             "_jit = _numba.njit(fastmath=False, error_model='numpy')",
             "_jit_inline = _numba.njit(fastmath=False, error_model='numpy', inline='always')",
             "_cfunc = _numba.cfunc",
             ""]
    for name, f in fns.items():
        try:
            src = into_source(f, name)
        except (OSError, TypeError, SyntaxError):
            raise NotCompilable(f"model {model.name!r}: {name} has no source") from None
        lines += [src.rstrip(), "", "", f"{name}_inline = _jit_inline({name}_into)", f"{name}_into = _jit({name}_into)", ""]
    shape = {"n": n, "m": m}
    for name in fns:
        ins = ("q",) + _ARGS[name]
        dims = {"q": (n,), "dq": (n,), "dqr": (n,), "ddqr": (n,), "x": (n,), "phi": (m,)}
        out = tuple(shape[d] for d in _OUT[name].strip("()").replace(" ", "").split(",") if d)
        sig = ", ".join(["_P"] * (len(ins) + 2))
        views = ", ".join(f"_carray({a}, {dims[a]!r})" for a in ins) + f", _carray(out, {out!r})"
        lines += [f"@_cfunc(_types.void({sig}), cache=True, error_model='numpy')",
                  f"def c_{name}(ctx, {', '.join(ins)}, out):",
                  f"    {name}_into({views})", "", ""]
    # the plant's three functions in one C function: one indirect call per RK4 stage instead of three, their bodies
    # inlined into it (numba's inline='always') so that LLVM sees them as one: a cos in M and a sin in C of the same
    # angle become one sincos
    lines += ["@_cfunc(_types.void(_P, _P, _P, _P, _P, _P, _P), cache=True, error_model='numpy')",
              "def c_plant_terms(ctx, q, dq, phi, M, C, g):",
              f"    qv = _local_copy(q, {n})",
              f"    pv = _carray(phi, {(m,)!r})",
              f"    mass_matrix_inline(qv, pv, _carray(M, {(n, n)!r}))",
              f"    coriolis_matrix_inline(qv, _carray(dq, {(n,)!r}), pv, _carray(C, {(n, n)!r}))",
              f"    gravity_inline(qv, pv, _carray(g, {(n,)!r}))", "", ""]
    return "\n".join(lines).rstrip() + "\n"


def _importable(modname: str) -> bool:
    """True if ``modname`` is importable by name in a new process (an installed module, not a generated file)."""
    try:
        spec = importlib.util.find_spec(modname)
    except (ImportError, ValueError):
        return False
    here = sys.modules[modname].__file__
    return spec is not None and spec.origin is not None and here is not None and Path(spec.origin) == Path(here)


def _compiled(model, fns: dict, modname: str) -> dict:
    from .._files import write_text_atomic
    key = model_key(model, fns, modname)
    stem = f"model_{_safe(model.name)}_{key}"
    d = cache_dir()
    d.mkdir(parents=True, exist_ok=True)
    path = d / f"{stem}.py"
    if not path.exists():
        write_text_atomic(path, model_source(model, fns, modname, key))
    fresh = not any((d / "__pycache__").glob(f"{stem}.c_*.nbi"))
    with compiling(f"the model {model.name!r}", d, fresh):
        mod = _import_file(f"tvadapt.engine._model_{stem}", path)
    return {name: handle(getattr(mod, f"c_{name}").address) for name in tuple(fns) + ("plant_terms",)}


_PAIRS: list = []  # every (function, data) pair handed out, and the data it points to: alive as long as the process


def plant_terms(into: dict):
    """The plant's ``(q, dq, phi, M, C, g)`` run by Python: its ``mass_matrix``, ``coriolis_matrix`` and ``gravity``
    ``_into`` forms (``into``) in turn, as the compiled ``c_plant_terms`` calls them."""
    mass, coriolis, gravity = into["mass_matrix"], into["coriolis_matrix"], into["gravity"]

    def terms(q, dq, phi, M, C, g):
        mass(q, phi, M)
        coriolis(q, dq, phi, C)
        gravity(q, phi, g)
    return terms


def handle(address: int, ctx: np.ndarray | None = None) -> int:
    """A compiled model function's handle: the address of the pair (C function's address, ``ctx``'s address or 0)."""
    pair = np.array([address, 0 if ctx is None else ctx.ctypes.data], dtype=np.int64)
    _PAIRS.append((pair, ctx))
    return int(pair.ctypes.data)


def _import_file(modname: str, path: Path):
    mod = sys.modules.get(modname)
    if mod is not None:
        return mod
    spec = importlib.util.spec_from_file_location(modname, path)
    assert spec is not None and spec.loader is not None  # a .py file's spec always has a loader
    mod = importlib.util.module_from_spec(spec)
    sys.modules[modname] = mod
    try:
        spec.loader.exec_module(mod)
    except Exception as exc:
        del sys.modules[modname]
        from numba.core.errors import NumbaError
        if isinstance(exc, NumbaError):
            raise NotCompilable(f"model: numba cannot compile it ({type(exc).__name__}: {str(exc).splitlines()[0]})") from exc
        raise
    return mod
