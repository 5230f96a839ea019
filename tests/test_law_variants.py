"""The law's variants (docs/method.md "Beyond the paper"): the delay-aware law (lookahead), the
bias-rate ablation (slotine-li-bias-rate), each against an independent reference.

Tolerances: the same quantity computed along two routes (a state predicted by the kernel against
the constant-acceleration motion evaluated directly at the later time; a polynomial's shifted
coefficients against numpy's evaluation) differs by round-off only, amplified by the gains
(Kv ~ 1e2..1e3 times s, s ~ Lambda q): 1e-9 relative to the torque's scale leaves four orders
of magnitude of margin over the ~1e-13 observed and would still catch a wrong term by far.
"""

import dataclasses
import hashlib
import io
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.polynomial import Polynomial
from scipy.linalg import expm

import tvadapt
from conftest import shortened
from test_controller import random_theta_in_set, single_link, two_link_same_model
from tvadapt._errors import ScenarioError
from tvadapt.controllers._build import build_design
from tvadapt.controllers._design import ControllerState
from tvadapt.equations._taylor import residue_bound
from tvadapt.scenarios._io import with_settings
from tvadapt.simulation._step import step


def motion(q0, v0, a, t):
    """A constant-acceleration motion evaluated at t directly (not by stepping from an earlier time)."""
    return q0 + v0 * t + 0.5 * a * t * t, v0 + a * t


def shift_disturbance(D, theta, h):
    """The disturbance polynomials of ``theta`` re-expanded about an origin h later (binomial formula)."""
    th = theta.copy()
    base = D.coef_param.shape[0] + D.fric_col.shape[0]
    for e in range(D.dist_joint.shape[0]):
        a, j = D.dist_joint[e], D.dist_order[e]
        th[base + e] = sum(math.comb(k, j) * h ** (k - j) * theta[base + f]
                           for f in range(D.dist_joint.shape[0]) for k in [D.dist_order[f]]
                           if D.dist_joint[f] == a and k >= j)
    return th


SCENARIOS = {"single-link": lambda: single_link(**{"control.gains.residue_window": "elapsed", "control.gains.interval": 0.02}),
             "two-link-same-model": two_link_same_model}


@pytest.mark.parametrize("controller", tvadapt.CONTROLLER_NAMES)
@pytest.mark.parametrize("which", SCENARIOS)
@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), k=st.integers(1, 3))
def test_lookahead_is_the_law_at_the_later_time_and_state(controller, which, seed, k):
    """With lookahead = k, the law at t equals the plain law at t + k Ts for a joint motion of constant
    acceleration equal to the desired one (the state prediction (L1) is then exact), its polynomials
    evaluated k samples further into the interval (L2), the update over the sample where the torque
    applies (L3). The residue window is 'elapsed' on the single link, so the residues move too. With the interval
    window the lookahead design's residue bounds are those at T + k Ts (the mutation T + k Ts -> T in
    controllers/_build.py fails this test: applied, seen to fail, reverted), and the plain law is given the same."""
    sc = SCENARIOS[which]()
    D_la = build_design(with_settings(sc, {"control.gains.lookahead": k}), controller)
    D0 = build_design(sc, controller)
    if D0.interval_samples and not D0.residue_elapsed:
        # the interval window's bounds cover the polynomials' use up to tau_ = T + k Ts (docs/method.md)
        T_k = D0.interval + k * D0.Ts
        np.testing.assert_allclose(D_la.dphi, [residue_bound(c, T_k, int(p)) for c, p in zip(D0.c_phi, D0.order_phi, strict=True)],
                                   rtol=1e-12)
        D0 = dataclasses.replace(D0, dphi=D_la.dphi, ddphi=D_la.ddphi, dd=D_la.dd)  # the same bounds on both sides
    rng = np.random.default_rng(seed)
    n = D0.joints.shape[0]
    theta = random_theta_in_set(D0, rng)
    Ts = D0.Ts
    h = k * Ts
    samples = D0.interval_samples or 1000
    c = int(rng.integers(0, samples - k - 1))  # no boundary within the k + 1 samples compared
    t = c * Ts + 0.37  # the interval started at t0 = 0.37
    a = D0.desired.derivative(t + k * Ts, 2)  # the desired acceleration at the time the torque applies
    q0 = rng.uniform(-1, 1, n)
    v0 = rng.uniform(-2, 2, n)
    q_now, dq_now = motion(q0, v0, a, t)
    q_later, dq_later = motion(q0, v0, a, t + h)
    tau_la, new_la, _ = step(D_la, ControllerState(theta, c, 0.37), t, q_now, dq_now)
    th0 = shift_disturbance(D0, theta, h) if D0.reexpand else theta  # bias-rate: d_hat is always at its origin
    tau_0, new_0, _ = step(D0, ControllerState(th0, c + (0 if D0.reexpand else k), 0.37), t + k * Ts, q_later, dq_later)
    scale = 1.0 + np.abs(tau_0).max()
    np.testing.assert_allclose(tau_la, tau_0, rtol=0, atol=1e-9 * scale)
    if not D0.reexpand:
        np.testing.assert_allclose(new_la.theta, new_0.theta, rtol=1e-9, atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), k=st.integers(0, 4), r=st.integers(1, 3))
