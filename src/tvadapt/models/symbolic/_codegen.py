"""Generated model modules, and their on-disk cache.

A derived model becomes a Python source module of plain functions in the model contract's form
(:mod:`tvadapt.models._two_link`): ``np.empty`` and scalar arithmetic with ``np.sin``/``np.cos``
on float64 arrays, common subexpressions hoisted, so numba's ``njit`` (and helper engines that
compile the built-in models) compile them unchanged. The module also carries the model's data:
parameter names, which vary in time, what each base parameter stands for, and the affine map
from named physical quantities to phi.

The cache directory is ``models/`` under :func:`tvadapt._cache.cache_root` (``$TVADAPT_CACHE_DIR``). A module's file name
holds the model's name and a hash of its symbolic input, of tvadapt's version and of this
generator's version and source, so changing any of them derives anew; files are written atomically
(a temporary file renamed over), so parallel workers that build the same model at once are safe.
"""

from __future__ import annotations

import hashlib
import importlib.util
import re
import sys
from pathlib import Path

from ..._cache import cache_root

GENERATOR_VERSION = "2"


def cache_dir() -> Path:
    return cache_root() / "models"


def _builder_digest() -> str:
    """A hash of the builder's own source, so that a changed derivation never reuses an old module."""
    h = hashlib.sha256()
    for f in ("_derive.py", "_base.py", "_chain.py", "_codegen.py", "_lagrangian.py"):
        h.update((Path(__file__).parent / f).read_bytes())
    return h.hexdigest()


def cache_key(text: str) -> str:
    from ..._version import __version__
    return hashlib.sha256(f"{text}\0{__version__}\0{GENERATOR_VERSION}\0{_builder_digest()}".encode()).hexdigest()[:20]


def module_path(name: str, key: str) -> Path:
    safe = re.sub(r"[^A-Za-z0-9_]", "_", name)
    return cache_dir() / f"{safe}__{key}.py"


def load_module(path: Path):
    """Import a generated module from its file (a fresh module object per path, kept in sys.modules)."""
    modname = f"tvadapt_generated_{path.stem}"
    if modname in sys.modules:
        return sys.modules[modname]
    spec = importlib.util.spec_from_file_location(modname, path)
    assert spec is not None and spec.loader is not None  # a .py file's spec always has a loader
    mod = importlib.util.module_from_spec(spec)
    sys.modules[modname] = mod
    try:
        spec.loader.exec_module(mod)
    except Exception:
        del sys.modules[modname]
        raise
    return mod


def load_model(path):
    """The model of a generated module file: how a derived model is unpickled in another process."""
    return load_module(Path(path)).Model()


def write_module(path: Path, source: str) -> None:
    from ..._files import write_text_atomic
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(path, source)


# ---------------------------------------------------------------------------------------
# printing
# ---------------------------------------------------------------------------------------

def _printer():
    from sympy.printing.numpy import NumPyPrinter
    return NumPyPrinter({"fully_qualified_modules": True, "allow_unknown_functions": False})


def _function(fname: str, args: str, doc: str, shape, entries, arrays: dict) -> list[str]:
    """Source of one function filling an array of ``shape`` (or returning a scalar if shape is None)."""
    import sympy as sp
    pr = _printer()
    exprs = [sp.sympify(e).xreplace(arrays) for e in entries]
    reps, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("t_"), optimizations="basic")

    def code(e):
        s = pr.doprint(e)
        return s.replace("numpy.", "np.")

    lines = [f"def {fname}({args}):", f'    """{doc}"""']
    for sym, e in reps:
        lines.append(f"    {sym} = {code(e)}")
    if shape is None:
        lines.append(f"    return {_float(code(reduced[0]))}")
        return lines
    lines.append(f"    out = np.empty({shape!r})")
    if isinstance(shape, int):
        for i, e in enumerate(reduced):
            lines.append(f"    out[{i}] = {_float(code(e))}")
    else:
        rows, cols = shape
        for i in range(rows):
            for j in range(cols):
                lines.append(f"    out[{i}, {j}] = {_float(code(reduced[i * cols + j]))}")
    lines.append("    return out")
    return lines


