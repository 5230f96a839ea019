"""engine.borrow: borrowed arrays are the same memory, writes land in the caller's arrays, nothing leaks.

The compiled forms clear an array's owner so that numba counts no references on it; what must not
change is everything else: the data, shapes and strides, writes through the borrowed array or its
views, the named tuple's scalar fields. (A first version inlined the tuple form at numba's IR level,
and numba then dropped the writes made through its fields: the write-through tests below caught it.)
"""

import os
import subprocess
import sys
from typing import NamedTuple

import numpy as np
import pytest

from tvadapt.engine.borrow import borrowed, borrowed_fields, keep_alive

numba = pytest.importorskip("numba")


class Fields(NamedTuple):
    a: np.ndarray
    x: float
    n: int
    flag: bool
    m: np.ndarray


@pytest.fixture(scope="module")
def compiled():
    from tvadapt.engine import borrow
    borrow.register()

    @numba.njit
    def write_view(a):
        b = borrowed(a)
        v = b[1:3]
        for i in range(v.shape[0]):
            v[i] = 10.0 + i
        return b.shape[0]

    @numba.njit
    def write_fields(t):
        u = borrowed_fields(t)
        for i in range(u.a.shape[0]):
            u.a[i] = u.x + i
        row = u.m[1]
        row[0] = -1.0
        return u.x, u.n, u.flag, u.m.shape[0], u.m.shape[1]

    @numba.njit
    def arena_sum(n):
        arena = np.zeros(n)
        A = borrowed(arena)
        for i in range(n):
            B = np.ones(n)  # an allocation that would take the arena's memory if the arena were freed early
            A[i] = A[i] + B[i] + i
        s = 0.0
        for i in range(n):
            s += A[i]
        keep_alive(arena)
        return s

    return write_view, write_fields, arena_sum


def test_python_forms_are_the_identity():
    a = np.arange(3.0)
    t = Fields(a, 1.0, 2, True, np.zeros((2, 2)))
    assert borrowed(a) is a and borrowed_fields(t) is t and keep_alive(a) is None


def test_writes_through_a_borrowed_view_land(compiled):
    write_view, _, _ = compiled
    a = np.zeros(4)
    assert write_view(a) == 4
    np.testing.assert_array_equal(a, [0.0, 10.0, 11.0, 0.0])


def test_borrowed_fields_keep_scalars_and_write_through(compiled):
    _, write_fields, _ = compiled
    t = Fields(np.zeros(3), 2.5, 7, True, np.zeros((3, 2)))
    assert write_fields(t) == (2.5, 7, True, 3, 2)
    np.testing.assert_array_equal(t.a, [2.5, 3.5, 4.5])
    assert t.m[1, 0] == -1.0 and np.count_nonzero(t.m) == 1


def test_kept_alive_arena_is_intact(compiled):
    _, _, arena_sum = compiled
    n = 64
    assert arena_sum(n) == n + n * (n - 1) / 2  # exact in floats: small integers


def test_borrowing_leaks_nothing():
    """Every numba-runtime allocation of a compiled run is freed (NUMBA_NRT_STATS in a subprocess, read at start-up):
    the borrowed views own nothing, and the arena they come from is freed once, after keep_alive."""
    code = ("import numpy as np, numba; from numba.core.runtime import rtsys; from tvadapt.engine import borrow; "
            "borrow.register(); from tvadapt.engine.borrow import borrowed, keep_alive\n"
            "@numba.njit\n"
            "def f(n):\n"
            "    arena = np.zeros(n); A = borrowed(arena); s = 0.0\n"
            "    for i in range(n):\n"
            "        v = A[i:]; v[0] = i; s += A[i]\n"
            "    keep_alive(arena)\n"
            "    return s\n"
            "f(8); a = rtsys.get_allocation_stats(); [f(8) for _ in range(100)]; b = rtsys.get_allocation_stats(); "
            "print(b.alloc - a.alloc, b.free - a.free)")
    res = subprocess.run([sys.executable, "-c", code], env=dict(os.environ, NUMBA_NRT_STATS="1"), capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    alloc, free = map(int, res.stdout.split())
    assert alloc == free == 100  # one arena per call, each freed


def test_matrix_view_is_reshape():
    from tvadapt.engine import borrow
    from tvadapt.engine.borrow import matrix_view
    borrow.register()

    @numba.njit
    def f(v, r, c):
        M = matrix_view(v[1:1 + r * c], r, c)
        M[r - 1, c - 1] = -1.0
        return M.copy(), M.strides[0], M.strides[1]

    @numba.njit
    def g(v, r, c):
        return matrix_view(v, r, c)

    v = np.arange(13.0)
    M, s0, s1 = f(v, 3, 4)
    np.testing.assert_array_equal(M, np.r_[np.arange(1.0, 12.0), -1.0].reshape(3, 4))
    assert (s0, s1) == (32, 8) and v[12] == -1.0
    assert matrix_view(np.arange(6.0), 2, 3).shape == (2, 3)
    with pytest.raises(ValueError, match="rows \\* cols"):
        g(np.arange(5.0), 2, 3)
