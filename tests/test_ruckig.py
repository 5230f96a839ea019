"""Online jerk-limited motion with Ruckig (``tvadapt.scenarios.Planner``, ``[control.motion]``, scenarios/_motion.py).

The independent reference is Ruckig's own offline trajectory: each move computed here with ``Ruckig.calculate`` from
its waypoint at rest and read with ``Trajectory.at_time``. The online rows are one ``update`` per tick from the
previous tick's rounded state, so they differ from it by rounding only; the tolerance 1e-9 (rad, rad/s, rad/s^2) is
10^4 times the largest difference ever measured on these moves (~5e-14) and 10^-8 of their sizes, so a wrong tick
(a row one tick early or late moves the position by up to v_max Ts = 2e-3 here) fails it by far.

Then the scenario form end to end (``tvadapt run`` of a file with a motion), the same motion in ``simulate`` and in a
user's loop (``Controller.step(desired=planner.step())``) and in the exported C's ``<prefix>_step_desired``: equal
torques bit for bit, with a lookahead of two samples (the planner's rows are the torque's time, two ticks ahead).
"""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tvadapt
from tvadapt._errors import ScenarioError
from tvadapt.engine._build import numba_available
from tvadapt.scenarios import Planner, dumps, with_settings

ruckig = pytest.importorskip("ruckig", reason="the planner extra (pip install 'tvadapt[planner]') is not installed")

TOL = 1e-9  # the module docstring says why
Ts = 0.002
WAYPOINTS = [[0.0, 0.0, 0.0], [1.0, -0.5, 0.3], [1.0, 0.4, -0.2], [-0.2, 0.4, 0.1]]
LIMITS = dict(max_velocity=[1.0, 0.8, 2.0], max_acceleration=[3.0, 2.0, 5.0], max_jerk=[20.0, 10.0, 40.0])
MOTION = {"waypoints": [[0.0], [0.5], [-0.3]], "max_velocity": [2.0], "max_acceleration": [10.0], "max_jerk": [200.0],
          "dwell": 0.05}


def offline(start, goal, limits):
    """Ruckig's offline trajectory of one rest-to-rest move (the reference)."""
    n = len(start)
    inp = ruckig.InputParameter(n)
    inp.current_position, inp.target_position = list(start), list(goal)
    inp.current_velocity = inp.current_acceleration = inp.target_velocity = inp.target_acceleration = [0.0] * n
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = limits["max_velocity"], limits["max_acceleration"], limits["max_jerk"]
    traj = ruckig.Trajectory(n)
    assert ruckig.Ruckig(n).calculate(inp, traj) in (ruckig.Result.Working, ruckig.Result.Finished)
    return traj


def planned(planner, ticks):
    return np.array([planner.step() for _ in range(ticks)])


def test_the_planners_rows_are_ruckigs_moves_at_rest_on_each_waypoint_within_the_limits():
    dwell = 0.03  # 15 ticks
    P = Planner(WAYPOINTS, Ts=Ts, dwell=dwell, **LIMITS)
    refs = [offline(WAYPOINTS[i], WAYPOINTS[i + 1], LIMITS) for i in range(len(WAYPOINTS) - 1)]
    ticks = int(round((3 * dwell + sum(r.duration for r in refs)) / Ts)) + 3 * 3 + 40
    rows = planned(P, ticks)
    assert P.done
    # the timeline the independent way: hold dwell at the start, each move as long as Ruckig's offline trajectory (its
    # last tick the first at or after its duration), hold dwell at the waypoint reached
    k = 0
    for i, ref in enumerate(refs):
        held = rows[k:k + 16]
        np.testing.assert_array_equal(held[:, 0], np.tile(WAYPOINTS[i], (16, 1)), err_msg=f"waypoint {i} held exactly")
        np.testing.assert_array_equal(held[:, 1:], 0.0, err_msg=f"at rest on waypoint {i}")
        start = k + 15  # the last tick held: the move's first update starts from it
        steps = int(np.ceil(ref.duration / Ts - 1e-9))
        for m in range(1, steps):
            want = np.array(ref.at_time(m * Ts))
            np.testing.assert_allclose(rows[start + m], want, rtol=0, atol=TOL, err_msg=f"move {i}, tick {m}")
        np.testing.assert_array_equal(rows[start + steps, 0], WAYPOINTS[i + 1], err_msg=f"move {i} ends on its waypoint")
        k = start + steps
    np.testing.assert_array_equal(rows[k:, 0], np.tile(WAYPOINTS[-1], (rows.shape[0] - k, 1)))
    # the limits: velocity and acceleration at every tick, the jerk as the acceleration's change over a tick
    for r, name in ((1, "max_velocity"), (2, "max_acceleration")):
        assert np.all(np.abs(rows[:, r]) <= np.array(LIMITS[name]) * (1 + 1e-12)), name
    jerk = np.abs(np.diff(rows[:, 2], axis=0)) / Ts
    assert np.all(jerk <= np.array(LIMITS["max_jerk"]) * (1 + 1e-9))
    assert np.all(jerk.max(axis=0) > 0.9 * np.array(LIMITS["max_jerk"])), "the moves use their jerk limits: a real test"


