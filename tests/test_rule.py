"""The design's gains rule (experiments/design/_rule.py) against closed forms derived here.

- r = 0 (slotine-li, pd-ff, robust): Kv = I w0, and the exact sampled loop ``s+ = s - (Ts/I) Kv s_{n-d}`` has the
  characteristic polynomial ``z^(d+1) - z^d + Ts w0``; its largest root gives the decay rate -ln|z| / Ts. The rule's w0
  is the largest w0 = (0.2 / Ts) 2^(-k/4) whose loop decays at >= w0/4 with the delay and >= w0/10 with one more.
- slotine-li-bias-rate's own form: I s^3 + Kv s^2 + G0 s + G1 = I (s + w0)^3, so Kv = 3 I w0, G0 = 3 I w0^2, G1 = I w0^3.
- T = one sample: Kv = (r + 1) I w0 and Gamma_k = (k + 1) I C(r + 1, k + 2) w0^(k + 2) / (k! Ts^k) (docs/recommendation.md).
- the sensing's lag: a differenced velocity 1/2 sample, a first-order filter 1 / (2 pi f_c Ts) samples, rounded up.
Tolerances: 1e-12 relative on closed-form gains (a few floating operations), 1e-9 on the decay rates (an eigenvalue
of a small matrix against a polynomial root, both ~1e-15 relative).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from tvadapt.experiments.design import _rule as rule

TS = 0.002


def _decay_r0(w0, Ts, delay):
    """Decay rate (1/s) of the r = 0 loop with ``delay`` samples: z^(d+1) - z^d + Ts w0 = 0."""
    c = np.zeros(delay + 2)
    c[0], c[1] = 1.0, -1.0
    c[-1] += Ts * w0
    rho = np.abs(np.roots(c)).max()
    return -math.log(rho) / Ts


def _rule_w0_r0(Ts, delay):
    w0 = 0.2 / Ts
    while w0 * Ts >= 0.005:
        if _decay_r0(w0, Ts, delay) >= 0.25 * w0 and _decay_r0(w0, Ts, delay + 1) >= 0.1 * w0:
            return w0
        w0 /= 2 ** 0.25
    return w0 * 2 ** 0.25


@pytest.mark.parametrize("controller", ["slotine-li", "pd-ff", "robust"])
@pytest.mark.parametrize("delay", [0, 1, 2, 3, 5, 8])
def test_the_rules_w0_for_r0_is_the_closed_form_loops(controller, delay):
    want = _rule_w0_r0(TS, delay)
    w0, checks = rule.rule_w0([2.5], 0, 1, TS, delay, controller)
    assert w0 == pytest.approx(want, rel=1e-12), (w0 * TS, want * TS)
    last = checks[-1]
    assert last["w0"] == pytest.approx(want, rel=1e-12) and last["inertia"] == 2.5
    assert last["decay"] == pytest.approx(_decay_r0(want, TS, delay), rel=1e-9)
    assert last["decay_one_more_delay"] == pytest.approx(_decay_r0(want, TS, delay + 1), rel=1e-9)
    # every w0 tried before it failed: one check per grid point, from the top down
    k = round(math.log((0.2 / TS) / want) / math.log(2 ** 0.25))
    assert [c["w0"] for c in checks] == pytest.approx([(0.2 / TS) / 2 ** (i / 4) for i in range(k + 1)], rel=1e-12)


def test_a_loop_no_w0_stabilises_gives_the_grids_floor(monkeypatch):
    """Every check failing (decay rates made negative), the rule returns the lowest grid point it tried: w0 Ts >= 0.005
    and one step lower below it."""
    monkeypatch.setattr(rule, "decay_rate", lambda *a, **k: -1.0)
    w0, checks = rule.rule_w0([2.5], 0, 1, TS, 0, "slotine-li")
    k = math.floor(math.log(0.2 / 0.005) / math.log(2 ** 0.25))
    assert w0 == pytest.approx((0.2 / TS) / 2 ** (k / 4), rel=1e-12) and len(checks) == k + 1
    assert w0 * TS >= 0.005 > w0 * TS / 2 ** 0.25


def test_every_joint_and_every_inertia_of_its_range_must_pass():
    """The loop designed at the nominal inertia is checked at the least and the largest; a lighter joint is faster and
    the delay's lag larger, so a range that reaches down lowers w0 (the closed form at the lightest inertia)."""
    alone, _ = rule.rule_w0([2.5], 0, 1, TS, 3, "slotine-li")
    w0, checks = rule.rule_w0([2.5, 4.0], 0, 1, TS, 3, "slotine-li", ranges=[(2.5, 2.5), (1.0, 4.0)])
    assert {c["inertia"] for c in checks} == {2.5, 1.0, 4.0}
    # joint 2 designed at 4.0 (Kv = 4 w0) and run at 1.0: a = Ts Kv / I = 4 Ts w0, so the closed form with w0 -> 4 w0
    want = 0.2 / TS
    while not (_decay_r0(4 * want, TS, 3) >= 0.25 * want and _decay_r0(4 * want, TS, 4) >= 0.1 * want
               and _decay_r0(want, TS, 3) >= 0.25 * want and _decay_r0(want, TS, 4) >= 0.1 * want):
        want /= 2 ** 0.25
    assert w0 == pytest.approx(want, rel=1e-12) and w0 < alone


