"""The law (10), (15)-(17) against independent transcriptions, and the Lyapunov inequality (20).

Tolerances: torques and increments that are the same algebra evaluated in a different order
agree to 1e-12 relative; the Lyapunov inequality is checked with 1e-9 of the terms' scale (the
inequality is tight, V' = -s^T Kv s - sum rho|s| + ..., so round-off is the only slack).
"""

import dataclasses
import math

import numpy as np
import pytest

import tvadapt
from tvadapt.controllers._build import build_design
from tvadapt.controllers._design import ControllerState
from tvadapt.scenarios._io import with_settings
from tvadapt.simulation._step import estimated_functions, interval_reset, step


def single_link(**settings):
    from tvadapt.experiments.study import hand_made  # the paper's Section 5 law with its hand-made gains (r = 2)
    sc = hand_made("paper-single-link")
    return with_settings(sc, settings) if settings else sc


TWO_LINK_SAME_MODEL = {
    "plant.model": "two-link",
    "plant.parameters": {"p1": {"offset": 3.4, "amplitude": [0.2], "frequency": [1.0]},
                         "p2": {"offset": 0.4, "amplitude": [0.05], "frequency": [2.0]}, "p3": 0.3},
    "plant.disturbance": [{"amplitude": [20.0], "frequency": [1.5]}, {"amplitude": [5.0], "frequency": [2.5]}],
    "plant.viscous": [0.3, 0.2], "plant.coulomb": [1.0, 0.5], "plant.q0": [0.0, 0.0], "plant.dq0": [1.0, 1.0],
    "control.desired": [{"amplitude": [0.5], "frequency": [0.5]}, {"amplitude": [0.8], "frequency": [0.3]}],
    "control.gains": {
        "Kv": [100.0, 20.0], "Lambda": [10.0, 10.0], "interval": 0.02, "order": {"p1": 2, "p2": 2, "p3": 1},
        "disturbance_order": 2, "friction_sign": "dq", "nominal": {"p1": 3.4, "p2": 0.4, "p3": 0.3},
        "gamma": {"p1": [1.0, 10.0], "p2": [1.0, 10.0], "p3": [1.0], "fv1": [1.0], "fc1": [1.0], "fv2": [1.0],
                  "fc2": [1.0], "d1": [100.0, 1000.0], "d2": [100.0, 1000.0]},
        "sets": {"p1": {"centre": [3.4, 0.0], "half_width": [1.0, 5.0]}, "p2": {"centre": [0.4, 0.0], "half_width": [0.3, 2.0]},
                 "p3": {"centre": [0.3], "half_width": [0.2]}, "fv1": {"centre": [0.5], "half_width": [1.0]},
                 "fc1": {"centre": [1.0], "half_width": [2.0]}, "fv2": {"centre": [0.5], "half_width": [1.0]},
                 "fc2": {"centre": [1.0], "half_width": [2.0]}, "d1": {"centre": [0.0, 0.0], "half_width": [60.0, 500.0]},
                 "d2": {"centre": [0.0, 0.0], "half_width": [60.0, 500.0]}},
        "q_exponent": 4.0,
        "initial": {}},
    "controllers": {},
}


def two_link_same_model():
    return with_settings(single_link(), {k: v for k, v in TWO_LINK_SAME_MODEL.items()})


def true_theta(D, plant, t0):
    th = np.zeros(D.n_theta)
    for e in range(D.coef_param.shape[0]):
        j, i = D.coef_param[e], D.coef_order[e]
        th[e] = plant.phi.derivative(t0, i)[j] / math.factorial(i)
    b = D.coef_param.shape[0]
    fr = np.concatenate([plant.friction[:plant.n][D.joints], plant.friction[plant.n:][D.joints]])
    th[b:b + D.fric_col.shape[0]] = fr[D.fric_col]
    b += D.fric_col.shape[0]
    for e in range(D.dist_joint.shape[0]):
        a, j = D.dist_joint[e], D.dist_order[e]
        th[b + e] = plant.dist.derivative(t0, j)[a] / math.factorial(j)
    return th


