"""The generic kernel, compiled once per installation, and the engine for a model pair.

The kernel (:mod:`tvadapt.engine._kernel` with the core modules it calls: the law, the projection,
the Taylor basis, the friction regressor, the two-link reduction) takes the model functions as
an argument (:mod:`tvadapt.engine._fnptr`), so it is compiled once, whatever the model, and cached
on disk; each model is compiled on its own (:mod:`tvadapt.engine._models`, about a second).

numba compiles a function's globals when it compiles the function, so the compiled kernel is the
core modules' plain functions cloned into one namespace and each clone wrapped in ``numba.njit``.
Run by Python, the kernel is those very functions, unwrapped: one numerical core.

On-disk cache: numba caches a function next to the file its code comes from, keyed by that
file's time stamp, and does not notice a change in the functions it calls. The entry points
are therefore defined in a small generated file ``<cache>/engine/kernel_<key>.py`` whose name
carries a hash of the sources of every module compiled into the kernel and of the numba, NumPy
and Python versions: any change gives a new file and a fresh compile, an unchanged one loads in a
fraction of a second in a new process. ``<cache>`` is :func:`tvadapt._cache.cache_root`.
"""

from __future__ import annotations

import ast
import contextlib
import hashlib
import inspect
import os
import platform
import sys
import textwrap
import types
from pathlib import Path
from typing import Any

import numpy as np

from .._cache import cache_root
from ..equations import _law as law
from ..equations import _projection as projection
from ..equations import _taylor as taylor
from ..equations import _views as equation_views
from ..models import _base as base
from ..models import _reduction as reduction
from ..models import _two_link as two_link
from . import _faults as faults
from . import _fnptr as fnptr
from . import _kernel as kernel
from . import _layout as layout
from . import _models as models
from . import _notice as notice
from . import _pack as pack
from . import _views as views
from ._models import NotCompilable, model_functions, numba_available

# every module compiled into the kernel, in the order their functions are cloned
KERNEL_MODULES = (taylor, projection, law, base, two_link, reduction, pack, kernel)
# kernel functions that take the Design or loop struct, inlined into their callers (numba IR): numba passes a struct
# of ~40 arrays as some 300 machine words, with a reference-count test per array, at every call. The core's per-sample
# functions of arrays (FORCEINLINE) are inlined by LLVM instead: no second type inference (measured: docs/engine.md)
INLINE = ("design_view", "state_view", "control_views", "state_views", "control_step_into", "interval_reset_into", "residues", "estimated_functions",
          "reexpansion_drift", "smooth_polynomial", "sense", "actuate", "state_status")
# the compiled entry points: the loop, and the one flat step (the real-time controller's and the MuJoCo loop's); both
# call the law, compiled apart as a C function (law_c) by address, so that the loop and the law compile at the same time
# and the projection's rare paths (fnptr.APART), compiled apart as C functions that the law calls through slots
APART_ENTRIES = tuple(f"apart{name}" for name in fnptr.APART)
ENTRIES = ("run_loop", "realtime_step_flat", "law_c") + APART_ENTRIES
C_ENTRIES = ("law_c",) + APART_ENTRIES  # C functions (cfunc, called by address), not dispatchers
FORCEINLINE = ("power", "qpower", "basis_into", "basis_integral_into", "switching", "_contiguous", "projection_function",
               "smooth_projection_into", "tracking_errors_into", "design_regressor", "robust_gain", "friction_regressor_into",
               "quantise_value", "solve_small", "plant_acceleration", "factorial_f", "taylor_shift_into", "rk4_substep",
               "law_torque_into", "law_increment_into", "project_step_into", "clip_to_set_into",
               "metric_projection_into")

_KERNELS: dict = {}
NO_DESIRED = np.empty((0, 0))  # realtime_step_flat's desired rows when the trajectory is evaluated from its sines
_ENGINES: dict = {}