def test_predicted_disturbance_is_exact_for_a_polynomial_of_degree_below_r(seed, k, r):
    """With the exact Taylor coefficients l_j = d^(j)(t0)/j! of a disturbance polynomial of degree
    < r, the torque's disturbance term with lookahead = k is -d(t + k Ts), evaluated independently
    by numpy from the polynomial's own coefficients about another origin."""
    rng = np.random.default_rng(seed)
    sc = single_link(**{"control.gains.lookahead": k, "control.gains.disturbance_order": r, "control.gains.interval": 0.02,
                        "control.gains.disturbance_derivative_bound": [1.0],
                        "control.gains.gamma.d1": [1.0] * r,
                        "control.gains.sets.d1": {"centre": [0.0] * r, "half_width": [1e6] * r}})
    D = build_design(sc)
    d = Polynomial(rng.uniform(-50, 50, r))  # degree r - 1, in (t - 1.0)
    t0 = 0.37
    c = int(rng.integers(0, D.interval_samples))
    t = t0 + c * D.Ts
    theta = random_theta_in_set(D, rng)
    base = D.coef_param.shape[0] + D.fric_col.shape[0]
    with_l = theta.copy()
    for e in range(D.dist_joint.shape[0]):
        j = D.dist_order[e]
        with_l[base + e] = d.deriv(j)(t0 - 1.0) / math.factorial(j) if j else d(t0 - 1.0)
    without = theta.copy()
    without[base:] = 0.0
    q, dq = np.array([0.2]), np.array([0.3])
    tau_l, _, _ = step(D, ControllerState(with_l, c, t0), t, q, dq)
    tau_0, _, _ = step(D, ControllerState(without, c, t0), t, q, dq)
    truth = d(t + k * D.Ts - 1.0)
    np.testing.assert_allclose(tau_0 - tau_l, [truth], rtol=1e-10, atol=1e-10 * (1 + np.abs(d.coef).sum()))


# (q, tau_cmd, theta, s, d_hat, phi_hat) of four short runs by the uncompiled path, recorded from main at
# 0462fa0, before lookahead existed: lookahead = 0 must reproduce them. paper-two-link's declared c_I
# and c_r have since changed (they did not hold, paper-two-link.toml): its runs here keep the values recorded with.
# The digests are of the records as 0462fa0 computed them; tests/data/before_lookahead.npz holds those arrays (written
# by this test's runs where they gave the digests, on an AMD EPYC, checked against the digests below on load).
RECORDED_TWO_LINK_BOUNDS = {"control.gains.derivative_bound": {"I": 200.0}, "control.gains.disturbance_derivative_bound": [1.2e6]}
BEFORE_LOOKAHEAD = [
    ("paper-two-link", "taylor-adaptive", {"loop.delay": 1, **RECORDED_TWO_LINK_BOUNDS}, "51e9243d27fbbe0990d53d908eb93027"),
    ("paper-single-link", "taylor-adaptive", {}, "8a2b3dcadde61b11a6a4e45a0b82dcc3"),
    ("paper-two-link", "slotine-li-bias", {"loop.delay": 1}, "993fa7247e259f2c5ff13c52e0207b51"),
    ("filling-arm", "taylor-adaptive", {}, "361d71b0ddd5950cd25e03bc14d71485"),
]
RECORDED_KEYS = ("q", "tau_cmd", "theta", "s", "d_hat", "phi_hat")
# The runs are recomputed here, maybe on another CPU, whose libm may round a sine or a power in its last bit otherwise
# (glibc's FMA and non-FMA variants do: tools/baseline-cpu). 40 samples of these loops carry such a bit into the
# records by at most a few ulps of each record's scale (measured: 0, the two libm variants agree on these runs); 1e-12
# of the scale leaves room for that, and a change of the law moves them by far more (Kv changed by 1e-8: tested below).
RECORD_TOL = 1e-12


