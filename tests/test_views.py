"""engine.views: the kernel's two views compiled without numba's runtime are the views NumPy and numba would make.

``matrix_view`` is ``reshape`` (the same memory, shape and strides; writes land in the vector), and
``pointer_array`` is numba's ``carray`` (the same memory at a pointer, writes land), both compiled with
``_nrt=False`` as the kernel is.
"""

import ctypes

import numpy as np
import pytest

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
