"""The filling-arm scenario: its plant, its hand-made gains rule, its trajectory, its errors, a short closed loop.

The built-in filling-arm carries designs from ``tvadapt design`` (tests/test_examples.py checks them); the rule of
the hand-made gains it carried before, which the study builds on, is checked here on that file
(tvadapt.experiments.study.hand_made): the plant, the loop and the motion are the same in both.
"""

import numpy as np
import pytest

pytest.importorskip("sympy")  # the model is derived on first use (then cached)

import tvadapt  # noqa: E402
from tvadapt._errors import ScenarioError  # noqa: E402
from tvadapt.models import get_model  # noqa: E402
from tvadapt.models.symbolic._robots import FILLING_ARM_FRICTION, FILLING_ARM_TORQUE_LIMIT  # noqa: E402
from tvadapt.scenarios import builtin_text, loads  # noqa: E402
from tvadapt.scenarios._io import with_settings  # noqa: E402


@pytest.fixture(scope="module")
def sc():
    from tvadapt.experiments.study import hand_made
    return hand_made("filling-arm")


def test_plant_matches_the_robot_description(sc):
    p = sc.plant_spec
    assert p.model == "filling-arm" and not p.parameters
    assert tuple(p.viscous) == FILLING_ARM_FRICTION["viscous"] and tuple(p.coulomb) == FILLING_ARM_FRICTION["coulomb"]
    assert tuple(sc.loop.torque_limit) == FILLING_ARM_TORQUE_LIMIT
    plant = sc.plant
    arm = plant.model
    t = np.linspace(0, sc.loop.duration, 1201)
    mp = plant.phi.values(t)[:, arm.parameter_names.index("m_p")]
    assert mp[0] == 0.0 and mp.max() == pytest.approx(3.0) and abs(mp[-1]) < 1e-12
    np.testing.assert_allclose(plant.phi.values(t)[:, :6], np.tile(arm.phi0[:6], (t.size, 1)))  # the arm is constant
    # the scenario's q0 is on the trajectory, at rest
    np.testing.assert_allclose(p.q0, [s.offset for s in sc.control.desired])
    np.testing.assert_array_equal(p.dq0, 0.0)


def test_container_stays_level_except_while_pouring(sc):
    from tvadapt.scenarios._signals import SineBank
    des = SineBank(sc.control.desired)
    t = np.linspace(0, sc.loop.duration, 2401)
    level = des.values(t).sum(axis=1)  # absolute angle of link 3
    pour = (t > 6.5) & (t < 10.0)
    assert np.abs(level[~pour]).max() < 1e-12
    assert level[pour].min() == pytest.approx(-1.2)


def test_gains_follow_the_stated_rule(sc):
    """Kv, Lambda and every Gamma are the rule of the scenario's comments (tvadapt.scenarios._for_model.gains_by_rule), to 3 digits."""
    from tvadapt.scenarios._for_model import gains_by_rule
    arm = get_model("filling-arm")
    g = sc.control.gains
    rule = gains_by_rule(arm, sc.control.desired, g.nominal, w0=100.0, Ts=sc.loop.Ts, duration=sc.loop.duration,
                         interval=g.interval, order=g.order, inertia_at={"m_p": 0.0})
    close = {"rtol": 1e-2}
    np.testing.assert_allclose(rule["inertia"], [0.783, 0.0976, 0.00382], rtol=2e-3)  # the numbers the comments state
    np.testing.assert_allclose(g.Kv, rule["Kv"], **close)
    np.testing.assert_allclose(g.Lambda, rule["Lambda"])
    for k, v in rule["gamma"].items():
        np.testing.assert_allclose(g.gamma[k], v, **close, err_msg=k)
    # and the sampled loop it gives is well inside the sample rate, empty or full
    q0 = np.array(sc.plant_spec.q0)
    for mp in (0.0, 3.0):
        M = arm.mass_matrix(q0, arm.phi_of_physical([mp]))
        assert np.abs(np.linalg.eigvals(np.linalg.solve(M, np.diag(g.Kv)))).max() * sc.loop.Ts < 0.35


def test_taylor_design_expands_only_the_payload(sc):
    from tvadapt.controllers._build import build_design
    D = build_design(sc, "taylor-adaptive")
    assert [n for n in D.theta_names if n.startswith("k1")] == ["k1[m_p]"]
    # c_2 of m_p from its ramps: (10/sqrt 3) * 3 kg / (2 s)^2, the pouring ramp
    assert D.c_phi[list(D.model.parameter_names).index("m_p")] == pytest.approx(10 / np.sqrt(3) * 3 / 4, rel=1e-9)


