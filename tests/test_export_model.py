"""The model translator of the C export (tvadapt.export._c_model): a model function as C, bitwise equal to numba's.

The built-in and the derived models are covered inside the closed loop (tests/test_export.py); this file covers the
constructs they do not use: integer powers (numba's exponentiation by squaring, negative exponents too), a float
power, ``abs``, a chained assignment, ``np.zeros`` as the result; and the one-line error for anything else.
"""

from __future__ import annotations

import ctypes
import importlib.util
import subprocess
import textwrap

import numpy as np
import pytest

from export_harness import CC, FLAGS
from tvadapt.engine._build import numba_available
from tvadapt.engine._models import into_source
from tvadapt.export import ExportError
from tvadapt.export._c_model import model_function_c

MODEL = '''
import numpy as np


def regressor(q, dq, dqr, ddqr):
    c = np.cos(q[0])
    Y = np.empty((2, 2))
    Y[0, 0] = ddqr[0] * c ** 3 + np.sqrt(abs(dq[1])) - q[1] ** -2
    Y[0, 1] = abs(dq[0]) ** 2.5 / (1.0 + q[0] * q[0]) + np.sign(dqr[1])
    Y[1, 0] = Y[1, 1] = np.sin(q[1] - dqr[0]) * ddqr[1] ** 5 - 2 * np.exp(-q[0] ** 2) / 3
    return Y


def inertia_regressor(q, x):
    return np.zeros((2, 2))


def looped(q, dq, dqr, ddqr):
    Y = np.empty((2, 2))
    for i in range(2):
        Y[i, i] = q[i]
    return Y
'''


class Toy:
    name, n, m = "toy", 2, 2

    def __init__(self, mod):
        self.regressor = mod.regressor
        self.inertia_regressor = mod.inertia_regressor


@pytest.fixture
def toy(tmp_path):
    path = tmp_path / "toy_model.py"
    path.write_text(MODEL)
    spec = importlib.util.spec_from_file_location("toy_model", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.skipif(CC is None, reason="no C compiler (gcc or cc) on PATH")
@pytest.mark.skipif(not numba_available(), reason="the reference is the numba-compiled function")
def test_translated_function_is_bitwise_numbas(toy, tmp_path):
    import numba

    from tvadapt.export._emit import _snippet
    c = model_function_c(Toy(toy), "regressor", "tva_regressor")
    assert "tva_ipow(" in c and "pow(" in c.replace("tva_ipow(", "")
    sign = "static double tva_sign(double x) { return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : (x == 0.0 ? 0.0 : x)); }\n"
    src = "#include <math.h>\n" + _snippet("ipow.c") + sign + c + textwrap.dedent("""
        void call(const double *q, const double *dq, const double *dqr, const double *ddqr, double *out) {
            tva_regressor(0, q, dq, dqr, ddqr, out);
        }
        """)
    (tmp_path / "toy.c").write_text(src)
    subprocess.run([CC, *FLAGS, "-fPIC", "-shared", "-o", str(tmp_path / "libtoy.so"), str(tmp_path / "toy.c"), "-lm"], check=True)
    lib = ctypes.CDLL(str(tmp_path / "libtoy.so"))
    ns = dict(toy.__dict__)
    exec(into_source(toy.regressor), ns)
    ref = numba.njit(fastmath=False, error_model="numpy")(ns["regressor_into"])
    rng = np.random.default_rng(7)
    P = ctypes.POINTER(ctypes.c_double)
    for _ in range(300):
        q, dq, dqr, ddqr = (rng.normal(0.0, 2.0, 2) for _ in range(4))
        a, b = np.empty((2, 2)), np.empty((2, 2))
        ref(q, dq, dqr, ddqr, a)
        lib.call(*(v.ctypes.data_as(P) for v in (q, dq, dqr, ddqr, b)))
        np.testing.assert_array_equal(b, a)
    assert "for (i = 0; i < 4; i++) out[i] = 0.0;" in model_function_c(Toy(toy), "inertia_regressor", "f")


def test_a_model_function_without_source_is_a_one_line_error(toy):
    m = Toy(toy)
    m.regressor = np.cos  # not a Python function: nothing to translate
    with pytest.raises(ExportError) as err:
        model_function_c(m, "regressor", "f")
    assert "\n" not in str(err.value) and "model 'toy': regressor is not a plain function" in str(err.value)


def test_an_unsupported_statement_is_a_one_line_error(toy):
    m = Toy(toy)
    m.regressor = toy.looped
    with pytest.raises(ExportError) as err:
        model_function_c(m, "regressor", "f")
    msg = str(err.value)
    assert "\n" not in msg and "model 'toy': regressor" in msg and "for i in range(2)" in msg and "not supported" in msg