def test_the_lookahead_is_ticks_ahead():
    base = planned(Planner(WAYPOINTS, Ts=Ts, **LIMITS), 400)
    ahead = planned(Planner(WAYPOINTS, Ts=Ts, lookahead=3, **LIMITS), 397)
    np.testing.assert_array_equal(ahead, base[3:])


@settings(max_examples=12, deadline=None)
@given(st.lists(st.floats(-2.0, 2.0), min_size=2, max_size=4), st.floats(0.2, 3.0), st.floats(0.5, 20.0),
       st.floats(5.0, 400.0), st.floats(0.0, 0.05))
def test_the_banks_bounds_hold_and_are_reached(wps, vmax, amax, jmax, dwell):
    """The MotionBank's derivative bounds (from the moves' profiles) bound its values on and between the ticks, are
    within the limits, and are reached to within the sampling: the sampled sup of a densely sampled motion is at most
    the bound and at least the bound less the change over a sample (orders 0-2); the jerk's bound is max_jerk."""
    from tvadapt.scenarios._motion import MotionBank
    from tvadapt.scenarios._schema import Motion
    Tb = 0.01
    bank = MotionBank(Motion(waypoints=tuple((w,) for w in wps), max_velocity=(vmax,), max_acceleration=(amax,),
                             max_jerk=(jmax,), dwell=dwell), 1, Tb)
    end = sum(offline([a], [b], {"max_velocity": [vmax], "max_acceleration": [amax], "max_jerk": [jmax]}).duration
              for a, b in zip(wps, wps[1:], strict=False)) + len(wps) * (dwell + 2 * Tb)
    h = Tb / 7.3  # off the grid but for t = 0
    t = np.arange(0.0, end, h)
    lims = [None, vmax, amax, jmax]
    for order in range(4):
        bound = float(bank.derivative_bound(order)[0])
        sup = float(np.abs(bank.values(t, order)).max())
        assert sup <= bound * (1 + 1e-12) + 1e-15, (order, sup, bound)
        if order:
            assert bound <= lims[order] * (1 + 1e-9), (order, bound, lims[order])
        if order == 3:  # a time-optimal rest-to-rest move of one joint is bang-bang in jerk: +-max_jerk exactly
            # (a move below Ruckig's precision, ~1e-8, is no move: then the bound is 0 or max_jerk)
            moves = any(abs(a - b) > 1e-6 for a, b in zip(wps, wps[1:], strict=False))
            assert bound == jmax if moves else bound in (0.0, jmax), (bound, jmax)
            continue
        slack = {0: vmax * h, 1: amax * h, 2: jmax * h}[order]  # the change over a sample (twice the half sample)
        assert sup >= bound - slack - 1e-12, (order, sup, bound)
    assert np.isinf(bank.derivative_bound(4)[0]) or bank.constant


def test_between_ticks_the_bank_is_the_moves_trajectory_and_on_them_the_planners_rows():
    from tvadapt.scenarios._motion import MotionBank
    from tvadapt.scenarios._schema import Motion
    m = Motion(waypoints=tuple(map(tuple, WAYPOINTS)), dwell=0.01, **{k: tuple(v) for k, v in LIMITS.items()})
    bank = MotionBank(m, 3, Ts)
    rows = planned(Planner(WAYPOINTS, Ts=Ts, dwell=0.01, **LIMITS), 600)
    grid = np.arange(600) * Ts
    for order in range(3):
        np.testing.assert_array_equal(bank.values(grid, order), rows[:, order])
        np.testing.assert_array_equal(np.array([bank.derivative(t + 5 * Ts, order) for t in grid[:50]]), rows[5:55, order],
                                      err_msg="k Ts + 5 Ts is tick k + 5")
    ref = offline(WAYPOINTS[0], WAYPOINTS[1], LIMITS)
    t = 0.01 + np.array([0.0173, 0.2311, 0.5007])  # the first move leaves at the dwell's end, 5 ticks
    np.testing.assert_allclose(bank.values(t, 0), [ref.at_time(x - 0.01)[0] for x in t], rtol=0, atol=1e-15)


def scenario_with_motion(**extra):
    sc = tvadapt.scenario("paper-single-link")
    return with_settings(sc, {"loop.duration": 0.4, "control.desired": [], "control.motion": MOTION, **extra})


