"""The C export's generated code (export/_emit.py) against what docs/export.md and the header promise, derived here.

tests/test_export.py holds the exported law to tvadapt's step bit for bit inside the loop; this file checks what that
comparison does not read: the prefix rule, the arrays' C99 form, the header's sizes and documented index ranges
(worked out by hand: the two-link arm, n = 2 joints, nc = 1 controlled; the filling arm, n = nc = 3), the estimates'
names through the C (a name with a quote and a backslash included), the desired trajectory given against the
design's own trajectory (the C's sines and NumPy's agree to 1e-9 relative, 1e-12 of the torque absolute), pd-ff's
constant estimates, and an export without sines (the filling arm's quintic ramps: no ``<prefix>_step``).
"""

from __future__ import annotations

import ctypes
import dataclasses
import re

import numpy as np
import pytest

import tvadapt
from export_harness import CC, Law, compile_export
from tvadapt.controllers._build import build_design
from tvadapt.export import c_prefix, export_design
from tvadapt.export._emit import _array

pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler (gcc or cc) on PATH")


@pytest.fixture(scope="module")
def build_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("emit")


@pytest.mark.parametrize("text, want", [("paper-two-link", "paper_two_link"), ("Panda.Pick Place", "panda_pick_place"),
                                        ("9lives", "c_9lives"), ("--", "c_"), ("_x_", "x"), ("a__b", "a__b")])
def test_the_prefix_is_a_c_identifier(text, want):
    assert c_prefix(text) == want
    assert re.fullmatch(r"[a-z_][a-z0-9_]*", c_prefix(text))


def test_arrays_are_c99():
    assert _array("double", "x", []) == "static const double x[1] = {0.0};"  # no empty arrays in C99: one unused element
    assert _array("long long", "e", []) == "static const long long e[1] = {0LL};"
    assert _array("long long", "i", [3, -1]) == "static const long long i[2] = {3LL, -1LL};"
    got = _array("double", "d", [0.5, -2.0])
    body = got.removeprefix("static const double d[2] = {").removesuffix("};")
    assert [float.fromhex(v) for v in body.split(", ")] == [0.5, -2.0]  # exact: hexadecimal literals


def _two_link():
    return tvadapt.scenario("paper-two-link")


def test_the_header_states_the_sizes_and_ranges(build_dir):
    sc = _two_link()
    D = build_design(sc, "taylor-adaptive", sc.plant)
    ex = export_design(D, "tl")
    N = len(D.theta_names)
    assert (ex.n, ex.nc, ex.N, ex.sines, ex.theta_names) == (2, 1, N, True, tuple(D.theta_names))
    h = ex.header
    for line in ("#define TL_N_JOINTS 2", "#define TL_N_CONTROLLED 1", f"#define TL_N_ESTIMATES {N}",
                 f"double theta[{N}];", "double qd[1], dqd[1], ddqd[1];", "double s[1];", "double robust[1];",
                 "int tl_step(tl_state *st, double t, const double *q, const double *dq, double *tau);"):
        assert line in h, line
    assert "desired[0..0] = qd,\n * [1..1] = dqd, [2..2] = ddqd" in h
    assert "tau[2] from q[2], dq[2]" in h
    assert re.search(r"#define TL_TS (\S+) /\* 0\.002 s, the sample period \*/", h)
    assert float.fromhex(re.search(r"#define TL_TS (\S+)", h).group(1)) == D.Ts == 0.002
    assert f"Estimates ({N}), in order:" in h and ", ".join(D.theta_names) in h
    fa = tvadapt.scenario("filling-arm")
    h3 = export_design(build_design(fa, None, fa.plant), "fa").header
    assert "desired[0..2] = qd,\n * [3..5] = dqd, [6..8] = ddqd" in h3 and "tau[3] from q[3], dq[3]" in h3
    assert "double qd[3], dqd[3], ddqd[3];" in h3


def test_the_estimates_names_through_the_c(build_dir):
    sc = _two_link()
    D = build_design(sc, "taylor-adaptive", sc.plant)
    names = list(D.theta_names)
    names[0], names[1] = 'say "k0"', "back\\slash"
    D = dataclasses.replace(D, theta_names=tuple(names))
    ex = export_design(D, "named")
    lib = ctypes.CDLL(str(compile_export(ex, build_dir)))
    lib.named_estimate_name.restype = ctypes.c_char_p
    lib.named_estimate_name.argtypes = [ctypes.c_int]
    assert [lib.named_estimate_name(i).decode() for i in range(len(names))] == names
    assert lib.named_estimate_name(-1) is None and lib.named_estimate_name(len(names)) is None


