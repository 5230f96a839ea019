"""The exported C's step against the paper's laws written out here, not against tvadapt's kernel.

tests/test_export.py shows the C equals tvadapt's own step bit for bit: a faithful copy. This file checks the C against
an independent reference beside it: on the paper's single link (model (21), the hand-made Section 5 gains), one step of
the exported law from its initial state at random times and states near the trajectory is compared with the laws
transcribed from the paper (and the textbooks) in the test: (25)-(27) for taylor-adaptive (its first sample of an
interval, tau = 0 in (25)), Slotine-Li with and without a bias, the robust law (22) with (23)'s bounds, and the
PD with feed-forward on the nominal model. The desired trajectory is the C's own (its sines), read here from the
design. Tolerance 1e-12 relative (1e-9 N m absolute on torques of order 10-100 N m): the same algebra in another
order; a wrong term, sign or gain moves the torque by far more. The model translator's toy function
(tests/test_export_model.py, bitwise against numba there) is held here to its formula evaluated with Python's ``math``.
"""

from __future__ import annotations

import numpy as np
import pytest

from export_harness import CC, Law, compile_export
from test_controller import single_link
from tvadapt.controllers._build import build_design
from tvadapt.export import c_prefix, export_design

pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler (gcc or cc) on PATH")


@pytest.fixture(scope="module")
def build_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("export-reference")


def _c(build_dir, sc, controller):
    D = build_design(sc, controller, sc.plant)
    ex = export_design(D, c_prefix(f"ref_{controller}"))
    return D, Law(compile_export(ex, build_dir), ex)


def _states(D, rng, k=40):
    for _ in range(k):
        t = float(rng.uniform(0.1, 10))
        q = D.desired.value(t) + rng.uniform(-1e-3, 1e-3, 1)
        dq = D.desired.derivative(t, 1) + rng.uniform(-1e-2, 1e-2, 1)
        qd, dqd, ddqd = (float(D.desired.derivative(t, i)[0]) for i in range(3))
        e, de = q[0] - qd, dq[0] - dqd
        yield t, q, dq, dict(qd=qd, dqd=dqd, ddqd=ddqd, e=e, de=de)


def _one_step(law, t, q, dq):
    law.reset()
    r, tau, th, _ = law.step(t, q, dq)
    assert r == 1
    return tau[0], th


def test_the_c_taylor_adaptive_step_is_25_to_27(build_dir, rng):
    sc = single_link(**{"control.gains.interval": 0.01})
    D, law = _c(build_dir, sc, "taylor-adaptive")
    names = D.theta_names
    ix = {k: names.index(k) for k in ("k0[I]", "k1[I]", "friction[fv1]", "friction[fc1]", "l0[d1]", "l1[d1]")}
    k0, k1, fv, fc, l0, l1 = (D.theta0[ix[k]] for k in ix)
    g = {k: D.gamma[i] for k, i in ix.items()}
    T, Ts = D.interval, D.Ts
    cI, cd = 1.5 * (4 * np.pi) ** 2, 120 * (3 * np.pi) ** 2  # (23): sup|I''|, sup|d''| of the single link's plant
    K1, K3 = cI * T**2 / 2, cd * T**2 / 2  # (26)
    K2 = cI * T
    for t, q, dq, x in _states(D, rng):
        lam, Kv = D.lam[0], D.Kv[0]
        s = x["de"] + lam * x["e"]
        dqr, ddqr = x["dqd"] - lam * x["e"], x["ddqd"] - lam * x["de"]
        U = K1 * abs(ddqr) + 0.5 * K2 * abs(dq[0] + dqr) + K3
        tau25 = k0 * ddqr + k1 * 0.5 * (dq[0] + dqr) + fv * dq[0] + fc * np.sign(dqr) - Kv * s - l0 - U * np.sign(s)
        tau, th = _one_step(law, t, q, dq)
        assert tau == pytest.approx(tau25, rel=1e-12, abs=1e-9)
        # (27) over the first sample of the interval, s, ddqr, dq, dqr held: int_0^Ts dt = Ts, int_0^Ts t dt = Ts^2 / 2
        i0, i1 = Ts, Ts**2 / 2
        d = {"k0[I]": -g["k0[I]"] * ddqr * s * i0, "k1[I]": -g["k1[I]"] * (i1 * ddqr + 0.5 * (dq[0] + dqr) * i0) * s,
             "friction[fv1]": -g["friction[fv1]"] * dq[0] * s * i0, "friction[fc1]": -g["friction[fc1]"] * np.sign(dqr) * s * i0,
             "l0[d1]": g["l0[d1]"] * s * i0, "l1[d1]": g["l1[d1]"] * s * i1}
        for k, i in ix.items():
            assert th[i] - D.theta0[i] == pytest.approx(d[k], rel=1e-9, abs=1e-12), k


