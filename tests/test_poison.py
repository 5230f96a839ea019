"""A controller that cannot be poisoned: a finite but absurd measurement is refused or bounded (docs/reliability.md).

The rule (``tvadapt.engine._kernel.control_step_into``, the C's ``tva_control_step``): a step whose torque would not be
finite or exceed ``TORQUE_BOUND`` (1e150) in magnitude, or whose new estimates would not be finite, is refused:
``Controller.step`` raises a one-line ValueError (compiled and ``engine="python"``), the exported C's step returns 3,
and nothing is written (estimates, count, t0, the commands in flight, tau). Before the rule, one step with
q = [1e300, 1e300] on paper-two-link gave a torque of -4.35e304 N m and infinite estimates, and every later step inf.

Checked here against a controller that never saw the bad measurement (the same scenario, its own instance, the same
normal measurements): after a refusal the next normal steps are equal to it bit for bit (an exact claim: the state is
untouched, so the same operations run on the same numbers). After an accepted extreme measurement the state is finite
and the torque finite and within the bound (a property over hypothesis's extreme values).
"""

from __future__ import annotations

import re
import warnings
from importlib import resources

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tvadapt
from export_harness import CC, Law, compile_export
from tvadapt.engine import _kernel as kernel
from tvadapt.engine._build import numba_available
from tvadapt.export import c_prefix, export_design
from tvadapt.scenarios import with_settings

needs_numba = pytest.mark.skipif(not numba_available(), reason="the compiled step needs numba")
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler")
# the scenarios: the paper's arm (sines), and its twin with a sample of computation delay, whose law predicts over it
# through the design model (the state carries the commands in flight)
CASES = {"sines": "paper-two-link", "model-prediction": "sep-two-link-delay"}
# the two (a position of 1e300 rad, a velocity of 1e200 rad/s) and more finite extremes
ABSURD = [("q", 1e300), ("dq", 1e200), ("q", -1e300), ("dq", -1e200), ("q", np.finfo(float).max), ("dq", -np.finfo(float).max)]
K_BAD = 12  # the sample whose measurement is corrupted (after an interval's worth of adaptation has begun)


def _scenario(case):
    sc = with_settings(tvadapt.scenario(CASES[case]), {"loop.duration": 0.05})
    return sc, tvadapt.simulate(sc)  # the normal measurements: a closed-loop run's (q_meas, dq_meas)


_RUNS = {}


def _run(case):
    if case not in _RUNS:
        _RUNS[case] = _scenario(case)
    return _RUNS[case]


def _bad(run, k, which, value, joint=0):
    """Sample k's measurement with ``which`` (q or dq) of ``joint`` replaced by ``value`` (joint 0: both scenarios
    control it; paper-two-link's joint 1 is open loop, its measurement checked for finiteness only)."""
    q, dq = run.q_meas[k].copy(), run.dq_meas[k].copy()
    (q if which == "q" else dq)[joint] = value
    return q, dq


def _same_state(a, b):
    """Two ControllerStates equal bit for bit (estimates, count, t0, the commands in flight)."""
    assert a.theta.tobytes() == b.theta.tobytes() and a.count == b.count and a.t0 == b.t0
    assert (a.sent is None and b.sent is None) or np.asarray(a.sent).tobytes() == np.asarray(b.sent).tobytes()


def _engines():
    return ["auto", "python"] if numba_available() else ["python"]


@pytest.mark.parametrize("engine", _engines())
@pytest.mark.parametrize("case", list(CASES))
def test_an_absurd_measurement_is_refused_and_the_next_steps_equal_a_clean_controller(case, engine):
    sc, run = _run(case)
    clean, hit = tvadapt.make_controller(sc, engine=engine), tvadapt.make_controller(sc, engine=engine)
    assert clean.compiled == hit.compiled == (engine == "auto")
    for k in range(K_BAD):
        t = float(run.t[k])
        assert np.array_equal(clean.step(t, run.q_meas[k], run.dq_meas[k]), hit.step(t, run.q_meas[k], run.dq_meas[k]))
    t = float(run.t[K_BAD])
    for which, value in ABSURD:
        before = hit.state
        q, dq = _bad(run, K_BAD, which, value)
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # the refusal is the one answer: no overflow warning on the way
            with pytest.raises(ValueError, match=r"step refused at t = .*the controller's state is unchanged") as err:
                hit.step(t, q, dq)
        assert "\n" not in str(err.value) and len(str(err.value)) < 400
        _same_state(hit.state, before)
        # the array fast path and the converted path (a list) answer alike
        with pytest.raises(ValueError, match="step refused"):
            hit.step(t, q.tolist(), dq.tolist())
        _same_state(hit.state, before)
    for k in range(K_BAD, run.t.shape[0]):  # the normal measurements again: bit for bit the clean controller
        t = float(run.t[k])
        a, b = clean.step(t, run.q_meas[k], run.dq_meas[k]), hit.step(t, run.q_meas[k], run.dq_meas[k])
        assert a.tobytes() == b.tobytes(), f"sample {k}: {a} vs {b}"
    _same_state(clean.state, hit.state)