__all__ = ["NotCompilable", "cache_dir", "engine_for", "generic_kernel", "numba_available"]


def cache_dir() -> Path:
    """Where the compiled kernel and models are cached: ``engine/`` under ``$TVADAPT_CACHE_DIR``, else under
    ``$XDG_CACHE_HOME/tvadapt`` or ``~/.cache/tvadapt``."""
    return cache_root() / "engine"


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
            ns[name] = jit(f, name) if jit else f
        elif name not in ns:
            ns[name] = v


def kernel_key() -> str:
    """A hash of every source compiled into the kernel and of the compiler's versions."""
    import numba
    h = hashlib.sha256()
    for mod in sorted(KERNEL_MODULES + (faults, views, equation_views, fnptr, layout, sys.modules[__name__]), key=lambda m: m.__name__):
        h.update(mod.__name__.encode())
        h.update(Path(inspect.getfile(mod)).read_bytes())
    h.update(f"{numba.__version__} {np.__version__} {sys.version} {platform.machine()}".encode())
    return h.hexdigest()[:16]


def _entry_file(key: str) -> Path:
    """The generated file whose name keys numba's on-disk cache of the kernel's entry points (written once, atomically).

    numba caches a function next to the file its code object names and revalidates it by that file's time
    stamp only; the entry points are compiled from clones of the kernel's functions whose code names this file,
    so that a change of any source compiled into the kernel (a new key) is a new file and a fresh compile."""
    d = cache_dir()
    d.mkdir(parents=True, exist_ok=True)
    path = d / f"kernel_{key}.py"
    if path.exists():
        return path
    lines = [f'"""Generated by tvadapt.engine._build: the key of the compiled kernel\'s on-disk cache ({key}).', "",
             "numba's cache of the entry points " + ", ".join(ENTRIES) + " is filed under this file's name;",
             "their code is tvadapt.engine._kernel's, compiled from the sources hashed into the key. Do not edit.", '"""', ""]
    from .._files import write_text_atomic
    write_text_atomic(path, "\n".join(lines))  # if another process wrote it meanwhile: the same text
    return path


def _as_entry(f, path: Path):
    """``f`` (a clone in the kernel's namespace) with its code object naming ``path``: numba files its cache there."""
    g = types.FunctionType(f.__code__.replace(co_filename=str(path)), f.__globals__, f.__name__, f.__defaults__,
                           f.__closure__)
    g.__qualname__ = f.__qualname__
    g.__doc__ = f.__doc__
    return g