def _recorded(i):
    data = np.load(Path(__file__).parent / "data" / "before_lookahead.npz")
    arrays = {key: data[f"{i}.{key}"] for key in RECORDED_KEYS}
    h = hashlib.sha256()
    for key in RECORDED_KEYS:  # bytes: the file holds exactly what 0462fa0 computed
        h.update(np.ascontiguousarray(arrays[key]).tobytes())
    assert h.hexdigest()[:32] == BEFORE_LOOKAHEAD[i][3]
    return arrays


def _record_mismatches(r, recorded):
    bad = []
    for key in RECORDED_KEYS:
        got, want = np.asarray(getattr(r, key)), recorded[key]
        scale = float(np.max(np.abs(want))) if want.size else 0.0
        if got.shape != want.shape or not np.allclose(got, want, rtol=0.0, atol=RECORD_TOL * max(scale, 1e-300)):
            bad.append(key)
    return bad


def _before_lookahead_run(i, settings_extra=None):
    name, controller, extra, _ = BEFORE_LOOKAHEAD[i]
    sc = with_settings(shortened(name, duration=0.04, settle=0.01), {**extra, "control.gains.lookahead": 0, **(settings_extra or {})})
    return tvadapt.simulate(sc, controller, engine="python")


@pytest.mark.parametrize("i", range(len(BEFORE_LOOKAHEAD)), ids=[f"{n}-{c}" for n, c, _, _ in BEFORE_LOOKAHEAD])
@pytest.mark.filterwarnings("ignore::tvadapt._errors.BoundExceededWarning")  # the recorded bounds do not hold (above)
def test_lookahead_zero_is_the_law_before_it(i):
    assert _record_mismatches(_before_lookahead_run(i), _recorded(i)) == []


@pytest.mark.filterwarnings("ignore::tvadapt._errors.BoundExceededWarning")
def test_the_records_tolerance_fails_a_changed_law():
    """RECORD_TOL is not loose: the single link's law with Kv 1e-8 larger misses its record."""
    sc = shortened("paper-single-link", duration=0.04, settle=0.01)
    kv = [float(v) * (1 + 1e-8) for v in sc.control.gains.Kv]
    assert "tau_cmd" in _record_mismatches(_before_lookahead_run(1, {"control.gains.Kv": kv}), _recorded(1))


@pytest.mark.parametrize("value", [-1, 1.5, True])
def test_bad_lookahead_is_a_one_line_error(value):
    with pytest.raises(ScenarioError) as err:
        build_design(single_link(**{"control.gains.lookahead": value}))
    assert "lookahead" in str(err.value) and "\n" not in str(err.value)


# --- slotine-li-bias-rate ----------------------------------------------------------------------