def test_the_compiled_and_python_steps_refuse_the_same_and_agree_after():
    """The refusal is one rule: the compiled step and the Python step refuse the same measurement and step on alike."""
    if not numba_available():
        pytest.skip("the compiled step needs numba")
    sc, run = _run("sines")
    c, p = tvadapt.make_controller(sc), tvadapt.make_controller(sc, engine="python")
    for k in range(run.t.shape[0]):
        t = float(run.t[k])
        if k % 7 == 3:
            q, dq = _bad(run, k, "q" if k % 2 else "dq", 1e300 if k % 2 else 1e200)  # joint 0: the controlled one
            for ctrl in (c, p):
                with pytest.raises(ValueError, match="step refused"):
                    ctrl.step(t, q, dq)
        a, b = c.step(t, run.q_meas[k], run.dq_meas[k]), p.step(t, run.q_meas[k], run.dq_meas[k])
        assert a.tobytes() == b.tobytes()
    _same_state(c.state, p.state)


EXTREMES = [1e300, -1e300, 1e200, 1e154, 1e150, 1e100, 1e50, 1e20, 1e10, 1e5, 5e-324, np.finfo(float).max,
            -np.finfo(float).max, np.finfo(float).tiny]


@needs_numba
@settings(max_examples=150, deadline=None, derandomize=True)
@given(which=st.sampled_from(["q", "dq"]), joint=st.integers(0, 1),
       value=st.one_of(st.sampled_from(EXTREMES), st.floats(allow_nan=False, allow_infinity=False)),
       other=st.one_of(st.none(), st.sampled_from(EXTREMES)))
def test_any_finite_measurement_is_refused_or_bounded(which, joint, value, other):
    """Any finite measurement: refused (the state unchanged, the next normal step that of a clean controller) or
    accepted with a finite state and a finite torque within the bound."""
    sc, run = _run("sines")
    ctrl = _prepared(sc, run)
    start = ctrl.state
    q, dq = _bad(run, K_BAD, which, value, joint)
    if other is not None:  # a second entry corrupted too (the other vector, the other joint)
        (dq if which == "q" else q)[1 - joint] = other
    try:
        tau = ctrl.step(float(run.t[K_BAD]), q, dq)
    except ValueError as e:
        assert "step refused" in str(e)
        _same_state(ctrl.state, start)
        nxt = ctrl.step(float(run.t[K_BAD]), run.q_meas[K_BAD], run.dq_meas[K_BAD])
        assert nxt.tobytes() == _REFERENCE["sines"].tobytes()
    else:
        assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= kernel.TORQUE_BOUND)
        s = ctrl.state
        assert np.all(np.isfinite(s.theta)) and np.isfinite(s.t0)
        assert s.sent is None or np.all(np.isfinite(s.sent))
    ctrl.state = start


_PREPARED, _REFERENCE = {}, {}


def _prepared(sc, run):
    """A compiled controller stepped over the normal samples before K_BAD (and the clean torque of sample K_BAD)."""
    if "sines" not in _PREPARED:
        c = tvadapt.make_controller(sc)
        for k in range(K_BAD):
            c.step(float(run.t[k]), run.q_meas[k], run.dq_meas[k])
        clean = tvadapt.make_controller(sc)
        for k in range(K_BAD + 1):
            ref = clean.step(float(run.t[k]), run.q_meas[k], run.dq_meas[k])
        _PREPARED["sines"], _REFERENCE["sines"] = c, ref
    return _PREPARED["sines"]


