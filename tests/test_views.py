"""engine.views: the kernel's two views compiled without numba's runtime are the views NumPy and numba would make.

``matrix_view`` is ``reshape`` (the same memory, shape and strides; writes land in the vector), and
``pointer_array`` is numba's ``carray`` (the same memory at a pointer, writes land), both compiled with
``_nrt=False`` as the kernel is.
"""

import ctypes

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tvadapt.engine._views import matrix_view, pointer_array

numba = pytest.importorskip("numba")


@pytest.fixture(scope="module")
def compiled():
    from tvadapt.engine import _views as views
    views.register()

    @numba.njit(_nrt=False)
    def as_matrix(v, r, c):
        M = matrix_view(v, r, c)
        M[r - 1, c - 1] = -7.0
        return M.shape[0], M.shape[1], M.strides[0], M.strides[1], M[0, c - 1], M[r - 1, 0]

    sig = numba.types.float64(numba.types.CPointer(numba.types.float64), numba.types.int64, numba.types.int64)

    @numba.cfunc(sig, _nrt=False)
    def through_pointer(p, r, c):
        v = pointer_array(p, (r * c,))
        M = pointer_array(p, (r, c))
        M[0, 1] = 5.0
        return v[1] + M[r - 1, c - 1] * 1000.0 + M.strides[0]

    return as_matrix, through_pointer


def test_matrix_view_is_reshape(compiled):
    as_matrix, _ = compiled
    v = np.arange(12.0)
    want = v.reshape((3, 4))
    r, c, s0, s1, top_right, bottom_left = as_matrix(v, 3, 4)
    assert (r, c, s0, s1) == (3, 4) + want.strides
    assert (top_right, bottom_left) == (want[0, 3], want[2, 0])
    assert v[11] == -7.0  # the write landed in the vector
    assert matrix_view(v, 3, 4).base is v  # and by Python: reshape itself (a view)


def test_pointer_array_is_carray(compiled):
    _, through_pointer = compiled
    a = np.arange(6.0)
    got = through_pointer.ctypes(a.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), 2, 3)
    assert a[1] == 5.0  # written through the matrix, read through the vector
    assert got == 5.0 + 5.0 * 1000.0 + 3 * 8


def test_pointer_array_is_compiled_only():
    with pytest.raises(TypeError, match="compiled only"):
        pointer_array(0, (1,))


# --- the views by offset and length (tvadapt.equations._views): compiled, numba's own slices of the same arrays -------

@pytest.fixture(scope="module")
def offset_views():
    """The three views compiled without the runtime, each against numba's own slice of the same arguments (numba's
    slicing is the independent reference: it normalises the bounds the views skip), and a write through each."""
    from tvadapt.engine import _views as views
    from tvadapt.equations._views import row_view, rows_view, vector_view
    views.register()

    @numba.njit(_nrt=False)
    def vec(v, a, k):
        x = vector_view(v, a, k)
        y = v[a:a + k]
        same = x.shape[0] == y.shape[0] and x.strides[0] == y.strides[0] and x.ctypes.data == y.ctypes.data
        x[k - 1] = -1.0
        return same

    @numba.njit(_nrt=False)
    def row(M, r, k):
        x = row_view(M, r, k)
        y = M[r, :k]
        same = x.shape[0] == y.shape[0] and x.strides[0] == y.strides[0] and x.ctypes.data == y.ctypes.data
        x[k - 1] = -2.0
        return same

    @numba.njit(_nrt=False)
    def rows(M, a, k):
        x = rows_view(M, a, k)
        y = M[a:a + k]
        same = (x.shape[0] == y.shape[0] and x.shape[1] == y.shape[1] and x.strides[0] == y.strides[0]
                and x.strides[1] == y.strides[1] and x.ctypes.data == y.ctypes.data)
        x[k - 1, M.shape[1] - 1] = -3.0
        return same

    return vec, row, rows


@given(n=st.integers(1, 40), data=st.data())
@settings(max_examples=60, deadline=None)
def test_offset_views_are_the_slices_they_name(offset_views, n, data):
    """Every in-range offset and length: the compiled view has the slice's data pointer, shape and strides, and a write
    through it lands where the slice says; by Python each view is that slice."""
    from tvadapt.equations._views import row_view, rows_view, vector_view
    vec, row, rows = offset_views
    a = data.draw(st.integers(0, n - 1))
    k = data.draw(st.integers(1, n - a))
    v = np.arange(float(n))
    assert vec(v, a, k) and v[a + k - 1] == -1.0
    np.testing.assert_array_equal(vector_view(np.arange(float(n)), a, k), np.arange(float(n))[a:a + k])
    cols = data.draw(st.integers(1, 6))
    M = np.arange(float(n * cols)).reshape(n, cols)
    r = data.draw(st.integers(0, n - 1))
    c = data.draw(st.integers(1, cols))
    assert row(M, r, c) and M[r, c - 1] == -2.0
    assert rows(M, a, k) and M[a + k - 1, cols - 1] == -3.0
    M2 = np.arange(float(n * cols)).reshape(n, cols)
    np.testing.assert_array_equal(row_view(M2, r, c), M2[r, :c])
    np.testing.assert_array_equal(rows_view(M2, a, k), M2[a:a + k])