@pytest.mark.parametrize("w0", [20.0, 80.0])
def test_the_bias_rate_form_places_three_poles_at_minus_w0(w0):
    I = 2.9
    kv, (g0, g1) = rule.loop_gains(I, w0, 2, 1, TS, "slotine-li-bias-rate")
    assert np.allclose([I, kv, g0, g1], I * np.poly([-w0] * 3), rtol=1e-12)


@pytest.mark.parametrize("r", [0, 1, 2, 3])
@pytest.mark.parametrize("controller", ["taylor-adaptive", "slotine-li-bias"])
def test_at_one_sample_the_gains_are_the_binomial_closed_form(r, controller):
    I, w0 = 2.9, 60.0
    kv, gl = rule.loop_gains(I, w0, r, 1, TS, controller)
    assert kv == pytest.approx((r + 1) * I * w0, rel=1e-12)
    want = [(k + 1) * I * math.comb(r + 1, k + 2) * w0 ** (k + 2) / (math.factorial(k) * TS ** k) for k in range(r)]
    assert gl == pytest.approx(want, rel=1e-12)


def test_the_bias_rate_check_is_the_papers_r2_at_one_sample():
    """slotine-li-bias-rate is checked as the r = 2, T = one sample loop: the same w0 as taylor-adaptive's at r = 2, N = 1,
    whatever r it is asked with."""
    for delay in (0, 1, 2):
        want = rule.rule_w0([2.9], 2, 1, TS, delay, "taylor-adaptive")[0]
        assert rule.rule_w0([2.9], 5, 1, TS, delay, "slotine-li-bias-rate")[0] == want
        assert rule.rule_w0([2.9], 1, 1, TS, delay, "taylor-adaptive")[0] != want or delay == 0


def test_each_controller_has_its_disturbance_order():
    choice = SimpleNamespace(r=3)
    want = {"taylor-adaptive": 3, "slotine-li-bias": 1, "slotine-li-bias-rate": 2, "slotine-li": 0, "pd-ff": 0, "robust": 0}
    assert {c: rule.disturbance_order(c, choice) for c in want} == want


@pytest.mark.parametrize(("velocity", "cutoff", "Ts", "want"), [
    ("measured", 0.0, 0.002, 0), ("measured", 50.0, 0.002, 0),
    ("difference", 0.0, 0.002, 1),  # half a sample, rounded up
    ("difference", 1.0 / (2 * math.pi * 1.5 * 0.001), 0.001, 2),  # 0.5 + 1.5 = 2 exactly: not rounded up to 3
    ("difference", 1.0 / (2 * math.pi * 1.6 * 0.001), 0.001, 3),  # 0.5 + 1.6 = 2.1
    ("difference", 1.0 / (2 * math.pi * 0.4 * 0.001), 0.001, 1),  # 0.5 + 0.4 = 0.9
])
def test_the_sensing_delay(velocity, cutoff, Ts, want):
    assert rule.sensing_delay(SimpleNamespace(velocity=velocity, velocity_cutoff=cutoff, Ts=Ts)) == want


def _know(delay=0, n=1):
    import tvadapt
    from tvadapt.experiments.design import _knowledge as knowledge
    from tvadapt.scenarios._io import with_settings
    from tvadapt.scenarios._schema import to_dict
    sc = tvadapt.scenario("paper-single-link")
    if delay:
        sc = with_settings(sc, {"loop.delay": delay})
    return knowledge.gather(sc, to_dict(sc)["control"]["gains"])


@pytest.fixture(scope="module")
def know():
    return _know()


@pytest.mark.parametrize("controller", ["taylor-adaptive", "robust", "slotine-li", "slotine-li-bias", "pd-ff", "slotine-li-bias-rate"])
def test_the_initial_table(know, controller):
    from tvadapt.experiments.design._choice import choose
    ch = choose(know)
    w0 = 50.0
    t = rule.initial_table(controller, know, ch, w0)
    I = know.inertia[0]
    r = {"taylor-adaptive": 3, "slotine-li-bias": 1, "slotine-li-bias-rate": 2}.get(controller, 0)
    assert t["Lambda"] == [0.5 * w0] and t["lookahead"] == 0 and "prediction" not in t
    kv = 3 * I * w0 if controller == "slotine-li-bias-rate" else (r + 1) * I * w0
    assert t["Kv"] == pytest.approx([kv], rel=1e-12)
    adaptive = controller in ("taylor-adaptive", "slotine-li", "slotine-li-bias", "slotine-li-bias-rate")
    assert ("gamma" in t) is adaptive
    if adaptive:
        assert (("d1" in t["gamma"]) is (r > 0)) and (r == 0 or len(t["gamma"]["d1"]) == r)
        if controller == "slotine-li-bias-rate":  # its own form, (s + w0)^3
            assert t["gamma"]["d1"] == pytest.approx([3 * I * w0 ** 2, I * w0 ** 3], rel=1e-12)
        elif r:  # one sample: the binomial closed form
            want = [(k + 1) * I * math.comb(r + 1, k + 2) * w0 ** (k + 2) / (math.factorial(k) * TS ** k) for k in range(r)]
            assert t["gamma"]["d1"] == pytest.approx(want, rel=1e-12)
        assert {"fv1", "fc1", "I"} <= set(t["gamma"])
    if controller == "taylor-adaptive":
        assert (t["interval"], t["order"], t["disturbance_order"], t["reset"], t["boundary_layer"]) == (
            TS, {"I": 2}, 3, "recentre", 0.0)
    assert ("boundary_layer" in t) is (controller in ("taylor-adaptive", "robust"))
    if controller == "robust":
        assert t["boundary_layer"] == 1e-3