def _float(s: str) -> str:
    """Integer literals (0, 1/2) as floats so that numba types every entry float64."""
    return f"{s}.0" if re.fullmatch(r"-?\d+", s) else s


def generate_source(d, name: str, key: str) -> str:
    """The module's source text for the (possibly reduced) derived model ``d``."""
    import sympy as sp
    n, m = d.n, len(d.phi)
    arr = {}
    for label, syms in (("q", d.q), ("dq", d.dq), ("dqr", d.dqr), ("ddqr", d.ddqr), ("x", d.x), ("phi", d.phi)):
        for i, s in enumerate(syms):
            arr[s] = sp.Symbol(f"{label}[{i}]")
    names = tuple(str(p) for p in d.phi)
    body = [
        f'"""Generated by tvadapt.models.symbolic for the model {name!r}: do not edit (key {key}).',
        "",
        "Model contract of tvadapt.models._base; the functions are plain numpy over float64 arrays.",
        '"""',
        "",
        "import numpy as np",
        "",
        "from tvadapt.models._base import MechanicalModel",
        "",
        f"NAME = {name!r}",
        f"KEY = {key!r}",
        f"N = {n}",
        f"PARAMETER_NAMES = {names!r}",
        f"TIME_VARYING = {tuple(d.time_varying)!r}",
        f"BASE_PARAMETERS = {dict(d.base)!r}",
        f"NOTES = {tuple(d.notes)!r}",
        f"PHYSICAL_NAMES = {tuple(d.physical_names)!r}",
        f"PHI0 = {[float(v) for v in d.phi0]!r}",
        f"PHI_B = {[[float(v) for v in row] for row in d.B]!r}",
        "",
    ]
    fns = [
        ("mass_matrix", "q, phi", "M(q, phi) of (1).", (n, n), list(d.M)),
        ("coriolis_matrix", "q, dq, phi", "C(q, dq, phi), the Christoffel form.", (n, n), list(d.C)),
        ("gravity", "q, phi", "g(q, phi) = dV/dq.", n, list(d.g)),
        ("regressor", "q, dq, dqr, ddqr", "Y1 with Y1 phi = M ddqr + C dqr + g (eq. 2).", (n, m), list(d.Y1)),
        ("inertia_regressor", "q, x", "Y2 with Y2 dphi = M(q, dphi) x (eq. 2).", (n, m), list(d.Y2)),
        ("potential", "q, phi", "The potential energy V(q, phi) (g = dV/dq).", None, [d.V]),
    ]
    for fname, args, doc, shape, entries in fns:
        body += _function(fname, args, doc, shape, entries, arr) + ["", ""]
    body += [
        "class Model(MechanicalModel):",
        f'    """{name}: derived from its Lagrangian by tvadapt.models.symbolic."""',
        "",
        "    name = NAME",
        "    n = N",
        "    parameter_names = PARAMETER_NAMES",
        "    time_varying = TIME_VARYING",
        "    base_parameters = BASE_PARAMETERS",
        "    notes = NOTES",
        "    physical_names = PHYSICAL_NAMES",
        "    phi0 = np.array(PHI0, dtype=float)",
        "    phi_B = np.array(PHI_B, dtype=float).reshape(len(PHI0), len(PHYSICAL_NAMES))",
        "    mass_matrix = staticmethod(mass_matrix)",
        "    coriolis_matrix = staticmethod(coriolis_matrix)",
        "    gravity = staticmethod(gravity)",
        "    regressor = staticmethod(regressor)",
        "    inertia_regressor = staticmethod(inertia_regressor)",
        "",
        "    def potential_energy(self, q, phi):",
        "        return potential(np.asarray(q, float), np.asarray(phi, float))",
        "",
        "    def __reduce__(self):",
        '        """Pickled as its module file, so that worker processes that never loaded it can unpickle it."""',
        "        from tvadapt.models.symbolic._codegen import load_model",
        "        return (load_model, (__file__,))",
        "",
        "    def phi_of_physical(self, values):",
        '        """phi = phi0 + B p for the physical quantities p (in PHYSICAL_NAMES order)."""',
        "        return self.phi0 + self.phi_B @ np.asarray(values, float)",
        "",
    ]
    return "\n".join(body)