def test_tvadapt_run_of_a_scenario_with_a_motion(tmp_path, capsys):
    from tvadapt._cli import main
    f = tmp_path / "motion.toml"
    f.write_text(dumps(scenario_with_motion()), encoding="utf-8")
    assert main(["run", str(f), "--json"]) == 0
    metrics = json.loads(capsys.readouterr().out)
    assert metrics, "the run's metrics"
    r = tvadapt.simulate(tvadapt.scenario(str(f)))
    assert r.status == "ok"
    rows = planned(Planner(**{k: v for k, v in MOTION.items()}, Ts=0.002), r.t.shape[0])
    np.testing.assert_array_equal(r.qd, rows[:, 0])
    np.testing.assert_array_equal(r.dqd, rows[:, 1])
    assert np.abs(r.dqd).max() > 1.0, "the motion moves"


@pytest.mark.skipif(not numba_available(), reason="the compiled step needs numba")
def test_simulate_and_a_users_loop_with_the_planner_give_the_same_torques_and_so_does_the_c(tmp_path):
    from export_harness import CC, Law, compile_export
    from tvadapt.export import c_prefix, export_design
    sc = scenario_with_motion(**{"loop.delay": 2, "control.gains.lookahead": 2})
    run = tvadapt.simulate(sc)
    assert run.status == "ok"
    ctrl, own = tvadapt.make_controller(sc), tvadapt.make_controller(sc)
    assert ctrl.compiled and ctrl.design.lookahead == 2
    planner = Planner.for_controller(ctrl)
    law = None
    if CC is not None:
        ex = export_design(ctrl.design, c_prefix("motion"))
        assert not ex.sines and "motion_step_desired" in ex.header, "the motion is not sines: the C takes the rows (step_desired)"
        law = Law(compile_export(ex, tmp_path), ex)
        law.reset()
    for k in range(run.t.shape[0]):
        t = float(run.t[k])
        rows = planner.step()
        tau = ctrl.step(t, run.q_meas[k], run.dq_meas[k], desired=rows)
        np.testing.assert_array_equal(tau, run.tau_cmd[k], err_msg=f"the user's loop against simulate at sample {k}")
        np.testing.assert_array_equal(own.step(t, run.q_meas[k], run.dq_meas[k]), tau,
                                      err_msg=f"the scenario's own motion (no rows given) at sample {k}")
        if law is not None:
            r, tau_c, th_c, _ = law.step(t, run.q_meas[k], run.dq_meas[k], desired=rows)
            assert r == 1
            np.testing.assert_array_equal(tau_c, tau, err_msg=f"the C's step_desired at sample {k}")
            np.testing.assert_array_equal(th_c, ctrl.state.theta)


@pytest.mark.parametrize("engine", ["auto", "python"])
def test_a_non_finite_time_is_refused_as_for_signals(engine):
    ctrl = tvadapt.make_controller(scenario_with_motion(), engine=engine)
    assert np.all(np.isnan(ctrl.design.desired.values(np.array([np.nan, np.inf]), 1)))
    with pytest.raises(ValueError, match="t, q and dq must be finite"):
        ctrl.step(float("nan"), np.zeros(1), np.zeros(1))


@pytest.mark.parametrize("change, message", [
    ({"control.desired": [0.0]}, r"control\.motion: exclusive with control\.desired"),
    ({"control.motion.waypoints": [[0.0, 1.0]]}, r"control\.motion\.waypoints: must be a non-empty list of waypoints, each 1 number"),
    ({"control.motion.waypoints": []}, r"control\.motion\.waypoints: must be a non-empty list"),
    ({"control.motion.max_jerk": [0.0]}, r"control\.motion\.max_jerk\[0\]: must be > 0"),
    ({"control.motion.max_velocity": [1.0, 2.0]}, r"control\.motion\.max_velocity: needs 1 number\(s\), one per controlled joint"),
    ({"control.motion.dwell": -1.0}, r"control\.motion\.dwell: must be >= 0"),
    ({"control.motion.speed": 1.0}, r"control\.motion: unknown key 'speed'"),
])
def test_a_bad_motion_gets_one_line_naming_the_key(change, message):
    base = scenario_with_motion()
    with pytest.raises(ScenarioError, match=message) as err:
        with_settings(base, change)
    assert "\n" not in str(err.value)


def test_without_ruckig_the_error_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "ruckig", None)  # import ruckig then raises ImportError
    with pytest.raises(ScenarioError, match=r"control\.motion: needs Ruckig .*pip install 'tvadapt\[planner\]'") as err:
        scenario_with_motion()
    assert "\n" not in str(err.value)
    with pytest.raises(ScenarioError, match=r"Planner: needs Ruckig .*tvadapt\[planner\]"):
        Planner(WAYPOINTS, Ts=Ts, **LIMITS)


def test_the_design_tool_refuses_a_motion_in_one_line(tmp_path):
    from tvadapt.experiments.design import machine
    from tvadapt.scenarios._schema import to_dict
    data = to_dict(scenario_with_motion())
    with pytest.raises(ScenarioError, match=r"control\.motion: tvadapt design does not take a planner's motion") as err:
        machine(data, "motion.toml")
    assert "\n" not in str(err.value)