def random_theta_in_set(D, rng):
    """Estimates anywhere in the set P <= 1, including the projection's active band."""
    u = rng.uniform(-1, 1, D.n_theta)
    G = len(D.group_names)
    for g in range(G):
        idx = D.group == g
        k = idx.sum()
        # scale so that sum |u|^q = (1 - eps/2) * r, r uniform in [0, 1]: covers P in [-2/eps+2, 1]
        s = (np.abs(u[idx]) ** D.q_exp[g]).sum()
        r = rng.uniform(0.0, 1.0) * (1 - D.eps[g] / 2)
        u[idx] *= (r / s) ** (1.0 / D.q_exp[g]) if s > 0 else 0.0
        assert k > 0
    return D.centre + u * D.half_width


# Control period of the Lyapunov test: the controller's exact-ZOH increment over one sample, divided by Ts, is
# the continuous estimator rate of (15)-(17) at tau_ up to O(Ts) (Phi's integral over [tau_, tau_ + Ts] / Ts =
# Phi(tau_) + O(Ts)); at 1e-6 s that O(Ts) is ~1e-6 of the terms, under the test's 1e-5 tolerance.
LYAPUNOV_TS = {"loop.Ts": 1e-6, "loop.substep": 2.5e-7}


def inner_point(D, rng):
    """A random point of every group's inner set P <= 0 (sum |u|^q <= 1 - eps)."""
    u = rng.uniform(-1, 1, D.n_theta)
    for g in range(len(D.group_names)):
        idx = D.group == g
        u[idx] *= (rng.uniform(0.0, 1.0) * (1 - D.eps[g]) / (np.abs(u[idx]) ** D.q_exp[g]).sum()) ** (1.0 / D.q_exp[g])
    return D.centre + u * D.half_width


def two_link_gamma_weighted():
    """The two-link design with Gamma *not* a multiple of the identity inside any projection group (k0, k1,
    friction, l0, l1 each mix rates over a factor 5-40), and sets whose centres are off the plant's true
    coefficients (the true k0[p1] between u = -0.7 and -0.3, k0[p2] up to u = +0.67, ...) so that the Gamma-weighted projection (14) and
    an identity-metric one differ in sign of their effect on V."""
    g = dict(TWO_LINK_SAME_MODEL["control.gains"])
    g["gamma"] = dict(g["gamma"], p1=[1.0, 10.0], p2=[8.0, 2.0], p3=[0.2], fv1=[1.0], fc1=[5.0], fv2=[0.3], fc2=[2.0],
                      d1=[100.0, 2000.0], d2=[600.0, 100.0])
    g["sets"] = dict(g["sets"], p1={"centre": [3.9, 2.0], "half_width": [1.0, 5.0]},
                     p2={"centre": [0.25, -0.8], "half_width": [0.3, 2.0]}, p3={"centre": [0.42], "half_width": [0.2]},
                     d1={"centre": [-20.0, 200.0], "half_width": [60.0, 500.0]},
                     d2={"centre": [30.0, -250.0], "half_width": [60.0, 500.0]})
    return with_settings(two_link_same_model(), {"control.gains": g})


@pytest.mark.parametrize("make", [
    lambda: single_link(**{"control.gains.friction_sign": "dq", "control.gains.interval": 0.02, **LYAPUNOV_TS}),
    lambda: single_link(**{"control.gains.friction_sign": "dq", "control.gains.interval": 0.02,
                           "control.gains.residue_window": "elapsed", **LYAPUNOV_TS}),
    lambda: with_settings(two_link_same_model(), LYAPUNOV_TS),
    lambda: with_settings(two_link_gamma_weighted(), LYAPUNOV_TS)],
    ids=["single-link", "single-link-elapsed-window", "two-link", "two-link-gamma-weighted"])