def test_short_closed_loop_runs_and_keeps_estimates_in_their_sets(sc):
    short = with_settings(sc, ["loop.duration=0.3", "loop.settle_time=0.1"])
    r = tvadapt.simulate(short, "taylor-adaptive", progress=False)
    m = r.metrics()
    assert m["status"] == "ok" and m["estimates_within_sets"]
    assert max(m["peak_error_settled"]) < 0.01
    # PD + feed-forward with the nominal half-full payload on an empty container: the wrist sags
    # up by its gravity-torque excess over the stiffness Kv Lambda (closed form; Coulomb friction, 0.1 N m, is within the 15%)
    pd = tvadapt.simulate(short, "pd-ff", progress=False)
    arm = r.design.model
    g = sc.control.gains
    nominal = np.array([g.nominal[k] for k in arm.parameter_names])
    dg = arm.gravity(pd.q[-1], nominal) - arm.gravity(pd.q[-1], arm.phi_of_physical([0.0]))
    assert pd.e[-1, 2] == pytest.approx(dg[2] / (g.Kv[2] * g.Lambda[2]), rel=0.15)  # tau = g_nominal - Kv Lambda e at rest


@pytest.mark.parametrize("edit, message", [
    (("[plant.physical.m_p]", "parameters = { J1R = 1.0 }\n[plant.physical.m_p]"), "plant.parameters: leave it out"),
    (("[plant.physical.m_p]", "[plant.physical.m_q]"), "plant.physical.m_q: not a physical quantity"),
    (("start = 7.0, duration = 2.0", "start = 7.0, duration = -2.0"), r"m_p.ramps\[1\].duration: must be >= 0"),
])
def test_bad_physical_and_ramp_entries_are_one_line_errors(edit, message):
    text = builtin_text("filling-arm")
    old, new = edit
    assert old in text
    text = text.replace(old, new)
    with pytest.raises(ScenarioError, match=message) as exc:
        loads(text, "filling-arm")
    assert "\n" not in str(exc.value)


def test_physical_is_refused_for_a_model_without_physical_quantities():
    text = builtin_text("paper-single-link").replace("[plant.parameters.I]", "physical = { m_p = 1.0 }\n[plant.parameters.I]")
    with pytest.raises(ScenarioError, match="declares no physical quantities"):
        loads(text, "x")


def test_gains_that_follow_the_sets_share_each_joints_stiffness_by_sigma_squared(sc):
    """gains_by_rule's half_width (the Panda's rule): Gamma_j = g0 sigma_j^2 for the parameters given a set, their
    summed stiffness sum_j Gamma_j Y_aj^2 equal to their share (n_a / m_a) I_a w0^2 at the binding joint and below it
    at the others (Y_aj recomputed here as the RMS of Y1's columns along q_d); the other estimates' gains unchanged."""
    from tvadapt.scenarios._for_model import gains_by_rule
    arm = get_model("filling-arm")
    g = sc.control.gains
    names = arm.parameter_names
    sized = names[:3]
    sigma = {k: 0.5 * (i + 1) for i, k in enumerate(sized)}
    kw = dict(w0=100.0, Ts=sc.loop.Ts, duration=sc.loop.duration, interval=g.interval, order=g.order,
              inertia_at={"m_p": 0.0})
    equal = gains_by_rule(arm, sc.control.desired, g.nominal, **kw)
    rule = gains_by_rule(arm, sc.control.desired, g.nominal, **kw, half_width=sigma)
    g0 = [rule["gamma"][k][0] / sigma[k] ** 2 for k in sized]
    np.testing.assert_allclose(g0, g0[0], rtol=1e-12)
    for k in rule["gamma"]:
        if k not in sized:
            assert rule["gamma"][k] == equal["gamma"][k], k
    t = np.arange(0.0, sc.loop.duration, sc.loop.Ts)
    t = t[::max(1, t.size // 3000)]
    from tvadapt.scenarios._signals import SineBank
    bank = SineBank(sc.control.desired)
    Q, DQ, DDQ = bank.values(t, 0), bank.values(t, 1), bank.values(t, 2)
    Y = np.array([arm.regressor(Q[k], DQ[k], DQ[k], DDQ[k]) for k in range(t.size)])
    rms2 = (Y**2).mean(axis=0)
    active = rms2 > 1e-24 * max(1.0, rms2.max())
    ma = active.sum(axis=1) + 2
    j = [names.index(k) for k in sized]
    load = np.array([sum(rule["gamma"][k][0] * rms2[a, names.index(k)] for k in sized) for a in range(arm.n)])
    share = active[:, j].sum(axis=1) / ma * np.array(rule["inertia"]) * 100.0**2
    # the RMS here samples q_d as gains_by_rule does (every step-th sample), so the sums agree to round-off
    on = share > 0
    assert np.all(load[~on] == 0.0) and on.any()
    assert np.all(load[on] <= share[on] * (1 + 1e-9))
    assert np.max(load[on] / share[on]) == pytest.approx(1.0, rel=1e-9)