def generic_kernel(compiled: bool) -> types.SimpleNamespace:
    """The kernel's entry points (:data:`ENTRIES`), compiled by numba (cached on disk) or the plain functions.

    Each entry takes ``fns`` (the model functions) as an argument, so this is one object for every model."""
    got = _KERNELS.get(compiled)
    if got is not None:
        return got
    if not compiled:
        out = types.SimpleNamespace(compiled=False, **{name: getattr(kernel, name) for name in ENTRIES if name not in C_ENTRIES})
        _KERNELS[compiled] = out
        return out
    import numba
    views.register()
    fnptr.register()
    fnptr.register_apart()  # before the law is compiled or loaded: its code reads the slots by their symbols
    # _nrt=False: the kernel allocates nothing (its callers pass every buffer), so it runs without numba's
    # reference-counting runtime: no reference count on any array or view (docs/engine.md)
    opts: dict[str, Any] = dict(fastmath=False, error_model="numpy", _nrt=False)

    def jit(f, name):
        if name in INLINE:
            return numba.njit(inline="always", **opts)(f)
        return numba.njit(forceinline=name in FORCEINLINE, **opts)(f)

    # the namespace is a registered module's dict: numba's cache re-imports it by name on loading
    ns = _module("tvadapt.engine._kernel_compiled").__dict__
    for mod in KERNEL_MODULES:
        _clone_module(mod, ns, jit)
    key = kernel_key()
    path = _entry_file(key)
    # the projection's rare paths (a point outside its set; groups not stored contiguously) compiled apart: the kernel
    # reaches each through its slot instead of compiling it in (about 4 s of the law's compile, docs/engine.md)
    for name in fnptr.APART:
        ns[f"{name}_real"] = ns[name]
        ns[fnptr.APART_CALLS[name].__name__] = fnptr.APART_CALLS[name]
        ns[name] = numba.njit(forceinline=True, **opts)(_define(_apart_sources(name)[0], path, ns, name))
    # the entry points are the clones themselves (no wrapper: a wrapper's library would link and optimise the whole
    # kernel once more, about 4 s per entry), their code naming the generated file that keys the cache
    entries = {name: numba.njit(cache=True, **opts)(_as_entry(ns[name].py_func, path)) for name in ENTRIES
               if name not in C_ENTRIES}
    for name, f in entries.items():
        ns[name] = f  # run_loop calls realtime_step_flat: the cached entry point, compiled apart (it is small)
    ns["carray"] = views.pointer_array
    law_c = _law_c(ns, path)
    law_box: list = []
    apart_box: dict = {}

    def apart_addresses() -> None:
        """Each of the projection's rare paths as a C function, loaded from numba's cache or compiled (once per
        installation; with an empty cache in the first process, while the second compiles the law), its address
        written into the slot the compiled law calls it through (fnptr.APART_CELLS)."""
        for name in fnptr.APART:
            entry = f"apart{name}"
            if entry not in apart_box:
                f = _define(_apart_sources(name)[1], path, ns, entry)
                apart_box[entry] = _compile_or_load(out, entry, lambda f=f, name=name: numba.cfunc(
                    fnptr.apart_signature(name), cache=True, **opts)(f))
            fnptr.APART_CELLS[name].value = apart_box[entry].address

    def law_address() -> int:
        """The address of the law's C function: loaded from numba's cache or compiled (about 25 s, once per
        installation, one process at a time)."""
        if not law_box:
            law_box.append(_compile_or_load(out, "law_c", lambda: numba.cfunc(fnptr.law_signature(), cache=True, **opts)(
                _as_entry(law_c, path))))
        return law_box[0].address

    out = types.SimpleNamespace(compiled=True, path=path, key=key, law_address=law_address, law_ready=lambda: bool(law_box),
                                apart_addresses=apart_addresses, **entries)
    _KERNELS[compiled] = out
    return out


def kernel_is_cached(K, entry: str = "*") -> bool:
    """True if numba's cache holds the compiled entry point ``entry`` of ``K`` (any, for "*"): a first call then only
    loads it."""
    return any((K.path.parent / "__pycache__").glob(f"{K.path.stem}.{entry}-*.nbi"))


_BESIDE: list = []  # the second compile process of this process, if it started one