def test_lyapunov_derivative_bounded_by_minus_s_Kv_s(make, rng):
    """Within an interval, on a plant meeting the assumptions (friction sign as the plant's,
    true coefficients in P <= 0), V' <= -s^T Kv s at any state and any estimates in the set (20).

    The estimator rate in V' is the update the controller applies: ``(theta_next - theta) / Ts`` from
    :func:`step` (its exact-ZOH increment and its projection, steps (a)-(b)), not one rebuilt here. With n = 2,
    estimates drawn across the projection's active band 0 < P <= 1 (the test asserts it was active), and in the
    ``two-link-gamma-weighted`` design Gamma differs within every group.

    The projection's share of (20) is checked on its own, in the discrete form the applied step has: on each
    group ``|theta_next - theta*|`` in the Gamma^-1 norm is at most that of the unprojected step (the same design
    with sets 1e9 times wider), for the plant's coefficients and for a random point of the inner set.

    Mutations this catches (each applied, this test run and seen to fail, reverted): Gamma replaced by the
    identity in the smooth projection (14) (``gamma[j]`` dropped from ``gGg`` and ``out[j]`` in
    ``smooth_projection_into``) fails ``single-link``, ``single-link-elapsed-window`` and
    ``two-link-gamma-weighted`` (relative excess 4e-4, 4e-4, 3e-5 against 1e-9) and passes ``two-link``, whose
    groups have Gamma a multiple of the identity; the robust term's sign flipped (``robust[a] *= -sw[a]`` in
    ``law_torque_into``) fails all four. Not caught here: the identity metric in the discrete safeguard (b)
    (``metric_projection``), whose rare path these samples seldom reach (tests/test_projection.py tests it).
    """
    sc = make()
    plant = sc.plant
    D = build_design(sc, "taylor-adaptive", plant)
    n = D.joints.shape[0]
    G = len(D.group_names)
    worst = -np.inf
    active = 0
    worst_projection = -np.inf
    # the same design with sets 1e9 times wider: its step is the unprojected update -Gamma (int Phi)^T s
    unprojected = dataclasses.replace(D, half_width=D.half_width * 1e9)
    theta_true_cache = {}
    for _ in range(400):
        count = int(rng.integers(0, D.interval_samples - 1))  # not the last sample: no interval reset in the step
        tau_ = count * D.Ts
        t = rng.uniform(0.5, 5.0)
        t0 = t - tau_
        q, dq = rng.uniform(-2, 2, n), rng.uniform(-3, 3, n)
        theta = random_theta_in_set(D, rng)
        u, new_state, info = step(D, ControllerState(theta, count, t0), t, q, dq)
        rate = (new_state.theta - theta) / D.Ts  # the update the controller applied, per second
        s = info.s
        dqd, ddqd = D.desired.derivative(t, 1), D.desired.derivative(t, 2)
        ddqr = ddqd - D.lam * (dq - dqd)
        ddq = plant.acceleration(t, q, dq, u, dq)
        M = plant.model.mass_matrix(q, plant.parameters(t))
        h = 1e-6
        Mdot = (plant.model.mass_matrix(q + h * dq, plant.parameters(t + h))
                - plant.model.mass_matrix(q - h * dq, plant.parameters(t - h))) / (2 * h)
        key = round(t0, 12)
        err = theta - theta_true_cache.setdefault(key, true_theta(D, plant, t0))
        Vdot = s @ M @ (ddq - ddqr) + 0.5 * s @ Mdot @ s + np.sum(err * rate / D.gamma)
        bound = -s @ (D.Kv * s)
        scale = 1.0 + abs(s @ M @ (ddq - ddqr)) + abs(np.sum(err * rate / D.gamma))
        worst = max(worst, (Vdot - bound) / scale)
        # the projection's share of (20), in the discrete form the applied step has: V_g(theta_next) <=
        # V_g(theta + unprojected step), V_g = |theta - theta*|^2 in Gamma^-1 on each group, for the plant's
        # coefficients and a random point of the inner set P <= 0 (the lemma in equations/_projection.py)
        free = step(unprojected, ControllerState(theta, count, t0), t, q, dq)[1].theta
        for star in (theta - err, inner_point(D, rng)):
            for g in range(G):
                idx = D.group == g
                v_next = np.sum((new_state.theta - star)[idx] ** 2 / D.gamma[idx])
                v_free = np.sum((free - star)[idx] ** 2 / D.gamma[idx])
                worst_projection = max(worst_projection, (v_next - v_free) / v_free)
        for g in range(G):
            idx = D.group == g
            uu = (theta[idx] - D.centre[idx]) / D.half_width[idx]
            if (2.0 / D.eps[g]) * (np.sum(np.abs(uu) ** D.q_exp[g]) - 1.0 + D.eps[g]) > 0:
                active += 1
    assert active > 0  # the projection's band was sampled
    assert worst_projection <= 1e-9, worst_projection  # 1e-9: round-off of sums of a few squares
    assert worst <= 1e-5, worst  # 1e-5: O(Ts) = 1e-6 of the ZOH increment and the finite-difference dM/dt (step 1e-6)