@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_bias_rate_update_is_the_exact_zoh_solution_of_its_ode(seed):
    """Over one sample with s held, (l0, l1) follow dl0/dt = g0 s + l1, dl1/dt = g1 s (B1): the
    kernel's update (B2), (B3) equals expm of that linear system (scipy), away from the set's edge."""
    rng = np.random.default_rng(seed)
    D = build_design(single_link(), "slotine-li-bias-rate")
    theta = random_theta_in_set(D, rng)
    base = D.coef_param.shape[0] + D.fric_col.shape[0]
    theta[base] = rng.uniform(-0.5, 0.5) * D.half_width[base]  # l0 well inside its set: the projection is idle
    theta[base + 1] = rng.uniform(-2e3, 2e3)
    q, dq = rng.uniform(-1, 1, 1), rng.uniform(-1, 1, 1) * 1e-3
    t = rng.uniform(0, 5)
    qd = D.desired.value(t)
    _, new, info = step(D, ControllerState(theta, 0, 0.0), t, qd + q * 1e-4, D.desired.derivative(t, 1) + dq)
    s = info.s[0]
    g0, g1 = D.gamma[base], D.gamma[base + 1]
    A = np.array([[0.0, 1.0, g0 * s], [0.0, 0.0, g1 * s], [0.0, 0.0, 0.0]])
    want = expm(A * D.Ts) @ np.array([theta[base], theta[base + 1], 1.0])
    np.testing.assert_allclose(new.theta[base:base + 2], want[:2], rtol=1e-12, atol=1e-12 * (1 + np.abs(want).max()))
    assert new.count == 1 and new.t0 == 0.0  # no intervals: t0 never moves


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_bias_rate_differs_from_taylor_r2_at_T_Ts_by_exactly_half_the_rate_increment(seed):
    """taylor-adaptive with r = 2, T = Ts, recentre and Gamma_l1 = 2 g1 / Ts updates l1 as the bias-rate
    law does, and l0 by g1 s Ts^2 / 2 more (B5): it carries the sample's new rate over the whole sample."""
    rng = np.random.default_rng(seed)
    sc = single_link()
    Db = build_design(sc, "slotine-li-bias-rate")
    Ts = Db.Ts
    g1 = float(sc.controllers["slotine-li-bias-rate"].gains.gamma["d1"][1])
    Dt = build_design(with_settings(sc, {"control.gains.order": {"I": 1}, "control.gains.robust": "off",
                                         "control.gains.gamma.d1": [57600.0, 2 * g1 / Ts],
                                         "control.gains.sets.d1": {"centre": [0.0, 0.0], "half_width": [250.0, 1e9]}}))
    assert Dt.interval_samples == 1 and Dt.n_theta == Db.n_theta
    theta = random_theta_in_set(Db, rng)
    base = Db.coef_param.shape[0] + Db.fric_col.shape[0]
    theta[base] = rng.uniform(-0.3, 0.3) * Db.half_width[base]
    theta[base + 1] = rng.uniform(-2e3, 2e3)
    t = rng.uniform(0, 5)
    q = Db.desired.value(t) + rng.uniform(-1e-4, 1e-4, 1)
    dq = Db.desired.derivative(t, 1) + rng.uniform(-1e-3, 1e-3, 1)
    _, nb, info = step(Db, ControllerState(theta, 0, 0.0), t, q, dq)
    _, nt, _ = step(Dt, ControllerState(theta, 0, 0.0), t, q, dq)
    s = info.s[0]
    np.testing.assert_allclose(nt.theta[base + 1], nb.theta[base + 1], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(nt.theta[base] - nb.theta[base], g1 * s * Ts**2 / 2, rtol=1e-6, atol=1e-11)


def test_bias_rate_reads_the_shared_taylor_gains_with_the_equivalent_rate_gain():
    """Without its own table, gamma.d1 = [G0, G1] of [control.gains] (taylor-adaptive's) gives the ablation
    [G0, G1 T / 2] (B5): the built-in scenario's explicit table holds exactly those values; its own table wins."""
    sc = single_link()
    with_table = build_design(sc, "slotine-li-bias-rate")
    without = build_design(with_settings(sc, {"controllers": {}}), "slotine-li-bias-rate")
    g = sc.control.gains.gamma["d1"]
    np.testing.assert_array_equal(without.gamma[-2:], [g[0], g[1] * sc.control.gains.interval / 2])
    np.testing.assert_allclose(with_table.gamma[-2:], without.gamma[-2:], rtol=1e-15)
    own = build_design(with_settings(sc, {"controllers": {"slotine-li-bias-rate": {"gamma": {"d1": [1.0, 2.0]}}}}),
                       "slotine-li-bias-rate")
    np.testing.assert_array_equal(own.gamma[-2:], [1.0, 2.0])


def test_bias_rate_logs_its_own_disturbance_estimate():
    """The logged d_hat of the re-expanded model is l0 (its polynomial at its own origin), not l0 + l1 (t - t0)."""
    r = tvadapt.simulate(shortened("paper-single-link", duration=0.2, settle=0.1), "slotine-li-bias-rate", engine="python")
    i = list(r.design.theta_names).index("l0[d1]")
    np.testing.assert_array_equal(r.d_hat[:, 0], r.theta[:, i])
    assert np.any(r.theta[:, i + 1] != 0.0)  # the rate adapts, and does not leak into the logged estimate


def test_bias_rate_needs_its_two_gains_in_one_line():
    sc = with_settings(single_link(), {"controllers": {}, "control.gains.gamma.d1": [57600.0],
                                       "control.gains.disturbance_order": 1})  # valid: the scenario does not run it
    with pytest.raises(ScenarioError) as err:
        build_design(sc, "slotine-li-bias-rate")
    assert "gamma.d1" in str(err.value) and "\n" not in str(err.value)


def test_bias_rate_has_no_intervals_no_robust_term_and_an_unbounded_rate():
    D = build_design(single_link(), "slotine-li-bias-rate")
    assert D.interval_samples == 0 and D.reexpand and D.order_d == 2 and list(D.order_phi) == [1]
    assert not np.any(D.dphi) and not np.any(D.dd)
    assert D.theta_names[-2:] == ("l0[d1]", "l1[d1]") and D.half_width[-1] > 1e11


# --- estimate_excursion --------------------------------------------------------------------------

def test_estimate_excursion_is_the_largest_normalised_distance_per_group():
    """On a run whose estimates are overwritten with known values, the metric is the hand-computed
    max |theta - centre| / half_width per group; entries without a set (the bias-rate's l1) are left out."""
    import dataclasses

    from tvadapt.simulation._metrics import compute_metrics
    sc = shortened("paper-single-link", duration=0.02, settle=0.01)
    r = tvadapt.simulate(sc, "slotine-li-bias-rate", engine="python")
    D = r.design
    theta = np.tile(D.centre, (r.t.shape[0], 1))
    names = list(D.theta_names)
    i_k0, i_fc, i_l0, i_l1 = (names.index(x) for x in ("k0[I]", "friction[fc1]", "l0[d1]", "l1[d1]"))
    theta[3, i_k0] = D.centre[i_k0] - 0.5 * D.half_width[i_k0]  # 0.5 of its set
    theta[5, i_fc] = D.centre[i_fc] + 0.25 * D.half_width[i_fc]
    theta[7, i_l0] = D.centre[i_l0] + 0.9 * D.half_width[i_l0]
    theta[2, i_l1] = 1e9  # no set: not a group of the metric
    m = compute_metrics(dataclasses.replace(r, theta=theta))
    assert m["estimate_excursion"] == pytest.approx({"k0": 0.5, "friction": 0.25, "l0": 0.9}, rel=1e-12)
    assert m["estimate_excursion_max"] == pytest.approx(0.9, rel=1e-12)


@pytest.mark.parametrize("controller", ["taylor-adaptive", "slotine-li-bias"])
def test_estimate_excursion_stays_inside_the_set_and_reaches_the_sweep_table(tmp_path, controller):
    """P <= 1 (13) bounds each normalised coordinate by (1 - eps/2)^(1/q); the sweep table carries the
    metric's per-group values and maximum, as metrics.json has them."""
    from tvadapt.experiments.sweep._driver import read_table
    sc_settings = {"loop.duration": 0.3, "loop.settle_time": 0.1}
    from conftest import fixture_scenario
    base = fixture_scenario("paper-single-link")
    tvadapt.sweep(base, grid={"control.gains.Lambda": [20.0]}, settings=sc_settings,
                          controllers=[controller], out=tmp_path / "s", workers=1, figures=False, log=io.StringIO())
    r = tvadapt.simulate(with_settings(base, sc_settings), controller)
    m = r.metrics()
    bound = (1 - r.design.eps[0] / 2) ** (1 / r.design.q_exp[0])
    assert m["estimates_within_sets"] and 0 < m["estimate_excursion_max"] <= bound + 1e-12
    row = read_table(tmp_path / "s").iloc[0]  # the durable table.csv, read back
    assert row["estimate_excursion_max"] == m["estimate_excursion_max"]
    for g, v in m["estimate_excursion"].items():
        assert row[f"estimate_excursion_{g}"] == v


# --- the boundary rule "smooth" ----------------------------------------------------------------

def _polynomials(D):
    """[(entry indices by order)] for every estimated polynomial of more than one coefficient."""
    polys = []
    for j, p in enumerate(D.order_phi):
        if p > 1:
            polys.append([next(e for e in range(D.coef_param.shape[0]) if D.coef_param[e] == j and D.coef_order[e] == i)
                          for i in range(p)])
    base = D.coef_param.shape[0] + D.fric_col.shape[0]
    if D.order_d > 1:
        for a in range(D.joints.shape[0]):
            polys.append([base + next(e for e in range(D.dist_joint.shape[0]) if D.dist_joint[e] == a and D.dist_order[e] == i)
                          for i in range(D.order_d)])
    return polys


def _shifted(theta, polys, T):
    """Each polynomial re-expanded about an origin T later, by numpy (p(u + T) as a Polynomial)."""
    out = theta.copy()
    for idx in polys:
        poly = Polynomial(theta[idx])(Polynomial([T, 1.0]))
        c = np.zeros(len(idx))
        c[:len(poly.coef)] = poly.coef
        out[idx] = c
    return out


def _group_P(D, theta):
    from tvadapt.equations._projection import projection_function
    return [projection_function(theta[D.group == g], D.centre[D.group == g], D.half_width[D.group == g], D.eps[g], D.q_exp[g])
            for g in range(len(D.group_names))]


def _dist2(D, x):
    return float((((x - D.centre) ** 2) / D.gamma_safe).sum())


@pytest.mark.filterwarnings("ignore:.*outside the inner projection set")  # random sets need not hold the truth here
@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), p=st.integers(2, 3), r=st.integers(2, 3), samples=st.integers(1, 40),
       spread=st.sampled_from([0.3, 1.0, 3.0]))
