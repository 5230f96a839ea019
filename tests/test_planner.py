"""A planner drives the controller: ``Controller.step(t, q, dq, desired=rows)``, compiled for every model and every
trajectory, against the Python step and against the exported C's ``<prefix>_step_desired``, bit for bit.

Bitwise is the claim: the compiled step and the Python step run the same kernel function on the same rows (the
rows are an input, so nothing about how they were made can differ), and the C is held to the kernel statement by
statement (tests/test_export.py); the planner's rows here are a jerk-limited motion of the kind ruckig makes
(piecewise cubic in t), computed in closed form by the test, so that the comparison does not depend on how the
rows were produced.
"""

from __future__ import annotations

import numpy as np
import pytest

import tvadapt
from export_harness import CC, Law, compile_export
from tvadapt.engine._build import numba_available
from tvadapt.export import c_prefix, export_design
from tvadapt.simulation._step import desired_at

MJ = {"plant.simulator": "mujoco", "plant.mjcf": "two-link"}  # the shipped MJCF of the paper's arm
needs_numba = pytest.mark.skipif(not numba_available(), reason="the compiled step needs numba")


def jerk_limited_rows(t, start, goal, duration):
    """q_d, dq_d, ddq_d (3, nc) at t of a rest-to-rest move from ``start`` to ``goal`` in ``duration``: the septic
    smoothstep s(x) = 35x^4 - 84x^5 + 70x^6 - 20x^7 (its first three derivatives vanish at both ends: a bounded
    jerk), held at the ends; an independent closed form, not tvadapt's ramps (a quintic)."""
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    x = min(max(t / duration, 0.0), 1.0)
    s = 35 * x**4 - 84 * x**5 + 70 * x**6 - 20 * x**7
    ds = (140 * x**3 - 420 * x**4 + 420 * x**5 - 140 * x**6) / duration
    dds = (420 * x**2 - 1680 * x**3 + 2100 * x**4 - 840 * x**5) / duration**2
    d = goal - start
    return np.stack([start + s * d, ds * d, dds * d])


def replay(ctrl, run, rows_of, n=None):
    """The torques of ``ctrl`` over the measurements of ``run`` with the planner's rows (``rows_of(t)``)."""
    out = []
    for k in range(run.t.shape[0] if n is None else n):
        t = float(run.t[k])
        out.append(ctrl.step(t, run.q_meas[k], run.dq_meas[k], desired=rows_of(t)))
    return np.array(out)


# the replayed times: the filling arm's ramps start at 4 s (the first lasts 2 s), so its replay starts at 3.95 s
START = {"paper-two-link": 0.0, "filling-arm": 3.95}


@needs_numba
@pytest.mark.parametrize("name", ["paper-two-link", "filling-arm"])
def test_every_trajectory_runs_compiled_and_equals_the_python_step(name):
    """A sum of sines (paper-two-link) and ramps (filling-arm, which ran by Python before; its ramps moving in the
    replayed window): the step is compiled; with the scenario's own trajectory, given as rows or not, it equals the
    Python step bit for bit."""
    sc = tvadapt.scenario(name)
    sc = tvadapt.scenarios.with_settings(sc, {"loop.duration": 0.2})
    run = tvadapt.simulate(sc)
    fast, given, slow = (tvadapt.make_controller(sc), tvadapt.make_controller(sc),
                         tvadapt.make_controller(sc, engine="python"))
    assert fast.compiled and given.compiled and not slow.compiled
    moving = [np.abs(desired_at(fast.design, START[name] + float(t))[1]).max() for t in run.t]
    assert max(moving) > 1e-3, "the trajectory does not move in the replayed window: the case tests nothing"
    for k in range(run.t.shape[0]):
        t = START[name] + float(run.t[k])
        a = fast.step(t, run.q_meas[k], run.dq_meas[k])
        b = given.step(t, run.q_meas[k], run.dq_meas[k], desired=desired_at(given.design, t))
        c = slow.step(t, run.q_meas[k], run.dq_meas[k])
        np.testing.assert_array_equal(a, c, err_msg=f"{name}: compiled against Python at sample {k}")
        np.testing.assert_array_equal(b, c, err_msg=f"{name}: the rows given against Python at sample {k}")
    np.testing.assert_array_equal(fast.state.theta, slow.state.theta)