def test_single_link_law_25_28_is_the_general_law_on_model_21(rng):
    """An independent transcription of (25)-(27) (with the corrections of docs/corrections.md) equals the
    general controller on the single-link model: torque and the exact-ZOH update."""
    sc = single_link(**{"control.gains.interval": 0.01})
    D = build_design(sc, "taylor-adaptive")
    Ts, T = D.Ts, D.interval
    names = D.theta_names
    ix = {k: names.index(k) for k in ("k0[I]", "k1[I]", "friction[fv1]", "friction[fc1]", "l0[d1]", "l1[d1]")}
    g = {k: D.gamma[i] for k, i in ix.items()}
    cI, cd = 1.5 * (4 * np.pi) ** 2, 120 * (3 * np.pi) ** 2
    K1, K2, K3 = cI * T**2 / 2, cI * T, cd * T**2 / 2  # (26)
    for _ in range(300):
        count = int(rng.integers(0, D.interval_samples - 1))  # not the last sample: no reset inside
        tau_ = count * Ts
        t = rng.uniform(0, 10)
        # near the trajectory, estimates well inside their sets: the projection stays inactive
        q = D.desired.value(t) + rng.uniform(-1e-3, 1e-3, 1)
        dq = D.desired.derivative(t, 1) + rng.uniform(-1e-2, 1e-2, 1)
        theta = D.centre + rng.uniform(-0.3, 0.3, D.n_theta) * D.half_width
        k0, k1, fv, fc, l0, l1 = (theta[ix[k]] for k in ix)
        qd, dqd, ddqd = (D.desired.derivative(t, i)[0] for i in range(3))
        lam, Kv = D.lam[0], D.Kv[0]
        e, de = q[0] - qd, dq[0] - dqd
        s = de + lam * e
        dqr, ddqr = dqd - lam * e, ddqd - lam * de
        U = K1 * abs(ddqr) + 0.5 * K2 * abs(dq[0] + dqr) + K3
        tau25 = ((k0 + k1 * tau_) * ddqr + k1 * 0.5 * (dq[0] + dqr) + fv * dq[0] + fc * np.sign(dqr)
                 - Kv * s - l0 - l1 * tau_ - U * np.sign(s))
        tau, new, _ = step(D, ControllerState(theta, count, 0.0), t, q, dq)
        assert tau[0] == pytest.approx(tau25, rel=1e-12, abs=1e-9)
        # (27) integrated over [tau_, tau_ + Ts] with s, ddqr, dq, dqr held
        i0, i1 = Ts, ((tau_ + Ts) ** 2 - tau_**2) / 2
        d = {"k0[I]": -g["k0[I]"] * ddqr * s * i0,
             "k1[I]": -g["k1[I]"] * (i1 * ddqr + 0.5 * (dq[0] + dqr) * i0) * s,
             "friction[fv1]": -g["friction[fv1]"] * dq[0] * s * i0,
             "friction[fc1]": -g["friction[fc1]"] * np.sign(dqr) * s * i0,
             "l0[d1]": g["l0[d1]"] * s * i0, "l1[d1]": g["l1[d1]"] * s * i1}
        for k, i in ix.items():
            assert new.theta[i] - theta[i] == pytest.approx(d[k], rel=1e-9, abs=1e-12)