@needs_cc
@pytest.mark.parametrize("case", list(CASES))
def test_the_exported_c_refuses_the_same_and_steps_on_like_a_clean_controller(tmp_path, case):
    """The exported C's step: 3 for the absurd measurements, nothing written (tau keeps the caller's fill, the
    estimates theirs), then the normal steps equal to a tvadapt controller that never saw them, bit for bit."""
    sc, run = _run(case)
    clean = tvadapt.make_controller(sc)
    ex = export_design(clean.design, c_prefix(f"poison_{case}"))
    m = re.search(rf"#define {ex.prefix.upper()}_TORQUE_BOUND (\S+)", ex.header)
    assert m and float(m.group(1)) == kernel.TORQUE_BOUND  # the header states the bound its step refuses beyond
    law = Law(compile_export(ex, tmp_path), ex)
    law.reset()
    for k in range(run.t.shape[0]):
        t = float(run.t[k])
        if k == K_BAD:
            th_before = law.step(t, run.q_meas[k], run.dq_meas[k] * np.nan)[2]  # 0: a non-finite one, nothing written
            for which, value in ABSURD:
                r, tau, th, _ = law.step(t, *_bad(run, k, which, value))
                assert r == 3, f"{which} = {value}: the C step returned {r}"
                assert np.all(tau == -12345.0) and th.tobytes() == th_before.tobytes()
        r, tau, _, _ = law.step(t, run.q_meas[k], run.dq_meas[k])
        ref = clean.step(t, run.q_meas[k], run.dq_meas[k])
        assert r == 1 and tau.tobytes() == ref.tobytes(), f"sample {k}: C {tau} vs tvadapt {ref}"
    r, tau, th, _ = law.step(0.0, *_bad(run, 0, "q", 1e100))  # accepted: a torque of ~4e104, within the bound
    assert r == 1 and np.all(np.abs(tau) <= kernel.TORQUE_BOUND) and np.all(np.isfinite(th))


def test_the_c_bound_is_the_kernels():
    """The exported C's TVA_TORQUE_BOUND (law.c's refusal, generated before it) is tvadapt.engine._kernel.TORQUE_BOUND,
    and law.c itself defines none of its own."""
    text = resources.files("tvadapt.export").joinpath("law.c").read_text()
    assert "#define TVA_TORQUE_BOUND" not in text
    from tvadapt.controllers._build import build_design
    sc = tvadapt.scenario("paper-two-link")
    source = export_design(build_design(sc, None, sc.plant), "bound").source
    m = re.search(r"#define TVA_TORQUE_BOUND (\S+)", source)
    assert m and float.fromhex(m.group(1)) == kernel.TORQUE_BOUND  # the exact bits, as every constant of the export
    assert kernel.TORQUE_BOUND ** 2 * 5e7 < np.finfo(float).max  # the stated reason: squares over 5e7 samples finite


@pytest.mark.parametrize("engine", _engines())
def test_a_loop_whose_law_would_command_beyond_the_bound_ends_refused(engine):
    """The sampled loop: Kv Ts / I = 700 is unstable; the sample whose torque would pass 1e150 ends the run as diverged,
    'the controller refused its step', its command not sent (NaN in the log), every earlier command finite and within
    the bound. Independently of the law: pd-ff's torque holds -Kv s, and at that sample Kv |s| > 1e150."""
    sc = with_settings(tvadapt.scenario("paper-single-link"), {"controllers.pd-ff.Kv": [1.0e6], "loop.duration": 0.5})
    r = tvadapt.simulate(sc, "pd-ff", engine="compiled" if engine == "auto" else "python")
    assert r.status == "diverged" and not r.complete
    assert r.message.startswith(f"the controller refused its step at t = {r.t[-1]:.6g} s")
    assert np.all(np.isnan(r.tau_cmd[-1])) and np.all(np.isfinite(r.tau_cmd[:-1]))
    assert np.all(np.abs(r.tau_cmd[:-1]) <= kernel.TORQUE_BOUND) and np.all(np.isfinite(r.theta))
    lam, Kv = r.design.lam[0], 1.0e6
    e = r.q_meas[-1, 0] - r.qd[-1, 0]
    s = (r.dq_meas[-1, 0] - r.dqd[-1, 0]) + lam * e
    assert Kv * abs(s) > kernel.TORQUE_BOUND