@needs_numba
def test_the_planners_rows_are_what_the_law_tracks():
    """With a planner's motion (not the scenario's), compiled equals Python bit for bit, and the rows matter: the
    torque differs from the scenario trajectory's."""
    sc = tvadapt.scenarios.with_settings(tvadapt.scenario("paper-two-link"), {"loop.duration": 0.2})
    run = tvadapt.simulate(sc)
    rows = lambda t: jerk_limited_rows(t, [0.0], [0.4], 0.15)  # noqa: E731
    fast, slow, own = (tvadapt.make_controller(sc), tvadapt.make_controller(sc, engine="python"),
                       tvadapt.make_controller(sc))
    a, b = replay(fast, run, rows), replay(slow, run, rows)
    np.testing.assert_array_equal(a, b)
    mine = np.array([own.step(float(run.t[k]), run.q_meas[k], run.dq_meas[k]) for k in range(run.t.shape[0])])
    assert np.max(np.abs(a[:, 0] - mine[:, 0])) > 1.0, "the planner's rows changed nothing: the law did not read them"


@needs_numba
@pytest.mark.skipif(CC is None, reason="no C compiler: the exported C is not compiled here")
@pytest.mark.parametrize("name", ["paper-two-link", "panda-pick-place"])
def test_the_c_step_desired_equals_controller_step_with_the_same_motion(tmp_path, name):
    """The same planner rows to Controller.step(desired=...) and to the exported <prefix>_step_desired: equal torques
    and estimates bit for bit at every sample (the Panda: seven joints, the robot as data)."""
    sc = tvadapt.scenario(name)
    sc = tvadapt.scenarios.with_settings(sc, {"loop.duration": 0.05 if name == "panda-pick-place" else 0.2})
    run = tvadapt.simulate(sc)
    ctrl = tvadapt.make_controller(sc)
    ex = export_design(ctrl.design, c_prefix(f"{name}_planner"))
    law = Law(compile_export(ex, tmp_path), ex)
    law.reset()
    nc = ctrl.design.joints.shape[0]
    start = desired_at(ctrl.design, 0.0)[0]
    goal = start + np.linspace(0.05, 0.2, nc)
    for k in range(run.t.shape[0]):
        t = float(run.t[k])
        rows = jerk_limited_rows(t + ctrl.design.lookahead * ctrl.Ts, start, goal, 0.1)
        tau = ctrl.step(t, run.q_meas[k], run.dq_meas[k], desired=rows)
        r, tau_c, th_c, _ = law.step(t, run.q_meas[k], run.dq_meas[k], desired=rows)
        assert r == 1
        np.testing.assert_array_equal(tau_c, tau, err_msg=f"{name}: torque at sample {k}")
        np.testing.assert_array_equal(th_c, ctrl.state.theta, err_msg=f"{name}: estimates at sample {k}")
    bad = jerk_limited_rows(0.05, start, goal, 0.1)
    bad[1, 0] = np.nan
    before = ctrl.state.theta.copy()
    with pytest.raises(ValueError, match="desired: must be finite"):
        ctrl.step(0.05, run.q_meas[-1], run.dq_meas[-1], desired=bad)
    r, tau_c, th_c, _ = law.step(0.05, run.q_meas[-1], run.dq_meas[-1], desired=bad)
    assert r == 0 and np.all(tau_c == -12345.0), "the C refuses a non-finite desired row and writes no torque"
    np.testing.assert_array_equal(th_c, before)
    np.testing.assert_array_equal(ctrl.state.theta, before)


@pytest.mark.parametrize("engine", ["auto", "python"])
@pytest.mark.parametrize("bad, message", [
    (np.zeros((2, 1)), r"desired: must have shape \(3, 1\) \(rows q_d, dq_d, ddq_d of the controlled joints \[0\]\), got shape \(2, 1\)"),
    (np.zeros(3), r"desired: must have shape \(3, 1\)"),
    ([["a"], ["b"], ["c"]], r"desired: must be numbers, shape \(3, 1\)"),
    (np.array([[0.0], [np.inf], [0.0]]), r"desired: must be finite"),
])
def test_a_bad_desired_gets_one_line_naming_it(engine, bad, message):
    ctrl = tvadapt.make_controller("paper-two-link", engine=engine)
    before = ctrl.state.theta.copy()
    with pytest.raises(ValueError, match=message) as err:
        ctrl.step(0.0, np.zeros(2), np.zeros(2), desired=bad)
    assert "\n" not in str(err.value)
    np.testing.assert_array_equal(ctrl.state.theta, before)