def test_the_desired_trajectory_given_is_the_sines_step(build_dir, rng):
    """<prefix>_step_desired with the design's qd, dqd, ddqd (NumPy's evaluation of the sines) gives the torque of
    <prefix>_step (the C's own sines), to 1e-12 of the torque's size (the sines evaluated by two libraries); the state
    advanced by the one is the state the other advances."""
    sc = _two_link()
    D = build_design(sc, "taylor-adaptive", sc.plant)
    ex = export_design(D, "given")
    law = Law(compile_export(ex, build_dir), ex)
    lib = law.lib
    P = ctypes.POINTER(ctypes.c_double)
    size = ctypes.sizeof(ctypes.c_double) * 100000
    a, b = ctypes.create_string_buffer(size), ctypes.create_string_buffer(size)
    lib.given_init(a)
    lib.given_init(b)
    for _ in range(30):
        t = float(rng.uniform(0, 10))
        q = rng.uniform(-1, 1, 2)
        dq = rng.uniform(-1, 1, 2)
        q[D.joints], dq[D.joints] = D.desired.value(t) + 1e-2, D.desired.derivative(t, 1) - 1e-1
        desired = np.concatenate([D.desired.derivative(t, i) for i in range(3)])
        ta, tb = np.zeros(2), np.zeros(2)
        assert lib.given_step(a, ctypes.c_double(t), q.ctypes.data_as(P), dq.ctypes.data_as(P), ta.ctypes.data_as(P)) == 1
        assert lib.given_step_desired(b, ctypes.c_double(t), q.ctypes.data_as(P), dq.ctypes.data_as(P),
                                      desired.ctypes.data_as(P), tb.ctypes.data_as(P)) == 1
        np.testing.assert_allclose(tb, ta, rtol=1e-9, atol=1e-12 * max(1.0, np.abs(ta).max()))
        bad = q.copy()
        bad[1] = np.nan
        assert lib.given_step_desired(b, ctypes.c_double(t), bad.ctypes.data_as(P), dq.ctypes.data_as(P),
                                      desired.ctypes.data_as(P), tb.ctypes.data_as(P)) == 0
        assert lib.given_step(a, ctypes.c_double(np.inf), q.ctypes.data_as(P), dq.ctypes.data_as(P), ta.ctypes.data_as(P)) == 0


def test_pd_ff_exports_its_constant_estimates(build_dir, rng):
    """pd-ff adapts nothing: its estimates (the nominal model's) stay at their initial values through every step, and
    its torque is tvadapt's Controller.step's."""
    sc = _two_link()
    D = build_design(sc, "pd-ff", sc.plant)
    ex = export_design(D, "pdff")
    law = Law(compile_export(ex, build_dir), ex)
    ctl = tvadapt.make_controller(sc, "pd-ff")
    law.reset()
    for _ in range(10):
        t = float(rng.uniform(0, 5))
        q, dq = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2)
        r, tau, th, _ = law.step(t, q, dq)
        assert r == 1
        np.testing.assert_array_equal(th, D.theta0)
        np.testing.assert_array_equal(tau, ctl.step(t, q, dq))


def test_an_export_of_an_expression_trajectory_has_no_sines_step(build_dir):
    """Sines and ramps are evaluated by the C itself (<prefix>_step); an expression in t is not: only _step_desired."""
    from tvadapt.scenarios import with_settings
    sc = tvadapt.scenario("filling-arm")
    ramped = export_design(build_design(sc, None, sc.plant), "ramped")
    assert ramped.sines is True and "int ramped_step(" in ramped.header
    sc = with_settings(sc, {"control.desired": ["0.2 + 0.1*sin(t)", -0.9, 0.7]})
    ex = export_design(build_design(sc, None, sc.plant), "expr")
    assert ex.sines is False
    assert "int expr_step(" not in ex.header and "int expr_step_desired(" in ex.header
    assert "no <prefix>_step: the scenario's desired trajectory is not sines and ramps" in ex.header
    lib = ctypes.CDLL(str(compile_export(ex, build_dir)))
    assert not hasattr(lib, "expr_step") and hasattr(lib, "expr_step_desired")


def test_a_robot_described_as_data_exports_its_recursion(build_dir, rng):
    """The Panda (a URDF chain: the recursive regressor over its data) exports recursive.c with its context, and the
    C's step with the desired trajectory given is Controller.step's at random states, to 1e-9 of the torque (the
    rows evaluated by NumPy here, the trajectory by tvadapt's compiled step there); a model over data of another
    module is refused."""
    from types import SimpleNamespace

    from tvadapt.export import ExportError
    sc = tvadapt.scenario("panda-pick-place")
    D = build_design(sc, None, sc.plant)
    ex = export_design(D, "arm7")
    assert "#define TVA_H_N " in ex.source and "double ctx[" in ex.header
    assert ex.sines  # the pick and place's ramps are evaluated by the C too: <prefix>_step exists
    lib = ctypes.CDLL(str(compile_export(ex, build_dir)))
    P = ctypes.POINTER(ctypes.c_double)
    st = ctypes.create_string_buffer(8 * 1_000_000)
    lib.arm7_init(st)
    ctl = tvadapt.make_controller(sc)
    for k in range(5):
        t = sc.loop.Ts * k
        q = D.desired.value(t) + rng.uniform(-1e-2, 1e-2, 7)
        dq = D.desired.derivative(t, 1) + rng.uniform(-1e-1, 1e-1, 7)
        td = t + D.lookahead * D.Ts
        desired = np.concatenate([D.desired.derivative(td, i) for i in range(3)])
        tau = np.zeros(7)
        assert lib.arm7_step_desired(st, ctypes.c_double(t), q.ctypes.data_as(P), dq.ctypes.data_as(P),
                                     desired.ctypes.data_as(P), tau.ctypes.data_as(P)) == 1
        want = ctl.step(t, q, dq)
        np.testing.assert_allclose(tau, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())
    other = dataclasses.replace(D, model=SimpleNamespace(name="m", context=[0.0], context_module="elsewhere"))
    with pytest.raises(ExportError, match="model 'm': its functions are elsewhere over data; the C export supports "
                                          "tvadapt.models._recursive's only"):
        export_design(other, "other")
