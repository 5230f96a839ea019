"""The closed loop as a whole: the API's controller is the loop's, estimates never leave their
sets, and the constant-parameter baseline converges where its assumptions hold."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import tvadapt
from conftest import shortened
from tvadapt.scenarios._io import with_settings
from tvadapt.simulation._metrics import estimates_within_sets, group_P


def test_make_controller_replays_the_simulated_loop_bit_for_bit():
    """Stateful wrapper vs the loop's pure step: the same torques from the same measurements."""
    sc = shortened("paper-two-link", duration=0.3)
    r = tvadapt.simulate(sc)
    ctrl = tvadapt.make_controller(sc)
    for k in range(r.t.shape[0]):
        np.testing.assert_array_equal(ctrl.step(r.t[k], r.q_meas[k], r.dq_meas[k]), r.tau_cmd[k])


@settings(max_examples=15, deadline=None)
@given(scale=st.floats(1e-2, 1e6), controller=st.sampled_from(["taylor-adaptive", "slotine-li", "slotine-li-bias"]))
def test_estimates_stay_in_their_sets_whatever_the_adaptation_gains(scale, controller):
    """P <= 1 at every sample even with adaptation gains far too large for the sample rate."""
    sc = shortened("paper-single-link", duration=0.1)
    g = sc.control.gains.gamma
    sc = with_settings(sc, {"control.gains.gamma": {k: [scale * x for x in v] for k, v in g.items()}})
    r = tvadapt.simulate(sc, controller)
    assert estimates_within_sets(r), group_P(r).max()
    assert np.all(np.isfinite(r.theta))


def test_slotine_li_converges_when_its_assumptions_hold():
    """Constant inertia, no friction, no disturbance: Slotine-Li's e -> 0 and I_hat -> I, up to
    the error of running the law at a finite period. That error is O(period): from a 0.5 ms to a
    0.1 ms controller (continuous mode) both the error plateau and |I_hat - I| shrink about 5x
    (accepted 4 to 6), so they vanish in the limit the theory describes."""
    out = []
    for sub in (0.0005, 0.0001):
        from conftest import fixture_scenario
        sc = with_settings(fixture_scenario("paper-single-link"), {
            "plant.parameters.I": 3.5, "plant.disturbance": [0.0], "plant.coulomb": [0.0], "plant.viscous": [0.0],
            "control.gains.friction": "none", "control.gains.initial": {"I": [2.0]},
            "control.gains.gamma": {"I": [2000.0, 1.0], "d1": [1.0, 1.0]},
            "loop.mode": "continuous", "loop.substep": sub, "loop.duration": 2.0})
        r = tvadapt.simulate(sc, "slotine-li")
        e = np.abs(r.e[:, 0])
        out.append((e[r.t >= 1.5].max(), abs(r.theta[-1, 0] - 3.5), e[r.t < 0.5].max()))
    (plateau_a, dI_a, start), (plateau_b, dI_b, _) = out
    assert plateau_a < start / 50  # it converged from the initial estimate 2.0
    assert 4 < plateau_a / plateau_b < 6, out
    assert 4 < dI_a / dI_b < 6, out


def test_a_scenario_simulated_again_is_not_designed_again_and_gives_the_same_result():
    """design_of keeps a scenario object's Designs while the object lives: the same object gives the same Design (and
    the same Result, bit for bit, as a copy of it designed afresh); a changed scenario (a new object) a new Design
    that carries its change; a scenario that dies leaves no entry behind."""
    import dataclasses
    import gc

    from tvadapt.simulation import _loop

    sc = shortened("paper-single-link", duration=0.2)
    D = _loop.design_of(sc, None)
    assert _loop.design_of(sc, None) is D
    assert _loop.design_of(sc, "slotine-li") is not D
    first, again = tvadapt.simulate(sc), tvadapt.simulate(sc)
    assert first.design is D and again.design is D
    fresh = tvadapt.simulate(dataclasses.replace(sc))  # equal fields, another object: designed afresh
    assert fresh.design is not D
    for name in ("tau", "theta", "q"):
        np.testing.assert_array_equal(getattr(first, name), getattr(again, name))
        np.testing.assert_array_equal(getattr(first, name), getattr(fresh, name))
    changed = with_settings(sc, {"control.gains.Kv": [2.0 * float(np.asarray(D.Kv)[0])]})
    assert float(np.asarray(_loop.design_of(changed, None).Kv)[0]) == 2.0 * float(np.asarray(D.Kv)[0])
    key = id(sc)
    del sc, first, again, D
    gc.collect()
    assert key not in _loop._DESIGNS