@pytest.mark.parametrize("controller, bias", [("slotine-li", False), ("slotine-li-bias", True)])
def test_the_c_slotine_li_step_is_the_textbook_law(build_dir, rng, controller, bias):
    """tau = Y theta - Kv s, Y = [ddqr, dq, sgn(dqr)] (and -1 for the bias), theta+ = theta - Gamma Y s Ts."""
    D, law = _c(build_dir, single_link(), controller)
    for t, q, dq, x in _states(D, rng):
        s = x["de"] + D.lam[0] * x["e"]
        Y = np.array([x["ddqd"] - D.lam[0] * x["de"], dq[0], np.sign(x["dqd"] - D.lam[0] * x["e"])] + ([-1.0] if bias else []))
        tau, th = _one_step(law, t, q, dq)
        assert tau == pytest.approx(Y @ D.theta0 - D.Kv[0] * s, rel=1e-12, abs=1e-9)
        np.testing.assert_allclose(th - D.theta0, -D.gamma * Y * s * D.Ts, rtol=1e-10, atol=1e-14)


def test_the_c_robust_and_pd_ff_steps_are_22_and_the_nominal_feed_forward(build_dir, rng):
    """(22) on the nominal model I = 3, fv = 0.01, fc = 3, with (23)'s bounds |I_hat - I| <= 1.5, |dI/dt| <= 1.5 4 pi,
    |d| <= 120; the PD with feed-forward: the nominal model along the desired trajectory minus Kv s."""
    R, robust = _c(build_dir, single_link(), "robust")
    P, pdff = _c(build_dir, single_link(), "pd-ff")
    cI_err, dI, dmax = 1.5, 1.5 * 4 * np.pi, 120.0
    for t, q, dq, x in _states(R, rng):
        s = x["de"] + R.lam[0] * x["e"]
        dqr, ddqr = x["dqd"] - R.lam[0] * x["e"], x["ddqd"] - R.lam[0] * x["de"]
        U = cI_err * abs(ddqr) + 0.5 * dI * abs(dq[0] + dqr) + dmax
        ref = 3.0 * ddqr + 0.01 * dq[0] + 3.0 * np.sign(dq[0]) - R.Kv[0] * s - U * np.sign(s)
        assert _one_step(robust, t, q, dq)[0] == pytest.approx(ref, rel=1e-12, abs=1e-9)
        ref = 3.0 * x["ddqd"] + 0.01 * x["dqd"] + 3.0 * np.sign(x["dqd"]) - P.Kv[0] * (x["de"] + P.lam[0] * x["e"])
        assert _one_step(pdff, t, q, dq)[0] == pytest.approx(ref, rel=1e-12, abs=1e-9)


def test_the_translated_model_function_is_its_formula(tmp_path):
    """tests/test_export_model.py shows the translated C equals numba's compile of the same source bit for bit; here
    the C is held to the formula evaluated entry by entry with Python's ``math`` (``x ** -2`` as ``1 / (x x)``,
    ``x ** 2.5`` as ``x^2 sqrt(x)``, ``x ** 5`` and ``c ** 3`` as products): to 1e-12 of each entry's largest term,
    the rounding of a few operations in another order."""
    import ctypes
    import importlib.util
    import math
    import subprocess
    import textwrap

    from export_harness import FLAGS
    from test_export_model import MODEL, Toy
    from tvadapt.export._c_model import model_function_c
    from tvadapt.export._emit import _snippet

    path = tmp_path / "toy_model.py"
    path.write_text(MODEL)
    spec = importlib.util.spec_from_file_location("toy_model_ref", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    c = model_function_c(Toy(mod), "regressor", "tva_regressor")
    sign = "static double tva_sign(double x) { return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : (x == 0.0 ? 0.0 : x)); }\n"
    src = "#include <math.h>\n" + _snippet("ipow.c") + sign + c + textwrap.dedent("""
        void call(const double *q, const double *dq, const double *dqr, const double *ddqr, double *out) {
            tva_regressor(0, q, dq, dqr, ddqr, out);
        }
        """)
    (tmp_path / "toy.c").write_text(src)
    subprocess.run([CC, *FLAGS, "-fPIC", "-shared", "-o", str(tmp_path / "libtoy.so"), str(tmp_path / "toy.c"), "-lm"], check=True)
    lib = ctypes.CDLL(str(tmp_path / "libtoy.so"))
    P = ctypes.POINTER(ctypes.c_double)
    rng = np.random.default_rng(11)
    for _ in range(300):
        q, dq, dqr, ddqr = (rng.normal(0.0, 2.0, 2) for _ in range(4))
        out = np.empty((2, 2))
        lib.call(*(v.ctypes.data_as(P) for v in (q, dq, dqr, ddqr, out)))
        cq = math.cos(q[0])
        a = abs(dq[0])
        sgn = int(dqr[1] > 0) - int(dqr[1] < 0)
        terms00 = (ddqr[0] * cq * cq * cq, math.sqrt(abs(dq[1])), -1.0 / (q[1] * q[1]))
        terms01 = (a * a * math.sqrt(a) / (1.0 + q[0] * q[0]), float(sgn))
        terms11 = (math.sin(q[1] - dqr[0]) * ddqr[1] ** 2 * ddqr[1] ** 2 * ddqr[1], -2.0 * math.exp(-q[0] * q[0]) / 3.0)
        for (i, j), terms in (((0, 0), terms00), ((0, 1), terms01), ((1, 0), terms11), ((1, 1), terms11)):
            scale = max(abs(x) for x in terms)
            assert abs(out[i, j] - math.fsum(terms)) <= 1e-12 * scale, (i, j, out[i, j], terms)