@needs_numba
@pytest.mark.skipif(CC is None, reason="no C compiler: the exported C is not compiled here")
def test_the_c_step_evaluates_ramps_as_the_compiled_step(tmp_path):
    """The filling arm's own trajectory (ramps, moving in the replayed window): the exported C now has <prefix>_step,
    and it equals the compiled Controller.step bit for bit."""
    sc = tvadapt.scenarios.with_settings(tvadapt.scenario("filling-arm"), {"loop.duration": 0.2})
    run = tvadapt.simulate(sc)
    ctrl = tvadapt.make_controller(sc)
    ex = export_design(ctrl.design, c_prefix("filling_arm_ramps"))
    assert ex.sines, "a trajectory of ramps exports <prefix>_step"
    law = Law(compile_export(ex, tmp_path), ex)
    law.reset()
    for k in range(run.t.shape[0]):
        t = START["filling-arm"] + float(run.t[k])
        tau = ctrl.step(t, run.q_meas[k], run.dq_meas[k])
        r, tau_c, th_c, _ = law.step(t, run.q_meas[k], run.dq_meas[k])
        assert r == 1
        np.testing.assert_array_equal(tau_c, tau, err_msg=f"torque at sample {k}")
        np.testing.assert_array_equal(th_c, ctrl.state.theta, err_msg=f"estimates at sample {k}")


def command_rates(result, Ts):
    """|tau_cmd[k] - tau_cmd[k - 1]| / Ts per sample and joint, the command before the first sample 0: the rates the
    robot's reflex sees, computed here from the logged commands."""
    c = result.tau_cmd
    prev = np.vstack([np.zeros((1, c.shape[1])), c[:-1]])
    return np.abs(c - prev) / Ts


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_a_torque_rate_over_the_limit_ends_the_run_with_reflex(engine):
    """loop.torque_rate_limit: the run without it, then with link 1 limited to half the run's peak rate: the run
    stops at the first sample whose commanded rate exceeds the limit (found here from the first run's log), with
    status "reflex", the joint, the time and the rate in one line, and the record up to it the first run's."""
    if engine == "compiled" and not numba_available():
        pytest.skip("the compiled loop needs numba")
    sc = tvadapt.scenarios.with_settings(tvadapt.scenario("paper-two-link"), {"loop.duration": 0.5})
    free = tvadapt.simulate(sc, engine=engine)
    rate = command_rates(free, sc.loop.Ts)
    limit = 0.5 * rate[1:, 0].max()
    first = int(np.argmax(rate[:, 0] > limit))
    assert 0 < first < rate.shape[0] - 1 and rate[first, 1] == 0.0, "the case must stop mid-run on link 1"
    held = tvadapt.simulate(tvadapt.scenarios.with_settings(sc, {"loop.torque_rate_limit": [limit, 1e300]}), engine=engine)
    assert held.status == "reflex" and not held.complete and held.t.shape[0] == first + 1
    assert "\n" not in held.message and f"t = {first * sc.loop.Ts:.6g} s" in held.message
    assert "joint 0's commanded torque" in held.message and f"{rate[first, 0]:.4g} N m/s" in held.message
    np.testing.assert_array_equal(held.tau_cmd, free.tau_cmd[:first + 1])
    np.testing.assert_array_equal(held.q, free.q[:first + 1])
    loose = tvadapt.simulate(tvadapt.scenarios.with_settings(sc, {"loop.torque_rate_limit": 1.01 * rate.max()}),
                             engine=engine)
    assert loose.status == "ok" and loose.complete
    np.testing.assert_array_equal(loose.tau_cmd, free.tau_cmd)


@pytest.mark.parametrize("simulator", ["builtin", "mujoco"])
def test_the_reflex_counts_the_first_command_from_zero(simulator):
    """Before the first sample the robot held no command: a first command over limit * Ts trips the reflex at t = 0
    (link 2's open-loop 4 N m is 2000 N m/s at Ts = 2 ms), in tvadapt's loop and in the MuJoCo loop alike."""
    if simulator == "mujoco":
        pytest.importorskip("mujoco")
    sc = tvadapt.scenarios.with_settings(tvadapt.scenario("paper-two-link"), {
        "loop.duration": 0.1, "loop.torque_rate_limit": [1e300, 1000.0]} | (MJ if simulator == "mujoco" else {}))
    r = tvadapt.simulate(sc)
    assert r.status == "reflex" and r.t.shape[0] == 1 and "t = 0 s: joint 1's commanded torque changed at 2000 N m/s" in r.message


@pytest.mark.parametrize("value, message", [([1000.0, -1.0], "loop.torque_rate_limit"), ([1.0, 2.0, 3.0], "loop.torque_rate_limit")])
def test_a_bad_torque_rate_limit_is_refused_in_one_line(value, message):
    with pytest.raises(tvadapt.ScenarioError, match=message) as err:  # at reading (a value <= 0) or at the run (a count)
        tvadapt.simulate(tvadapt.scenarios.with_settings(tvadapt.scenario("paper-two-link"),
                                                         {"loop.duration": 0.1, "loop.torque_rate_limit": value}))
    assert "\n" not in str(err.value)