def test_slotine_li_and_bias_are_the_textbook_laws(rng):
    sc = single_link()
    for name, has_bias in (("slotine-li", False), ("slotine-li-bias", True)):
        D = build_design(sc, name)
        assert D.interval_samples == 0 and not np.any(D.dphi) and not np.any(D.dd)
        for _ in range(100):
            t = rng.uniform(0, 10)
            q = D.desired.value(t) + rng.uniform(-1e-3, 1e-3, 1)
            dq = D.desired.derivative(t, 1) + rng.uniform(-1e-2, 1e-2, 1)
            theta = D.centre + rng.uniform(-0.3, 0.3, D.n_theta) * D.half_width
            tau, new, info = step(D, ControllerState(theta, 0, 0.0), t, q, dq)
            qd, dqd, ddqd = (D.desired.derivative(t, i)[0] for i in range(3))
            e, de = q[0] - qd, dq[0] - dqd
            s = de + D.lam[0] * e
            Y = np.array([ddqd - D.lam[0] * de, dq[0], np.sign(dqd - D.lam[0] * e)] + ([-1.0] if has_bias else []))
            assert tau[0] == pytest.approx(Y @ theta - D.Kv[0] * s, rel=1e-12)
            np.testing.assert_allclose(new.theta - theta, -D.gamma * Y * s * D.Ts, rtol=1e-10, atol=1e-14)


def test_robust_law_22_and_pd_ff(rng):
    sc = single_link()
    R = build_design(sc, "robust")
    P = build_design(sc, "pd-ff")
    cI_err, dI, dmax = 1.5, 1.5 * 4 * np.pi, 120.0  # (23): |I_hat - I| <= 1.5, |dI/dt| <= 18.85, |d| <= 120
    for _ in range(100):
        t = rng.uniform(0, 10)
        q, dq = rng.uniform(-1, 1, 1), rng.uniform(-3, 3, 1)
        qd, dqd, ddqd = (R.desired.derivative(t, i)[0] for i in range(3))
        e, de = q[0] - qd, dq[0] - dqd
        s, dqr, ddqr = de + R.lam[0] * e, dqd - R.lam[0] * e, ddqd - R.lam[0] * de
        U = cI_err * abs(ddqr) + 0.5 * dI * abs(dq[0] + dqr) + dmax
        ref = 3.0 * ddqr + 0.01 * dq[0] + 3.0 * np.sign(dq[0]) - R.Kv[0] * s - U * np.sign(s)
        tau, new, _ = step(R, ControllerState(R.theta0, 0, 0.0), t, q, dq)
        assert tau[0] == pytest.approx(ref, rel=1e-12)
        np.testing.assert_array_equal(new.theta, R.theta0)  # nothing adapts
        tau, _, _ = step(P, ControllerState(P.theta0, 0, 0.0), t, q, dq)
        ref = 3.0 * ddqd + 0.01 * dqd + 3.0 * np.sign(dqd) - P.Kv[0] * (de + P.lam[0] * e)
        assert tau[0] == pytest.approx(ref, rel=1e-12)


def test_interval_resets(rng):
    sc = single_link(**{"control.gains.interval": 0.01})
    D = build_design(sc, "taylor-adaptive")
    theta = D.centre + rng.uniform(-0.2, 0.2, D.n_theta) * D.half_width
    T = D.interval
    phi_end, d_end = estimated_functions(D, theta, T)
    shifted = interval_reset(D, theta)
    phi0, d0 = estimated_functions(D, shifted, 0.0)
    np.testing.assert_allclose(phi0, phi_end, rtol=1e-13)  # recentre: the estimate is continuous
    np.testing.assert_allclose(d0, d_end, rtol=1e-13)
    k1 = D.theta_names.index("k1[I]")
    assert shifted[k1] == theta[k1]  # p = 2: the slope is kept
    import dataclasses
    H = dataclasses.replace(D, reset="hold")
    np.testing.assert_array_equal(interval_reset(H, theta), theta)
    R = dataclasses.replace(D, reset="restart")
    out = interval_reset(R, theta)
    fr = [D.theta_names.index("friction[fv1]"), D.theta_names.index("friction[fc1]")]
    poly = [i for i in range(D.n_theta) if i not in fr]
    np.testing.assert_array_equal(out[poly], D.centre[poly])
    np.testing.assert_array_equal(out[fr], theta[fr])  # constant parameters are not restarted