@contextlib.contextmanager
def _compile_lock(K, entry: str):
    """An exclusive lock on the cache's file for ``entry`` (``fcntl.flock``; none where there is no fcntl): the first
    process compiles, the others wait for it and then load numba's cache instead of compiling the same code again."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: each process compiles (numba writes its cache atomically)
        yield
        return
    path = K.path.with_name(f"{K.path.stem}.{entry}.lock")
    with open(path, "a") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            with notice.compiling(f"tvadapt's kernel ({entry}) in another process; waiting for it", K.path.parent, True):
                fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def compile_beside(K, entry: str) -> bool:
    """Before this process compiles ``entry`` with an empty cache: the kernel's other entry points compiled at the same
    time by a second process (``python -m tvadapt.simulation._warm``) on the machine's second core, waited for at exit. So the
    first run pays for the whole kernel once, in the wall time of its own entry. False (nothing started) on one core,
    in that second process itself, with ``TVADAPT_COMPILE_BESIDE=0``, or when the others are cached."""
    if any(p.poll() is None for p, _ in _BESIDE) or os.environ.get("TVADAPT_COMPILE_BESIDE", "1") == "0" or (os.cpu_count() or 1) < 2:
        return False
    # the law first: it is the longest compile (about 25 s), and the loop needs it only when it runs
    # not the rare paths: the first process compiles those itself while it waits for the law (Engine.fns)
    others = sorted((e for e in ENTRIES if e != entry and e not in APART_ENTRIES and not kernel_is_cached(K, e)),
                    key=lambda e: e != "law_c")
    if not others:
        return False
    import atexit
    import subprocess  # noqa: S404 - our own interpreter on our own module
    env = dict(os.environ, TVADAPT_COMPILE_BESIDE="0", TVADAPT_QUIET="1")
    proc = subprocess.Popen([sys.executable, "-m", "tvadapt.simulation._warm", "--no-models", "--entries", ",".join(others)], env=env,
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _BESIDE.append((proc, others))
    atexit.register(wait_beside)
    return True


def wait_beside() -> None:
    """Wait for the second compile process :func:`compile_beside` started, if any (at exit, or before using its entries)."""
    for proc, others in _BESIDE:
        if proc.poll() is None:
            with notice.compiling(f"tvadapt's kernel ({', '.join(others)}, in a second process)", cache_dir(), True):
                try:
                    proc.wait(timeout=900)
                except Exception:  # noqa: BLE001 - never fail an exit for it: the cache is written atomically or not at all
                    proc.kill()
    _BESIDE.clear()


class Engine:
    """The kernel and a (plant model, design model) pair's functions: what a loop or a controller runs.

    ``run_loop`` and ``realtime_step_flat`` are the kernel's entry points with the pair's functions and the
    law (``fns``) passed. A compiled entry point is compiled (once per installation) or loaded from numba's
    cache before its first call, and the law's C function when ``fns`` is first needed, each with a line on
    stderr when that takes longer than a second (:mod:`tvadapt.engine._notice`)."""

    def __init__(self, K, models6: tuple, plant: models.ModelFunctions, design: models.ModelFunctions):
        self.kernel = K
        self._models = models6
        self._fns = None
        self.plant = plant
        self.design = design
        self.compiled = K.compiled

    @property
    def fns(self):
        """The model handles (the plant's three functions also as one) and the law's (:data:`tvadapt.engine._fnptr.SLOTS`):
        an int64 array of C addresses compiled (numba unboxes it from Python in ~0.1 us, a tuple in ~0.4), the
        functions in Python."""
        if self._fns is None:
            if self.compiled:
                self.kernel.apart_addresses()  # first: with an empty cache they compile here while the law compiles beside
                self._fns = np.array(tuple(self._models) + (self.kernel.law_address(),), dtype=np.int64)
            else:
                self._fns = tuple(self._models) + (kernel.law_flat,)
        return self._fns

    def check(self, D, L=None) -> None:
        """The arrays' shapes against the models' (the compiled model functions have their shapes built in)."""
        nc, m = D.joints.shape[0], D.order_phi.shape[0]
        if (nc, m) != (self.design.n, self.design.m):
            raise ValueError(f"design model {self.design.name!r}: has n = {self.design.n}, m = {self.design.m}; "
                             f"the design has {nc} controlled joints and {m} parameters")
        if L is not None and (L.q0.shape[0], L.phi_tab.shape[1]) != (self.plant.n, self.plant.m):
            raise ValueError(f"plant model {self.plant.name!r}: has n = {self.plant.n}, m = {self.plant.m}; "
                             f"the loop has {L.q0.shape[0]} joints and {L.phi_tab.shape[1]} parameters")

    def run_loop(self, D, L, out):
        self.check(D, L)
        F, I = pack.flat_design(D)
        S, C, _ = pack.flat_state(D)
        arena = np.zeros(kernel.loop_work_size(L.q0.shape[0], D.joints.shape[0], out.phi_hat.shape[1], L.delay))
        if self.compiled:  # compiled before the law is needed: with an empty cache the law compiles beside it
            prepare(self.kernel, "run_loop", (D, L, out, _FNS_TYPE_ONLY, F, I, S, C, arena))
        return self.kernel.run_loop(D, L, out, self.fns, F, I, S, C, arena)

    def realtime_step_flat(self, F, I, S, C, t, q, dq, tau_out, desired=None):
        if desired is None:
            desired = NO_DESIRED
        if self.compiled:
            prepare(self.kernel, "realtime_step_flat", (F, I, S, C, t, q, dq, tau_out, _FNS_TYPE_ONLY, desired))
        return self.kernel.realtime_step_flat(F, I, S, C, t, q, dq, tau_out, self.fns, desired)

    # run by Python only (tvadapt.controllers._design: the reference the compiled step is tested against)
    def control_step(self, D, *args):
        if self.compiled:
            raise TypeError("Engine.control_step runs by Python: use realtime_step_flat for the compiled step")
        return kernel.control_step(D, self.fns, *args)

    def interval_reset(self, D, theta):
        return kernel.interval_reset(D, theta)

    def estimated_functions(self, D, theta, tau_, phi_hat, d_hat):
        return kernel.estimated_functions(D, theta, tau_, phi_hat, d_hat)


_FNS_TYPE_ONLY = np.zeros(len(fnptr.SLOTS), dtype=np.int64)  # the type of ``fns``, to compile an entry point before the law exists


def prepare(K, name: str, args) -> None:
    """The compiled entry point ``name`` of ``K`` ready for ``args``' types: loaded from numba's cache, or compiled
    (one process at a time: a lock file; the first compile into an empty cache starts the others beside it)."""
    f = getattr(K, name)
    if f.overloads:  # compiled or loaded in this process already
        return
    import numba
    sig = tuple(numba.typeof(a) for a in args)
    _compile_or_load(K, name, lambda: f.compile(sig), beside=True)


def _compile_or_load(K, name: str, do, beside: bool = False):
    """``do()``, which compiles the piece ``name`` of ``K`` or loads it from numba's cache: a load says so when it
    takes over a second; a compile takes the piece's lock first (another process compiling it: wait, then load), says
    what it compiles, and with ``beside`` starts the other pieces in a second process (:func:`compile_beside`)."""
    if kernel_is_cached(K, name):
        with notice.compiling(f"tvadapt's kernel ({name}, loading it)", K.path.parent, False):
            return do()
    with _compile_lock(K, name):
        fresh = not kernel_is_cached(K, name)
        started = beside and fresh and (compile_beside(K, name) or any(p.poll() is None for p, _ in _BESIDE))
        what = (f"tvadapt's kernel, once per installation ({name}"
                f"{' here, the rest in a second process' if started else ''})")
        with notice.compiling(what, K.path.parent, fresh):
            return do()


def _law_c(ns: dict, path: Path):
    """The law's C function (``fnptr.law_signature``): :func:`tvadapt.engine._kernel.law_flat`'s own body, after each
    array argument is rebuilt from its pointer and size(s) as a ``carray`` view, defined in ``ns`` with its code naming
    ``path`` (the cache's file).

    law_flat's body, not a call of it: numba inlines a function at its IR level by deep-copying the callee's whole,
    already inlined, IR, and each level's copy cost seconds of the law's compile (docs/engine.md)."""
    fn = ast.parse(textwrap.dedent(inspect.getsource(kernel.law_flat))).body[0]
    assert isinstance(fn, ast.FunctionDef)
    body = fn.body
    if isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
        body = body[1:]  # the docstring
    params, prologue = [], []
    for a in fn.args.args:
        if a.arg == "t":  # the one scalar argument
            params.append("t")
            continue
        dims = ("rows", "cols") if a.arg == "desired" else (f"n_{a.arg}",)
        params += [f"{a.arg}_ptr", *dims]
        prologue.append(f"    {a.arg} = carray({a.arg}_ptr, ({', '.join(dims)},))\n")
    if len(params) != len(fnptr.law_signature().args):  # law_flat's arguments and the C signature must agree
        raise AssertionError(f"law_flat's arguments give {len(params)} C arguments, fnptr.law_signature has "
                             f"{len(fnptr.law_signature().args)}")
    source = (f"def law_c({', '.join(params)}):\n" + "".join(prologue)
              + textwrap.indent("\n".join(ast.unparse(stmt) for stmt in body), "    ") + "\n")
    return _define(source, path, ns, "law_c")


def _define(source: str, path: Path, ns: dict, name: str):
    """The function ``name`` that ``source`` (generated here from tvadapt's own functions) defines in the kernel's
    namespace ``ns``, its code naming ``path`` (the file numba files the cache under)."""
    exec(compile(source, str(path), "exec"), ns)  # generated from tvadapt's own functions (not text from a file)
    return ns.pop(name)


def _apart_sources(name: str) -> tuple[str, str]:
    """The sources of the fnptr.APART function ``name``'s two forms, from its argument kinds:

    * the kernel's: one indirect call through its slot (``fnptr.call<name>``), then its ``out`` argument (the one
      before the work array ``W``, last, in each);
    * its C function ``apart<name>`` (``fnptr.apart_signature``): the real function (``<name>_real`` in the kernel's
      namespace) on ``carray`` views of its pointers."""
    kinds = fnptr.APART[name]
    if kinds[-2:] != ("f1", "f2"):
        raise AssertionError(f"fnptr.APART[{name!r}]: its last two arguments must be out (f1) and W (f2)")
    args = [f"a{i}" for i in range(len(kinds))]
    by_slot = f"def {name}({', '.join(args)}):\n    call{name}({', '.join(args)})\n    return {args[-2]}\n"
    params, views_ = [], []
    for i, kind in enumerate(kinds):
        if kind in ("f1", "i1"):
            params += [f"a{i}", f"n{i}"]
            views_.append(f"carray(a{i}, (n{i},))")
        elif kind == "f2":
            params += [f"a{i}", f"r{i}", f"c{i}"]
            views_.append(f"carray(a{i}, (r{i}, c{i}))")
        else:
            params.append(f"a{i}")
            views_.append(f"a{i}")
    c_function = f"def apart{name}({', '.join(params)}):\n    {name}_real({', '.join(views_)})\n"
    return by_slot, c_function


def engine_for(plant_model, design_model, compiled: bool) -> Engine:
    """The engine for a model pair (``plant_model`` None: the design model's own plant), compiled or run by Python.

    Raises :class:`NotCompilable` when ``compiled`` and a model's functions cannot be compiled."""
    plant_model = plant_model or design_model
    if compiled and numba_available():
        K = generic_kernel(True)
        if not K.law_ready() and not kernel_is_cached(K, "law_c"):  # an empty cache: the law compiles beside from now on
            compile_beside(K, "run_loop")
    pm = model_functions(plant_model, compiled)
    dm = pm if design_model is plant_model else model_functions(design_model, compiled)
    got = _ENGINES.get((pm, dm))
    if got is None:
        fns = (pm.mass_matrix, pm.coriolis_matrix, pm.gravity, dm.mass_matrix, dm.regressor, dm.inertia_regressor,
               pm.plant_terms)
        got = _ENGINES[(pm, dm)] = Engine(generic_kernel(compiled), fns, pm, dm)
    return got



def _module(name: str) -> types.ModuleType:
    """A module registered in ``sys.modules`` (numba's cache re-imports a compiled function's module by name)."""
    module = sys.modules.get(name)
    if module is None:
        module = types.ModuleType(name)
        sys.modules[name] = module
    return module