def test_smooth_reset_is_continuous_stays_in_the_set_and_never_moves_away_from_the_centre(seed, p, r, samples, spread):
    """(S1)-(S3) on random estimates (also far outside the set, spread 3), sets, orders and intervals T:
    the estimates land in P <= 1; every coefficient but each polynomial's highest is the numpy re-expansion
    of the old polynomial wherever its group stayed inside its set (the estimated function and its first
    p - 2 derivatives are continuous); the Gamma^-1 distance to the set centres grows by no more than the
    continuity forces (not at all when the highest coefficient can absorb it)."""
    from tvadapt.simulation._step import interval_reset
    rng = np.random.default_rng(seed)
    sc = single_link(**{"control.gains.reset": "smooth", "control.gains.interval": samples * 0.002,
                        "control.gains.order": {"I": p}, "control.gains.disturbance_order": r,
                        "control.gains.gamma.I": list(rng.uniform(1, 1e3, p)),
                        "control.gains.gamma.d1": list(10 ** rng.uniform(3, 9, r)),
                        "control.gains.sets.I": {"centre": [3.0] + [0.0] * (p - 1), "half_width": [2.5] + list(rng.uniform(5, 80, p - 1))},
                        "control.gains.sets.d1": {"centre": [0.0] * r, "half_width": list(rng.uniform(100, 3e4, r))}})
    D = build_design(sc)
    theta = D.centre + spread * rng.uniform(-1, 1, D.n_theta) * D.half_width
    polys = _polynomials(D)
    T = D.interval
    new = interval_reset(D, theta)
    shifted = _shifted(theta, polys, T)
    assert max(_group_P(D, new)) <= 1.0 + 1e-9
    P_shift = _group_P(D, shifted)
    for idx in polys:
        for e in idx[:-1]:
            if P_shift[D.group[e]] <= 1.0:  # that group needed no projection: carried over exactly
                assert new[e] == pytest.approx(shifted[e], rel=1e-12, abs=1e-12 * D.half_width[e])
    # the distance to the centres, polynomial by polynomial (the other entries are only clipped: never farther)
    bound = 0.0
    rest = np.ones(D.n_theta, bool)
    for idx in polys:
        rest[idx] = False
        w = 1.0 / D.gamma_safe[idx]
        d_old = float((((theta[idx] - D.centre[idx]) ** 2) * w).sum())
        forced = float((((shifted[idx][:-1] - D.centre[idx][:-1]) ** 2) * w[:-1]).sum())
        bound += max(d_old, forced)
    bound += float((((theta[rest] - D.centre[rest]) ** 2) / D.gamma_safe[rest]).sum())
    assert _dist2(D, new) <= bound * (1 + 1e-12) + 1e-300


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), samples=st.integers(1, 20))
def test_smooth_reset_is_recentre_when_the_shift_moves_no_polynomial_away_from_its_centre(seed, samples):
    """Each polynomial's rate points back toward its centre, so its re-expansion is no farther from the
    centres than before: "smooth" then changes nothing beyond the Taylor shift, bit for bit "recentre"."""
    from tvadapt.simulation._step import interval_reset
    rng = np.random.default_rng(seed)
    sc = single_link(**{"control.gains.interval": samples * 0.002})
    Ds = build_design(with_settings(sc, {"control.gains.reset": "smooth"}))
    Dr = build_design(sc)
    theta = random_theta_in_set(Dr, rng)
    for idx in _polynomials(Dr):
        u0 = theta[idx[0]] - Dr.centre[idx[0]]
        theta[idx[1]] = -np.sign(u0) * min(abs(theta[idx[1]]), abs(u0) / Dr.interval)  # |u0 + T k1| <= |u0|
    np.testing.assert_array_equal(interval_reset(Ds, theta), interval_reset(Dr, theta))