def test_zoh_integral_lets_l1_adapt_when_T_equals_Ts(rng):
    """docs/method.md: with T = Ts every sample is at t = t0, so an Euler step would never move l_1."""
    D = build_design(single_link(), "taylor-adaptive")
    assert D.interval_samples == 1
    l1 = D.theta_names.index("l1[d1]")
    theta = D.theta0.copy()
    t = 0.3
    q, dq = D.desired.value(t) + 1e-4, D.desired.derivative(t, 1)
    _, new, info = step(D, ControllerState(theta, 0, 0.0), t, q, dq)
    assert new.theta[l1] - theta[l1] == pytest.approx(D.gamma[l1] * D.Ts**2 / 2 * info.s[0], rel=1e-12)
    assert new.theta[l1] != theta[l1]


def test_make_controller_step_two_link():
    ctrl = tvadapt.make_controller("paper-two-link")
    tau = ctrl.step(0.0, np.zeros(2), np.array([1.5707963267948966, 0.0]))
    assert tau.shape == (2,) and tau[1] == 4.0 and np.isfinite(tau[0])
    before = ctrl.state.theta.copy()
    ctrl.step(0.002, np.array([0.01, 0.0]), np.array([1.5, 0.1]))
    assert not np.array_equal(ctrl.state.theta, before)
    ctrl.reset()
    np.testing.assert_array_equal(ctrl.state.theta, ctrl.design.theta0)
    assert "k0[I]" in ctrl.estimates
    with pytest.raises(ValueError, match="q and dq must each have 2 entries"):
        ctrl.step(0.0, [0.0], [0.0])
    with pytest.raises(ValueError, match="must be finite"):
        ctrl.step(0.0, [np.nan, 0.0], [0.0, 0.0])


def two_link_order_3():
    """The two-link design with Taylor order 3 for p1 and p2 and disturbance order 3: W_2 = tau_^2 Y1 + tau_ Y2
    is in the law."""
    g = dict(TWO_LINK_SAME_MODEL["control.gains"])
    g["order"] = {"p1": 3, "p2": 3, "p3": 1}
    g["disturbance_order"] = 3
    g["gamma"] = dict(g["gamma"], p1=[1.0, 10.0, 100.0], p2=[1.0, 10.0, 100.0], d1=[100.0, 1000.0, 1e4],
                      d2=[100.0, 1000.0, 1e4])
    g["sets"] = dict(g["sets"], p1={"centre": [3.4, 0.0, 0.0], "half_width": [1.0, 5.0, 50.0]},
                     p2={"centre": [0.4, 0.0, 0.0], "half_width": [0.3, 2.0, 30.0]},
                     d1={"centre": [0.0, 0.0, 0.0], "half_width": [60.0, 500.0, 5000.0]},
                     d2={"centre": [0.0, 0.0, 0.0], "half_width": [60.0, 500.0, 5000.0]})
    return with_settings(two_link_same_model(), {"control.gains": g})


def polynomial_of(names, prefix, key, theta):
    """The estimated polynomial sum_i theta[prefix i [key]] tau_^i (4), (8), read from the estimates by name."""
    from numpy.polynomial import Polynomial

    c = [0.0] * 4
    for idx, nm in enumerate(names):
        if nm.startswith(prefix) and nm.endswith(f"[{key}]") and nm[len(prefix)].isdigit():
            c[int(nm[len(prefix):nm.index("[")])] = theta[idx]
    return Polynomial(c)


def torque_without_feedback(names, regs, theta, x):
    """Y1 phi_hat(x) + 1/2 Y2 phi_hat'(x) + Yf f_hat - d_hat(x) on the two-link model (10)."""
    Y1, Y2, Yf = regs
    phi = np.array([polynomial_of(names, "k", p, theta)(x) for p in ("p1", "p2", "p3")])
    dphi = np.array([polynomial_of(names, "k", p, theta).deriv()(x) for p in ("p1", "p2", "p3")])
    f = np.array([theta[names.index(f"friction[{k}]")] for k in ("fv1", "fv2", "fc1", "fc2")])
    d = np.array([polynomial_of(names, "l", f"d{a + 1}", theta)(x) for a in range(2)])
    return Y1 @ phi + 0.5 * Y2 @ dphi + Yf @ f - d


