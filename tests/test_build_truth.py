"""build_design's numbers against the paper's closed forms on the single link, through build_design only.

The hand-made paper-single-link (Section 5): I(t) = 3 + 1.5 sin(4 pi t), d(t) = 120 sin(3 pi t), Ts = 2 ms, p = r = 2.
So c_I = sup|I^(p)| = 1.5 (4 pi)^p and c_d = sup|d^(r)| = 120 (3 pi)^r, and the residue bounds are (5) c T^p / p!,
(7) c T^(p-1) / (p-1)!, (9) c_d T^r / r!, over T + k Ts with lookahead k (docs/method.md (L2)). The robust law (22)
bounds |I - I_hat| by 1.5 + |3 - I_hat| (exact for one sine), |dI/dt| by 1.5 4 pi and |d| by 120. The non-adaptive
laws hold the nominal model and the plant's friction (0.01, 3) fixed in sets 1e12 wide. Each bad value is a
one-line error naming where it came from. Tolerances: 1e-12 relative (a product of a few factors).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tvadapt._errors import ScenarioError
from tvadapt.controllers._build import build_design
from tvadapt.experiments.study import hand_made
from tvadapt.scenarios._io import with_settings

TS = 0.002
C_I = {p: 1.5 * (4 * math.pi) ** p for p in range(1, 5)}
C_D = {r: 120 * (3 * math.pi) ** r for r in range(0, 5)}


def _sc(**settings):
    sc = hand_made("paper-single-link")
    return with_settings(sc, settings) if settings else sc


@pytest.mark.parametrize("interval, lookahead, p, r", [(0.002, 0, 2, 2), (0.01, 0, 2, 2), (0.002, 3, 2, 2),
                                                       (0.01, 2, 3, 1), (0.004, 0, 1, 3)])
def test_the_residue_bounds_are_5_7_9(interval, lookahead, p, r):
    sc = _sc(**{"control.gains.interval": interval, "control.gains.lookahead": lookahead, "control.gains.order": {"I": p},
                "control.gains.disturbance_order": r,
                "control.gains.gamma.I": [20.0, 2000.0, 1e4][:p], "control.gains.sets.I": {"centre": [3.0, 0.0, 0.0][:p],
                                                                                         "half_width": [2.5, 40.0, 1e3][:p]},
                "control.gains.gamma.d1": [57600.0, 1.536e9, 1e12][:r], "control.gains.sets.d1": {
                    "centre": [0.0] * r, "half_width": [250.0, 2500.0, 1e5][:r]}})
    D = build_design(sc, "taylor-adaptive")
    k = round(interval / TS)
    assert D.interval_samples == k and D.Ts == TS and D.lookahead == lookahead
    T = k * TS + lookahead * TS
    assert D.c_phi[0] == pytest.approx(C_I[p], rel=1e-12) and D.c_d[0] == pytest.approx(C_D[r], rel=1e-12)
    assert D.dphi[0] == pytest.approx(C_I[p] * T**p / math.factorial(p), rel=1e-12)
    assert D.ddphi[0] == pytest.approx(C_I[p] * T ** (p - 1) / math.factorial(p - 1), rel=1e-12)
    assert D.dd[0] == pytest.approx(C_D[r] * T**r / math.factorial(r), rel=1e-12)
    want = [f"k{i}[I]" for i in range(p)] + ["friction[fv1]", "friction[fc1]"] + [f"l{j}[d1]" for j in range(r)]
    assert D.theta_names == tuple(want)
    assert list(D.coef_order) == list(range(p)) and list(D.coef_param) == [0] * p
    assert list(D.dist_order) == list(range(r)) and list(D.dist_joint) == [0] * r
    assert D.group_names == tuple([f"k{i}" for i in range(p)] + ["friction"] + [f"l{j}" for j in range(r)])
    np.testing.assert_array_equal(D.group, list(range(p)) + [p, p] + list(range(p + 1, p + 1 + r)))
    assert D.order_phi.tolist() == [p] and D.order_d == r


def test_the_gains_sets_and_initial_estimates_are_the_files():
    D = build_design(_sc(**{"control.gains.initial.I": [3.5, 1.0]}), "taylor-adaptive")
    np.testing.assert_array_equal(D.gamma, [20.0, 2000.0, 1.0, 20.0, 57600.0, 1.536e9])
    np.testing.assert_array_equal(D.centre, [3.0, 0.0, 0.0, 2.0, 0.0, 0.0])
    np.testing.assert_array_equal(D.half_width, [2.5, 40.0, 1.0, 4.0, 250.0, 2500.0])
    np.testing.assert_array_equal(D.theta0, [3.5, 1.0, 0.0, 2.0, 0.0, 0.0])  # initial where given, else the centre
    np.testing.assert_array_equal(D.Kv, [720.0]) and np.testing.assert_array_equal(D.lam, [20.0])
    np.testing.assert_array_equal(D.eps, [0.1] * 5) and np.testing.assert_array_equal(D.q_exp, [8.0] * 5)
    np.testing.assert_array_equal(D.joints, [0]) and np.testing.assert_array_equal(D.open_loop, [0.0])
    np.testing.assert_array_equal(D.fric_col, [0, 1])


@pytest.mark.parametrize("nominal", [3.0, 2.5, 3.4])
def test_the_robust_laws_bounds_are_23(nominal):
    D = build_design(_sc(**{"control.gains.nominal.I": nominal}), "robust")
    assert D.dphi[0] == pytest.approx(1.5 + abs(3.0 - nominal), rel=1e-12)  # sup|3 + 1.5 sin - I_hat|
    assert D.ddphi[0] == pytest.approx(1.5 * 4 * math.pi, rel=1e-12)
    assert D.dd[0] == pytest.approx(120.0, rel=1e-12)
    assert D.interval_samples == 0 and not np.any(D.gamma)
    np.testing.assert_array_equal(D.theta0, [nominal, 0.01, 3.0])  # the nominal inertia, the plant's friction (known)
    np.testing.assert_array_equal(D.half_width, [1e12] * 3)
    D = build_design(_sc(**{"controllers.robust.disturbance_bound": [150.0],
                            "controllers.robust.parameter_error": {"I": 2.0}}), "robust")
    assert (D.dphi[0], D.dd[0]) == (2.0, 150.0)


def test_pd_ff_holds_the_nominal_model_and_no_residue():
    D = build_design(_sc(), "pd-ff")
    np.testing.assert_array_equal(D.theta0, [3.0, 0.01, 3.0]) and np.testing.assert_array_equal(D.centre, D.theta0)
    assert not np.any(D.gamma) and not np.any(D.dphi) and not np.any(D.ddphi) and not np.any(D.dd)
    assert D.theta_names == ("k0[I]", "friction[fv1]", "friction[fc1]")


def test_the_residues_given_and_off():
    D = build_design(_sc(**{"control.gains.robust": "given",
                            "control.gains.residue": {"phi": [0.1], "phi_rate": [0.2], "d": [0.3]}}), "taylor-adaptive")
    assert (D.dphi[0], D.ddphi[0], D.dd[0]) == (0.1, 0.2, 0.3)
    D = build_design(_sc(**{"control.gains.robust": "off"}), "taylor-adaptive")
    assert not np.any(D.dphi) and not np.any(D.ddphi) and not np.any(D.dd) and not np.any(D.c_phi)
    assert not D.residue_elapsed
    D = build_design(_sc(**{"control.gains.residue_window": "elapsed"}), "taylor-adaptive")
    assert D.residue_elapsed
    D = build_design(_sc(**{"control.gains.residue_window": "elapsed", "control.gains.robust": "off"}), "taylor-adaptive")
    assert not D.residue_elapsed  # elapsed is a way of bounding, and there is nothing to bound


def test_the_friction_choices():
    D = build_design(_sc(**{"control.gains.friction": "none"}), "taylor-adaptive")
    assert D.fric_col.size == 0 and "friction[fv1]" not in D.theta_names
    D = build_design(_sc(**{"control.gains.friction": "known"}), "taylor-adaptive")
    i = D.theta_names.index("friction[fv1]")
    assert (D.theta0[i], D.theta0[i + 1], D.gamma[i], D.half_width[i]) == (0.01, 3.0, 0.0, 1e12)
    assert build_design(_sc(), "robust").friction_sign == "dq" and build_design(_sc(), "taylor-adaptive").friction_sign == "dqr"


def test_the_rate_state_of_bias_rate_has_no_set():
    D = build_design(_sc(), "slotine-li-bias-rate")
    i = D.theta_names.index("l1[d1]")
    assert (D.gamma[i], D.centre[i], D.half_width[i], D.theta0[i]) == (1.536e6, 0.0, 1e12, 0.0)


def test_the_rate_states_initial_value_is_the_files_second():
    """control.gains.initial.d1 = [l0, l1]: the bias starts at l0 and the rate state at l1 (the second value, the
    rate's), and a first value alone leaves the rate at 0 (mutation _rate_entry_24 read a third value)."""
    D = build_design(with_settings(_sc(), {"control.gains.initial": {"d1": [1.5, -2.5]}}), "slotine-li-bias-rate")
    assert (D.theta0[D.theta_names.index("l0[d1]")], D.theta0[D.theta_names.index("l1[d1]")]) == (1.5, -2.5)
    D = build_design(with_settings(_sc(), {"control.gains.initial": {"d1": [1.5]}}), "slotine-li-bias-rate")
    assert (D.theta0[D.theta_names.index("l0[d1]")], D.theta0[D.theta_names.index("l1[d1]")]) == (1.5, 0.0)


@pytest.mark.parametrize("settings, message", [
    ({"control.gains.interval": 0.003}, "control.gains.interval: T must be a whole number (>= 1) of control periods 0.002 s, got 0.003 s"),
    ({"control.gains.interval": 0.0011}, "control.gains.interval: T must be a whole number"),
    ({"control.gains.eps": 1.0}, "control.gains.eps: must satisfy 0 < eps < 1, got 1.0"),
    ({"controllers.taylor-adaptive.eps": 0.0}, "controllers.taylor-adaptive.eps: must satisfy 0 < eps < 1, got 0.0"),
    ({"control.gains.q_exponent": 1.99}, "control.gains.q_exponent: must be >= 2, got 1.99"),
    ({"control.gains.lookahead": -1}, "control.gains.lookahead: must be an integer >= 0"),
    ({"control.gains.prediction": "model", "control.gains.lookahead": 9}, "control.gains.lookahead: at most 8 samples"),
    ({"control.gains.boundary_layer": -0.1}, "control.gains.boundary_layer: must be >= 0"),
    ({"control.gains.Kv": [1.0, 2.0]}, "control.gains.Kv: needs 1 value(s), one per controlled joint, got 2"),
    ({"control.gains.initial.I": [5.6, 0.0]}, "control.gains.initial: the initial estimates of group k0 lie outside"),
    ({"control.gains.gamma.I": [0.0, 1.0]}, "control.gains.gamma.I[0]: must be > 0"),
    ({"control.gains.gamma.I": [1.0]}, "control.gains.gamma.I: needs a gain for coefficient 1"),
    ({"control.gains.derivative_bound": {"I": -1.0}}, "control.gains.derivative_bound.I: must be >= 0"),
    ({"control.gains.robust": "given", "control.gains.residue": {"phi": [0.1, 0.2], "phi_rate": [0.2], "d": [0.3]}},
     "control.gains.residue.phi: needs 1 value(s) >= 0"),
    ({"control.gains.gamma.J": [1.0]},
     "control.gains.gamma: unknown key 'J'; allowed: I, fv1, fc1, d1 (coefficients of the single-link design model)"),
    ({"controllers.taylor-adaptive.gamma.d2": [1.0, 2.0]}, "controllers.taylor-adaptive.gamma: unknown key 'd2' (did you mean 'd1'?)"),
    ({"control.gains.friction_sign": "x"}, "control.gains.friction_sign: must be 'dqr' or 'dq', got 'x'"),
    ({"control.gains.friction": "x"}, "control.gains.friction: must be 'estimate', 'known' or 'none', got 'x'"),
])
def test_bad_values_are_one_line_errors_naming_their_key(settings, message):
    with pytest.raises(ScenarioError) as info:
        build_design(_sc(**settings), "taylor-adaptive")
    text = str(info.value)
    assert message in text and "\n" not in text, text


def test_a_given_derivative_bound_replaces_the_computed_one():
    D = build_design(_sc(**{"control.gains.derivative_bound": {"I": 100.0},
                            "control.gains.disturbance_derivative_bound": [5000.0]}), "taylor-adaptive")
    assert D.c_phi[0] == 100.0 and D.c_d[0] == 5000.0
    assert D.dphi[0] == pytest.approx(100.0 * TS**2 / 2, rel=1e-12) and D.dd[0] == pytest.approx(5000.0 * TS**2 / 2, rel=1e-12)


def test_the_robust_bound_on_a_parameter_moved_by_a_physical_quantity():
    """The filling arm: phi = phi0 + B m_p with m_p(t) ramped 0 -> 3 kg -> 0 (B = e_last: m_p is its own parameter). Without
    a stated parameter_error the robust law's |phi_j - phi_hat_j| is the sup of a linear function of m_p over [0, 3]:
    |phi0_j - phi_hat_j| for the parameters m_p does not move, max(|0 - 1.5|, |3 - 1.5|) = 1.5 kg for m_p itself."""
    import tvadapt
    from tvadapt.scenarios._scenario import Scenario
    from tvadapt.scenarios._schema import from_dict, to_dict
    d = to_dict(tvadapt.scenario("filling-arm"))
    d["control"]["gains"].pop("parameter_error", None)
    d["controllers"]["robust"].pop("parameter_error", None)
    sc = from_dict(Scenario, d)
    D = build_design(sc, "robust")
    nominal = d["controllers"]["robust"]["nominal"]
    phi0 = sc.plant.phi.phi0  # the plant's base parameters without the payload (the file's arm)
    np.testing.assert_array_equal(np.asarray(sc.plant.phi.B)[:, 0], np.eye(7)[-1])
    names = D.model.parameter_names
    assert names[-1] == "m_p" and nominal["m_p"] == 1.5
    want = [abs(phi0[j] - nominal[n]) for j, n in enumerate(names[:-1])] + [max(abs(0.0 - 1.5), abs(3.0 - 1.5))]
    np.testing.assert_allclose(D.dphi, want, rtol=1e-12)


def test_the_boundaries_of_the_checks_and_a_fixed_laws_friction():
    """q = 2 is allowed (>= 2); a non-adaptive law keeps friction = 'none' (no friction terms), as it keeps 'known'."""
    D = build_design(_sc(**{"control.gains.q_exponent": 2.0}), "taylor-adaptive")
    np.testing.assert_array_equal(D.q_exp, [2.0] * 5)
    D = build_design(_sc(**{"control.gains.friction": "none"}), "pd-ff")
    assert D.fric_col.size == 0 and D.theta_names == ("k0[I]",)
    D = build_design(_sc(**{"control.gains.friction": "estimate"}), "pd-ff")
    assert D.theta_names == ("k0[I]", "friction[fv1]", "friction[fc1]") and not np.any(D.gamma)  # estimate -> known


def test_the_prediction_is_the_files():
    assert build_design(_sc(**{"control.gains.prediction": "model", "control.gains.lookahead": 2}), "taylor-adaptive").prediction == "model"
    assert build_design(_sc(), "taylor-adaptive").prediction == "desired"


def test_a_short_gain_list_is_a_bad_value_not_a_missing_design():
    """A gain list shorter than the order is a bad value (ScenarioError); no gain at all is a design not made
    (MissingGainError, whose message points at `tvadapt design`)."""
    from tvadapt._errors import MissingGainError
    with pytest.raises(ScenarioError) as info:
        build_design(_sc(**{"control.gains.gamma.I": [1.0]}), "taylor-adaptive")
    assert not isinstance(info.value, MissingGainError) and "tvadapt design" not in str(info.value)


def test_bounds_the_design_model_cannot_compute_are_asked_for_by_name():
    """paper-two-link designs on the reduced single-link model (33), not the plant: the robust law's parameter error
    cannot be computed from the plant's signals, so without it the error names the key; a non-positive rate gain of
    slotine-li-bias-rate names its own table."""
    import tvadapt
    from tvadapt._errors import MissingGainError
    from tvadapt.scenarios._scenario import Scenario
    from tvadapt.scenarios._schema import from_dict, to_dict
    d = to_dict(tvadapt.scenario("paper-two-link"))
    d["control"]["gains"].pop("parameter_error", None)
    d["controllers"]["robust"].pop("parameter_error", None)
    with pytest.raises(MissingGainError, match=r"^control\.gains\.parameter_error\.I: needed \(the design model differs"):
        build_design(from_dict(Scenario, d), "robust")
    with pytest.raises(ScenarioError, match=r"controllers\.slotine-li-bias-rate\.gamma\.d1\[1\]: must be > 0"):
        build_design(_sc(**{"controllers.slotine-li-bias-rate.gamma.d1": [57600.0, 0.0]}), "slotine-li-bias-rate")