@pytest.mark.parametrize("delay", [1, 2])
def test_with_delay_the_table_predicts_over_it_with_the_model(delay):
    k = _know(delay=delay)
    from tvadapt.experiments.design._choice import choose
    t = rule.initial_table("slotine-li", k, choose(k), 40.0)
    assert (t["lookahead"], t["prediction"]) == (delay, "model")


def test_the_parameter_gains_sit_a_decade_below_a_placed_disturbance_loop(know):
    """w_p = w0 / 10 with a disturbance estimate, w0 without one: the p = 1 gains of gains_by_rule scale as w_p^2
    (each estimate's share of I w_p^2), so the same w0 gives gains 100 times smaller with r > 0."""
    from tvadapt.experiments.design._choice import Choice
    ch = Choice(N=1, r=3, reset="recentre", order={"I": 1}, why="")
    with_d = rule.parameter_and_friction_gains(know, ch, 40.0, 3)
    without = rule.parameter_and_friction_gains(know, ch, 40.0, 0)
    for key in ("I", "fv1", "fc1"):
        assert len(with_d[key]) == 1 and with_d[key][0] == pytest.approx(without[key][0] / 100, rel=1e-9), key
    p2 = rule.parameter_and_friction_gains(know, Choice(N=1, r=3, reset="recentre", order={"I": 2}, why=""), 40.0, 3)
    assert len(p2["I"]) == 2 and p2["I"][0] == pytest.approx(with_d["I"][0], rel=1e-12) and p2["fv1"] == with_d["fv1"]


def test_the_rate_coefficients_gain_is_the_equal_adaptation_rate(know):
    """p = 2: Gamma_1 <|tau Y1 + Y2/2|^2> = Gamma_0 <|Y1|^2> with tau uniform over [0, T], T = N Ts = 2 ms:
    Gamma_1 = Gamma_0 <Y1^2> / (T^2/3 <Y1^2> + T/2 <Y1 Y2> + <Y2^2>/4) (docs/recommendation.md)."""
    from tvadapt.experiments.design._choice import Choice
    from tvadapt.experiments.study._gains import regressor_moments
    from tvadapt.scenarios._signals import SineBank
    g = rule.parameter_and_friction_gains(know, Choice(N=1, r=3, reset="recentre", order={"I": 2}, why=""), 40.0, 3)["I"]
    y1, y12, y2 = regressor_moments(know.model, SineBank(list(know.desired)), know.duration)["I"]
    T = TS
    assert g[1] == pytest.approx(g[0] * y1 / (T * T / 3 * y1 + T / 2 * y12 + y2 / 4), rel=1e-12)


def test_a_parameter_the_choice_does_not_name_gets_p_1_and_r_1_places_a_disturbance_loop(know):
    from tvadapt.experiments.design._choice import Choice
    none = rule.parameter_and_friction_gains(know, Choice(N=1, r=3, reset="recentre", order={}, why=""), 40.0, 3)
    assert len(none["I"]) == 1
    ch = Choice(N=1, r=1, reset="recentre", order={"I": 1}, why="")
    assert rule.parameter_and_friction_gains(know, ch, 40.0, 1) == rule.parameter_and_friction_gains(know, ch, 40.0, 3)


def test_a_decay_exactly_at_its_threshold_passes(monkeypatch):
    """The checks are 'at least': a loop decaying at exactly w0/4 with the delay and w0/10 with one more passes (the
    decay rate stubbed to return those, for r = 0 where Kv / I = w0)."""
    monkeypatch.setattr(rule, "decay_rate", lambda I, kv, gl, N, Ts, delay: (0.25 if delay == 2 else 0.1) * kv / I)
    w0, checks = rule.rule_w0([2.5], 0, 1, TS, 2, "slotine-li")
    assert w0 == pytest.approx(0.2 / TS, rel=1e-12) and len(checks) == 1


def test_a_cutoff_below_one_hertz_still_lags():
    """A 0.5 Hz filter at Ts = 0.1 s lags 1 / (2 pi 0.5 0.1) = 3.18 samples, plus the half sample: 4."""
    assert rule.sensing_delay(SimpleNamespace(velocity="difference", velocity_cutoff=0.5, Ts=0.1)) == 4