def test_order_3_law_is_Y1_phi_hat_plus_half_Y2_phi_hat_dot(rng):
    """Order p = 3 on two links against a transcription of the paper's form before expansion (NOTES (4)-(10),
    docs/method.md): ``Phi theta = Y1 phi_hat(tau_) + 1/2 Y2 d phi_hat/dt(tau_) + Yf f_hat - d_hat(tau_)`` with
    phi_hat, d_hat numpy polynomials in tau_ = t - t0 built from the estimates by name and differentiated by
    numpy; the exact-ZOH update ``-Gamma int (d Phi theta / d theta)^T s dt`` with the integral by 4-point
    Gauss-Legendre (exact for the cubic integrands).

    Catches: the (i/2) factor of W_i (equations/_law.py ``design_regressor``: ``0.5 * i`` -> ``0.5``) fails torque
    and update at i = 2 (applied, seen to fail, reverted); any error in the powers of tau_. Tolerance: the same
    algebra along two routes, 1e-12 relative on the torque; 1e-9 relative (or 1e-9 of the largest increment, for
    entries that are a cancellation of terms up to 1e4 times larger) on the increments. Without this test the
    mutation above passes the whole of tests/test_controller.py and tests/test_law_variants.py."""
    sc = two_link_order_3()
    D = build_design(sc, "taylor-adaptive")
    wide = dataclasses.replace(D, half_width=D.half_width * 1e9)  # the projection never active: the raw update
    names = D.theta_names
    assert any(nm.startswith("k2[") for nm in names) and any(nm.startswith("l2[") for nm in names)
    nodes, weights = np.polynomial.legendre.leggauss(4)
    for _ in range(100):
        count = int(rng.integers(0, D.interval_samples - 1))
        tau_ = count * D.Ts
        t = rng.uniform(0.5, 5.0)
        q = D.desired.value(t) + rng.uniform(-1e-2, 1e-2, 2)
        dq = D.desired.derivative(t, 1) + rng.uniform(-1e-1, 1e-1, 2)
        theta = D.centre + rng.uniform(-0.3, 0.3, D.n_theta) * D.half_width
        tau, new, info = step(wide, ControllerState(theta, count, t - tau_), t, q, dq)
        qd, dqd, ddqd = (D.desired.derivative(t, i) for i in range(3))
        e, de = q - qd, dq - dqd
        s = de + D.lam * e
        dqr, ddqr = dqd - D.lam * e, ddqd - D.lam * de
        Y1 = D.model.regressor(q, dq, dqr, ddqr)
        Y2 = D.model.inertia_regressor(q, dq + dqr)
        Yf = np.concatenate([np.diag(dq), np.diag(np.sign(dq))], axis=1)  # [fv1, fv2, fc1, fc2] (friction_sign dq)
        regs = (Y1, Y2, Yf)

        ref = -D.Kv * s + torque_without_feedback(names, regs, theta, tau_) - info.robust
        np.testing.assert_allclose(tau, ref, rtol=1e-12, atol=1e-9 * np.max(np.abs(ref)))
        # the update: the gradient of the (linear) torque in theta, by unit vectors, integrated over the sample
        x = tau_ + 0.5 * D.Ts * (nodes + 1.0)
        grad = np.empty((2, D.n_theta))
        for c in range(D.n_theta):
            unit = np.zeros(D.n_theta)
            unit[c] = 1.0
            grad[:, c] = sum(w * torque_without_feedback(names, regs, unit, xi) for w, xi in zip(weights, x, strict=True)) * 0.5 * D.Ts
        expected = -D.gamma * (grad.T @ s)
        np.testing.assert_allclose(new.theta - theta, expected, rtol=1e-9, atol=1e-9 * np.max(np.abs(expected)))
