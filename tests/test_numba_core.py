"""The numerical core is plain functions that numba compiles unchanged (no second copy).

Every plain function of the core modules is replaced by its ``numba.njit`` version (so that calls
between them resolve to compiled code: numba binds globals at compile time) and must agree with
the pure-Python run on the same random inputs, computed before the swap: to 1e-13 relative
(LLVM's sin/cos may differ from NumPy's in the last ulp).
"""

import inspect

import numpy as np
import pytest

numba = pytest.importorskip("numba")

from tvadapt.equations import _law as core  # noqa: E402
from tvadapt.equations import _projection as projection  # noqa: E402
from tvadapt.equations import _taylor as taylor  # noqa: E402
from tvadapt.models import _base as base  # noqa: E402
from tvadapt.models import _single_link as single_link  # noqa: E402
from tvadapt.models import _two_link as two_link  # noqa: E402

MODULES = (projection, taylor, core, base, single_link, two_link)


@pytest.fixture
def compile_core(monkeypatch):
    def install():
        for mod in MODULES:
            for name, f in list(vars(mod).items()):
                if inspect.isfunction(f) and f.__module__ == mod.__name__:
                    monkeypatch.setattr(mod, name, numba.njit(f))
    return install


def close(a, b):
    if isinstance(a, tuple):
        for x, y in zip(a, b, strict=True):
            close(x, y)
        return
    np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-13, atol=1e-13)


def run_both(compile_core, calls):
    """``calls``: list of (module, function name, args); Python first, then compiled."""
    ref = [getattr(m, n)(*a) for m, n, a in calls]
    compile_core()
    for (m, n, a), r in zip(calls, ref, strict=True):
        f = getattr(m, n)
        assert hasattr(f, "py_func"), f"{n} was not compiled"
        close(f(*a), r)


def test_models_compile(compile_core, rng):
    calls = []
    for mod, n, m in ((single_link, 1, 1), (two_link, 2, 3)):
        q, dq, dqr, ddqr = (rng.normal(size=n) for _ in range(4))
        phi = rng.uniform(0.2, 3.0, m)
        calls += [(mod, "mass_matrix", (q, phi)), (mod, "coriolis_matrix", (q, dq, phi)), (mod, "gravity", (q, phi)),
                  (mod, "regressor", (q, dq, dqr, ddqr)), (mod, "inertia_regressor", (q, dqr))]
    calls.append((base, "friction_regressor", (dq, dqr)))
    run_both(compile_core, calls)


def test_law_compiles(compile_core, rng):
    n, m = 2, 3
    s, q = rng.normal(size=n), rng.normal(size=n)
    Y1, Y2, Yf = rng.normal(size=(n, m)), rng.normal(size=(n, m)), rng.normal(size=(n, 2 * n))
    coef_param = np.array([0, 1, 2, 0, 1], np.int64)
    coef_order = np.array([0, 0, 0, 1, 1], np.int64)
    fric_col = np.arange(2 * n, dtype=np.int64)
    dist_joint = np.array([0, 1, 0, 1], np.int64)
    dist_order = np.array([0, 0, 1, 1], np.int64)
    N = 5 + 2 * n + 4
    theta, gamma = rng.normal(size=N), rng.uniform(0.1, 2, N)
    w = taylor.basis(0.003, 3)
    wi = taylor.basis_integral(0.003, 0.005, 3)
    idx = (coef_param, coef_order, fric_col, dist_joint, dist_order)
    bounds = (rng.uniform(0, 1, m), rng.uniform(0, 1, m), rng.uniform(0, 1, n))
    calls = [(core, "law_torque", (s, Y1, Y2, Yf, theta, w, np.array([10.0, 5.0]), *idx, *bounds, bl, np.empty((n, N))))
             for bl in (0.0, 0.3)]
    calls.append((core, "law_increment", (s, Y1, Y2, Yf, wi, gamma, *idx, np.empty((n, N)))))
    calls.append((core, "tracking_errors", (q, s, rng.normal(size=n), rng.normal(size=n), rng.normal(size=n),
                                            np.array([3.0, 4.0]))))
    run_both(compile_core, calls)


def test_taylor_and_projection_compile(compile_core, rng):
    N = 6
    group = np.array([0, 0, 1, 1, 2, 2], np.int64)
    centre, hw = rng.normal(size=N), rng.uniform(0.5, 2.0, N)
    gamma = rng.uniform(0.1, 3.0, N)
    eps, qx = np.array([0.1, 0.2, 0.5]), np.array([2.0, 4.0, 8.0])
    calls = [(taylor, "basis", (0.7, 4, np.empty(4))), (taylor, "basis_integral", (0.1, 0.3, 4)),
             (taylor, "taylor_shift", (rng.normal(size=3), 0.01)), (taylor, "taylor_shift", (rng.normal(size=(3, 2)), 0.01))]
    for _ in range(20):
        theta = centre + 0.5 * hw * rng.uniform(-1, 1, N)
        step = rng.normal(size=N) * 3.0
        calls.append((projection, "project_step", (theta, step, gamma, centre, hw, eps, qx, group, 3)))
        calls.append((projection, "clip_to_set", (theta + step, gamma, centre, hw, eps, qx, group, 3)))
    run_both(compile_core, calls)