@settings(max_examples=50, deadline=None)
@given(T=st.floats(1e-4, 1.0), g0=st.floats(1e-3, 1e6), g1=st.floats(1e-3, 1e6), lam=st.floats(0.0, 1.0))
def test_no_value_continuous_rule_is_non_expansive_in_the_lyapunov_metric(T, g0, g1, lam):
    """Proposition (S4): a boundary map that keeps the value, k0 <- k0 + T k1, whatever it does with k1
    (here k1 <- lam k1), has Gamma^-1 - M^T Gamma^-1 M indefinite: some estimate error grows in V (18).
    So "smooth" can only promise what (S3) says, not V non-increasing for every error."""
    Gi = np.diag([1 / g0, 1 / g1])
    M = np.array([[1.0, T], [0.0, lam]])
    assert np.linalg.eigvalsh(Gi - M.T @ Gi @ M).min() < 0


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_the_elapsed_window_bounds_the_residue_at_the_end_of_the_held_sample(seed):
    """residue_window = 'elapsed': the robust term of (10) at sample c of an interval is
    ``rho = sum_j |Y1_j| c_j tau^p/p! + 1/2 sum_j |Y2_j| c_j tau^(p-1)/(p-1)! + c_d tau^r/r!`` (5), (7), (9) with
    ``tau = (c + 1) Ts``: the torque computed at ``c Ts`` acts until ``(c + 1) Ts`` under the zero-order hold
    (docs/method.md). Written from the formulas, with the design model's own regressors; the mutation
    ``tau_ + D.Ts -> tau_`` in engine/_kernel.py fails it (applied, seen to fail, reverted)."""
    sc = single_link(**{"control.gains.residue_window": "elapsed", "control.gains.interval": 0.02})
    D = build_design(sc)
    assert D.residue_elapsed and D.interval_samples > 2
    rng = np.random.default_rng(seed)
    theta = random_theta_in_set(D, rng)
    c = int(rng.integers(0, D.interval_samples - 1))
    t = 0.5 + c * D.Ts
    n = D.joints.shape[0]
    q, dq = rng.uniform(-1, 1, n), rng.uniform(-2, 2, n)
    _, _, info = step(D, ControllerState(theta, c, 0.5), t, q, dq)
    qd, dqd, ddqd = (D.desired.derivative(t, k) for k in range(3))
    e, de = q - qd, dq - dqd
    s = de + D.lam * e
    dqr, ddqr = dqd - D.lam * e, ddqd - D.lam * de
    Y1 = D.model.regressor(q, dq, dqr, ddqr)
    Y2 = D.model.inertia_regressor(q, dq + dqr)
    tau = (c + 1) * D.Ts
    p = np.asarray(D.order_phi)
    dphi = np.array([cj * tau ** int(pj) / math.factorial(int(pj)) for cj, pj in zip(D.c_phi, p, strict=True)])
    ddphi = np.array([cj * tau ** int(pj - 1) / math.factorial(int(pj - 1)) for cj, pj in zip(D.c_phi, p, strict=True)])
    r = int(D.order_d)
    dd = np.asarray(D.c_d) * (tau ** r / math.factorial(r) if r > 0 else 1.0)
    rho = np.abs(Y1) @ dphi + 0.5 * np.abs(Y2) @ ddphi + dd
    assert np.any(rho > 0)
    np.testing.assert_allclose(info.robust, rho * np.sign(s), rtol=1e-12, atol=1e-15)
