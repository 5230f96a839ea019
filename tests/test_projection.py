"""Tests for tvadapt.equations._projection: smooth projection (12)-(14) and the
discrete safeguard (metric projection onto {P <= 1})."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tvadapt.equations._projection import (
    clip_to_set,
    metric_projection,
    project_step,
    projection_function,
    projection_gradient,
    smooth_projection,
    validate_projection_parameters,
)

# Round-off tolerance for the Lyapunov-type inequalities: every quantity is
# a sum of a few float64 products, the multiplier search ends where the sign of
# sum v^q - r is within round-off ((q + 4) ulp of log s) and the final feasibility shrink changes the point by
# ~2^-52 relative, so 1e-12 times the problem's squared scale is ample.
REL = 1e-12

Q_VALUES = [2.0, 2.5, 3.0, 4.0, 8.0, 20.0]
seeds = st.integers(0, 2**32 - 1)
step_scales = st.sampled_from([1e-3, 1.0, 1e3, 1e6])


def wnorm2(x, gamma):
    """Squared Gamma^-1 norm."""
    return float(np.sum(x * x / gamma))


def random_group(rng, m=None):
    m = int(rng.integers(1, 6)) if m is None else m
    centre = rng.normal(size=m) * 10.0 ** rng.uniform(-2, 2)
    half_width = 10.0 ** rng.uniform(-2, 2, m)
    gamma = 10.0 ** rng.uniform(-3, 3, m)
    eps = float(rng.uniform(0.05, 0.95))
    q = float(rng.choice(Q_VALUES + [float(rng.uniform(2.0, 20.0))]))
    return gamma, centre, half_width, eps, q


def point_with_sum(rng, centre, half_width, q, target):
    """A point whose u = (x - rho)/sigma has sum |u|^q = target (up to round-off)."""
    u = rng.normal(size=centre.size)
    if not np.any(u):
        u[0] = 1.0
    umax = np.max(np.abs(u))
    s = np.sum((np.abs(u) / umax) ** q)
    u = u / umax * (target / s) ** (1.0 / q)
    return centre + half_width * u


def inside(rng, centre, half_width, eps, q, level):
    """Random point with P <= level (level in {0, 1}), margin 1e-9 for round-off."""
    r = (1.0 - eps) if level == 0 else (1.0 - eps / 2.0)
    return point_with_sum(rng, centre, half_width, q, r * rng.uniform(0.0, 1.0) * (1 - 1e-9))


def random_problem(seed, n_groups_max=3):
    rng = np.random.default_rng(seed)
    n_groups = int(rng.integers(1, n_groups_max + 1))
    sizes = rng.integers(1, 5, n_groups)
    parts = [random_group(rng, int(m)) for m in sizes]
    gamma = np.concatenate([p[0] for p in parts])
    centre = np.concatenate([p[1] for p in parts])
    half_width = np.concatenate([p[2] for p in parts])
    eps = np.array([p[3] for p in parts])
    q = np.array([p[4] for p in parts])
    group = np.repeat(np.arange(n_groups, dtype=np.int64), sizes)
    perm = rng.permutation(group.size)  # groups need not be contiguous
    return rng, gamma[perm], centre[perm], half_width[perm], eps, q, group[perm], n_groups


def group_points(rng, centre, half_width, eps, q, group, n_groups, level, boundary_prob=0.3):
    x = np.empty_like(centre)
    for g in range(n_groups):
        i = group == g
        if level == 1 and rng.uniform() < boundary_prob:  # on the boundary P ~ 1
            r = (1.0 - eps[g] / 2.0) * (1 - 1e-10)
            x[i] = point_with_sum(rng, centre[i], half_width[i], q[g], r)
        else:
            x[i] = inside(rng, centre[i], half_width[i], eps[g], q[g], level)
    return x


def P_groups(x, centre, half_width, eps, q, group, n_groups):
    return [projection_function(x[group == g], centre[group == g], half_width[group == g], eps[g], q[g])
            for g in range(n_groups)]


# ---------------------------------------------------------------- P and dP


def test_projection_function_values():
    c, s = np.zeros(2), np.ones(2)
    assert projection_function(np.zeros(2), c, s, 0.2, 2.0) == pytest.approx((2 / 0.2) * (0.2 - 1.0))
    # On {sum |u|^q = 1 - eps}: P = 0; on {sum |u|^q = 1 - eps/2}: P = 1.
    x0 = np.array([math.sqrt(0.8), 0.0])
    assert projection_function(x0, c, s, 0.2, 2.0) == pytest.approx(0.0, abs=1e-14)
    x1 = np.array([0.9 ** 0.25, 0.0]) * 2.0 + 1.0
    assert projection_function(x1, np.ones(2), 2 * s, 0.2, 4.0) == pytest.approx(1.0, abs=1e-13)


def test_gradient_vs_finite_difference():
    rng = np.random.default_rng(10)
    for _ in range(50):
        gamma, centre, half_width, eps, q = random_group(rng)
        x = inside(rng, centre, half_width, eps, q, 1)
        g = projection_gradient(x, centre, half_width, eps, q)
        out = np.empty_like(x)
        assert projection_gradient(x, centre, half_width, eps, q, out) is out
        np.testing.assert_array_equal(out, g)
        for j in range(x.size):
            h = 1e-6 * half_width[j]
            e = np.zeros_like(x)
            e[j] = h
            fd = (projection_function(x + e, centre, half_width, eps, q)
                  - projection_function(x - e, centre, half_width, eps, q)) / (2 * h)
            # Central difference: error ~ h^2 P''' + 1e-16 |P| / h; scaled by 1/sigma_j.
            assert g[j] == pytest.approx(fd, rel=1e-5, abs=1e-5 / (eps * half_width[j]))


def test_gradient_zero_only_at_centre():
    c, s = np.array([1.0, -2.0]), np.array([0.5, 3.0])
    np.testing.assert_array_equal(projection_gradient(c.copy(), c, s, 0.3, 4.0), [0.0, 0.0])
    y = np.array([1.0, -1.0])
    np.testing.assert_array_equal(smooth_projection(c.copy(), y, np.ones(2), c, s, 0.3, 4.0), y)


# ------------------------------------------------------- smooth projection


@settings(max_examples=300, deadline=None)
@given(seed=seeds, scale=step_scales)
def test_proj_identity_inside_inner_set(seed, scale):
    """(iv) Proj(theta, y) = y exactly where P(theta) <= 0."""
    rng = np.random.default_rng(seed)
    gamma, centre, half_width, eps, q = random_group(rng)
    th = inside(rng, centre, half_width, eps, q, 0)
    y = rng.normal(size=th.size) * scale
    assert projection_function(th, centre, half_width, eps, q) <= 0.0
    np.testing.assert_array_equal(smooth_projection(th, y, gamma, centre, half_width, eps, q), y)


@settings(max_examples=300, deadline=None)
@given(seed=seeds, scale=step_scales)
def test_proj_continuous_lyapunov(seed, scale):
    """(iii) tt^T Gamma^-1 Proj(theta, y) <= tt^T Gamma^-1 y for P(theta*) <= 0."""
    rng = np.random.default_rng(seed)
    gamma, centre, half_width, eps, q = random_group(rng)
    th_star = inside(rng, centre, half_width, eps, q, 0)
    th = group_points(rng, centre, half_width, np.array([eps]), np.array([q]),
                      np.zeros(centre.size, dtype=np.int64), 1, level=1, boundary_prob=0.5)
    y = rng.normal(size=th.size) * scale * np.sqrt(gamma)
    pr = smooth_projection(th, y, gamma, centre, half_width, eps, q)
    tt = th - th_star
    lhs = float(np.sum(tt * pr / gamma))
    rhs = float(np.sum(tt * y / gamma))
    tol = REL * math.sqrt(wnorm2(tt, gamma) * wnorm2(y, gamma))
    assert lhs <= rhs + tol
    # Proj never increases the outward rate dP.y and, when active, makes it
    # (1 - P) dP.y (P <= 1): the boundary {P = 1} is not crossed in continuous time.
    dP = projection_gradient(th, centre, half_width, eps, q)
    P = projection_function(th, centre, half_width, eps, q)
    if P > 0 and dP @ y > 0:
        assert dP @ pr == pytest.approx((1 - P) * (dP @ y), rel=1e-9, abs=1e-9 * abs(dP) @ abs(y))


def test_proj_removes_outward_component_on_boundary():
    c, s, g = np.zeros(2), np.ones(2), np.array([2.0, 0.5])
    eps, q = 0.2, 2.0
    th = np.array([math.sqrt(0.9), 0.0])  # P = 1
    y = np.array([3.0, 1.0])
    pr = smooth_projection(th, y, g, c, s, eps, q)
    np.testing.assert_allclose(pr, [0.0, 1.0], atol=1e-14)
    y_in = np.array([-3.0, 1.0])  # pointing inward: untouched
    np.testing.assert_array_equal(smooth_projection(th, y_in, g, c, s, eps, q), y_in)


# ---------------------------------------------------------- project_step


@settings(max_examples=300, deadline=None)
@given(seed=seeds, scale=step_scales)
def test_project_step_stays_in_set(seed, scale):
    """(i) From P(theta) <= 1, any step (up to 1e6 scale) keeps P <= 1 per group."""
    rng, gamma, centre, half_width, eps, q, group, n_groups = random_problem(seed)
    th = group_points(rng, centre, half_width, eps, q, group, n_groups, level=1)
    assert max(P_groups(th, centre, half_width, eps, q, group, n_groups)) <= 1.0
    step = rng.normal(size=th.size) * scale * np.sqrt(gamma) * half_width
    th0, step0 = th.copy(), step.copy()
    new = project_step(th, step, gamma, centre, half_width, eps, q, group, n_groups)
    assert np.all(np.isfinite(new))
    assert max(P_groups(new, centre, half_width, eps, q, group, n_groups)) <= 1.0
    np.testing.assert_array_equal(th, th0)  # inputs not modified
    np.testing.assert_array_equal(step, step0)


@settings(max_examples=300, deadline=None)
@given(seed=seeds, scale=step_scales)
def test_project_step_lyapunov(seed, scale):
    """(ii) |theta+ - theta*|^2 <= |theta + step - theta*|^2 (Gamma^-1 norm)."""
    rng, gamma, centre, half_width, eps, q, group, n_groups = random_problem(seed)
    th = group_points(rng, centre, half_width, eps, q, group, n_groups, level=1)
    th_star = group_points(rng, centre, half_width, eps, q, group, n_groups, level=0)
    step = rng.normal(size=th.size) * scale * np.sqrt(gamma) * half_width
    new = project_step(th, step, gamma, centre, half_width, eps, q, group, n_groups)
    for g in range(n_groups):  # the inequality holds group by group
        i = group == g
        lhs = wnorm2(new[i] - th_star[i], gamma[i])
        rhs = wnorm2(th[i] + step[i] - th_star[i], gamma[i])
        size = wnorm2(half_width[i], gamma[i])  # squared scale of the set
        assert lhs <= rhs + REL * (rhs + size)
        # Step (a) alone already satisfies it (module docstring).
        pr = smooth_projection(th[i], step[i], gamma[i], centre[i], half_width[i], eps[g], q[g])
        assert wnorm2(th[i] + pr - th_star[i], gamma[i]) <= rhs + REL * (rhs + size)


def test_project_step_small_step_inside_is_plain_step():
    rng, gamma, centre, half_width, eps, q, group, n_groups = random_problem(5)
    th = group_points(rng, centre, half_width, eps, q, group, n_groups, level=0)
    step = 1e-9 * half_width
    new = project_step(th, step, gamma, centre, half_width, eps, q, group, n_groups)
    np.testing.assert_array_equal(new, th + step)


@pytest.mark.parametrize("q", [2.0, 20.0, 50.0])
def test_project_step_huge_steps_large_q(q):
    """Large q and steps up to 1e12 times the width: no overflow, stays in set."""
    c, s, g = np.array([1.0, -1.0, 0.0]), np.array([1e-3, 1.0, 1e3]), np.array([1.0, 1e-3, 1e3])
    eps, qa = np.array([0.1]), np.array([q])
    grp = np.zeros(3, dtype=np.int64)
    th = c + s * np.array([0.5, -0.5, 0.3])
    for scale in [1e3, 1e6, 1e9, 1e12]:
        step = np.array([1.0, -2.0, 0.5]) * s * scale
        new = project_step(th, step, g, c, s, eps, qa, grp, 1)
        assert np.all(np.isfinite(new))
        P = projection_function(new, c, s, 0.1, q)
        assert P <= 1.0
        assert P >= 1.0 - 1e-6  # ends (numerically) on the boundary


# ------------------------------------------------------- metric projection


@settings(max_examples=200, deadline=None)
@given(seed=seeds, scale=st.sampled_from([1.0 + 1e-6, 1.01, 2.0, 1e3, 1e6]))
def test_metric_projection_optimality(seed, scale):
    """(v) Result is feasible, on the boundary, satisfies KKT and is no farther
    (Gamma^-1 norm) from z than random feasible points."""
    rng = np.random.default_rng(seed)
    gamma, centre, half_width, eps, q = random_group(rng)
    r = 1.0 - eps / 2.0
    z = centre + (point_with_sum(rng, centre, half_width, q, r) - centre) * scale
    x = metric_projection(z, gamma, centre, half_width, eps, q)
    P = projection_function(x, centre, half_width, eps, q)
    assert P <= 1.0
    assert P >= 1.0 - 1e-8
    # KKT: Gamma^-1 (z - x) = mu dP(x) with mu >= 0, i.e. the ratios
    # d_j / dP_j agree.  d_j = (z_j - x_j)/gamma_j carries rounding of order
    # 1e-16 (|x_j| + |z_j| + sigma_j)/gamma_j (cancellation when z is close to
    # the set), and dP_j, recomputed from x_j - rho_j, relative rounding
    # (q-1) 1e-16 (|x_j| + |rho_j|)/|x_j - rho_j|.  The ratio is checked (to
    # 1e-5 relative) only on components where both are below ~1e-6 relative.
    d = (z - x) / gamma
    grad = projection_gradient(x, centre, half_width, eps, q)
    noise = 1e-13 * (np.abs(x) + np.abs(z) + half_width) / gamma
    ok = (np.abs(d) > 1e6 * noise) & (np.abs(x - centre) > 1e-9 * (np.abs(x) + np.abs(centre)))
    if np.any(ok):
        ratio = d[ok] / grad[ok]
        assert np.all(ratio > 0)
        assert np.max(ratio) - np.min(ratio) <= 1e-5 * np.max(ratio)
    best = wnorm2(z - x, gamma)
    for _ in range(200):
        y = inside(rng, centre, half_width, eps, q, 1)
        if rng.uniform() < 0.5:  # also boundary points near x
            y = x + (y - x) * rng.uniform(0.0, 0.05)
        if projection_function(y, centre, half_width, eps, q) <= 1.0:
            assert best <= wnorm2(z - y, gamma) * (1 + REL) + REL * wnorm2(half_width, gamma)


def _kkt_by_bisection(w, a, q, r):
    """The metric projection's u by plain bisection (the reference): each radius of v + lam v^(q-1) = |w| on
    [0, |w|] (100 halvings: to 2^-100 |w|), the multiplier mu on a doubled bracket from [0, 1] (120 halvings: to
    2^-120, below the last bit of any mu above 1e-18)."""
    b = np.abs(w)

    def radii(mu):
        lam, lo, hi = mu * q / (2.0 * a), np.zeros_like(b), b.copy()
        for _ in range(100):
            mid = 0.5 * (lo + hi)
            out = mid + lam * mid ** (q - 1.0) - b > 0.0
            hi, lo = np.where(out, mid, hi), np.where(out, lo, mid)
        return hi

    lo, hi = 0.0, 1.0
    while np.sum(radii(hi) ** q) > r:
        lo, hi = hi, 2.0 * hi
    for _ in range(120):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if np.sum(radii(mid) ** q) > r else (lo, mid)
    return np.sign(w) * radii(hi)


@pytest.mark.parametrize("spread", [1e-6, 1.0, 4.0])
def test_metric_projection_of_a_large_group_against_bisection(spread):
    """44 estimates as the Panda's arm group meets them (panda-pick-place): some inside their set, some up to 10^4
    half-widths outside (spread 4: |u| from 10^-4 to 10^4), or the whole point 1e-6 outside (spread 1e-6), with
    gains and widths over six decades. The result is the bisection's to 1e-9 of the displacement: the search stops
    where the sign of sum v^q - r is round-off, (q + 4) ulp of log s; over the slope d log s / d log mu (0.2-0.4
    here, ~1e-6 at 1e-6 outside) that moves mu, and the displacement, by ~1e-14 (1e-9 at 1e-6 outside) relative,
    plus the last bits of x itself."""
    rng = np.random.default_rng(13)
    m, q, eps = 44, 8.0, 0.1
    half_width, gamma = 10.0 ** rng.uniform(-3.5, 1, m), 10.0 ** rng.uniform(-1, 4, m)
    centre = rng.normal(size=m) * half_width
    r = 1.0 - eps / 2.0
    if spread < 1.0:
        z = centre + (point_with_sum(rng, centre, half_width, q, r) - centre) * (1.0 + spread)
    else:
        z = centre + half_width * rng.choice([-1.0, 1.0], m) * 10.0 ** rng.uniform(-spread, spread, m)
    x = metric_projection(z, gamma, centre, half_width, eps, q)
    assert projection_function(x, centre, half_width, eps, q) <= 1.0
    ref = centre + half_width * _kkt_by_bisection((z - centre) / half_width, half_width**2 / gamma, q, r)
    # plus 4 ulp of each component's rho and sigma u: the rounding of their sum, in both, and the final shrink
    assert np.all(np.abs(x - ref) <= 1e-9 * np.max(np.abs(z - ref))
                  + 4.0 * np.spacing(np.abs(centre) + np.abs(ref - centre)))


def test_metric_projection_q2_isotropic_is_radial():
    # q = 2, equal widths and gains: the set is a ball; projection is radial.
    c, s, g = np.array([0.5, -1.0, 2.0]), np.full(3, 2.0), np.full(3, 0.7)
    eps = 0.4
    z = c + np.array([3.0, -4.0, 12.0])
    x = metric_projection(z, g, c, s, eps, 2.0)
    expect = c + (z - c) * (2.0 * math.sqrt(1 - eps / 2)) / 13.0
    np.testing.assert_allclose(x, expect, rtol=1e-12)
    assert projection_function(x, c, s, eps, 2.0) <= 1.0


def test_metric_projection_inside_is_identity():
    c, s, g = np.zeros(2), np.ones(2), np.ones(2)
    z = np.array([0.3, -0.2])
    x = metric_projection(z, g, c, s, 0.5, 4.0)
    np.testing.assert_array_equal(x, z)
    assert x is not z


def test_clip_to_set_groups():
    rng, gamma, centre, half_width, eps, q, group, n_groups = random_problem(7)
    th = group_points(rng, centre, half_width, eps, q, group, n_groups, level=1)
    far = th.copy()
    i0 = group == 0
    far[i0] = centre[i0] + 50.0 * half_width[i0]  # only group 0 leaves the set
    out = clip_to_set(far, gamma, centre, half_width, eps, q, group, n_groups)
    assert max(P_groups(out, centre, half_width, eps, q, group, n_groups)) <= 1.0
    np.testing.assert_array_equal(out[~i0], th[~i0])
    np.testing.assert_array_equal(
        out[i0], metric_projection(far[i0], gamma[i0], centre[i0], half_width[i0], eps[0], q[0]))
    np.testing.assert_array_equal(clip_to_set(th, gamma, centre, half_width, eps, q, group, n_groups), th)


# ------------------------------------------------------------- validation


def _args(**kw):
    a = dict(gamma=[1.0, 1.0], centre=[0.0, 0.0], half_width=[1.0, 1.0],
             eps=[0.1], q=[2.0], group=np.array([0, 0]), n_groups=1)
    a.update(kw)
    return a


def test_validate_ok_converts():
    g, c, s, e, q, grp, n = validate_projection_parameters(**_args(group=[0, 1], eps=[0.1, 0.2], q=[2, 4], n_groups=2))
    assert g.dtype == np.float64 and grp.dtype == np.int64 and n == 2
    np.testing.assert_array_equal(q, [2.0, 4.0])


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(n_groups=0), r"n_groups must be an integer >= 1, got 0"),
        (dict(gamma=[1.0, 0.0]), r"gamma must be > 0"),
        (dict(half_width=[1.0, -1.0]), r"half_width must be > 0"),
        (dict(centre=[0.0]), r"equal lengths"),
        (dict(centre=[0.0, np.nan]), r"centre must be a 1-D array of finite numbers"),
        (dict(group=np.array([0, 1])), r"group ids must be in 0..0"),
        (dict(group=np.array([0.0, 0.0])), r"group must be an integer array of length 2"),
        (dict(eps=[1.0]), r"eps must be 1 value\(s\) with 0 < eps < 1"),
        (dict(q=[1.5]), r"q must be 1 finite value\(s\) >= 2"),
    ],
)
def test_validate_errors(kw, match):
    with pytest.raises(ValueError, match=match):
        validate_projection_parameters(**_args(**kw))


def test_multiplier_search_evaluations(monkeypatch):
    """The multiplier's Newton search (projection._kkt_radii) needs few evaluations of sum v(mu)^q.

    On these 396 projections: 1,618 evaluations (4.1 each, at most 7); the regula falsi it replaced took 3,762
    (9.5, at most 35), bisection to the same relative bracket width about 50 each. A mean over 8 would mean its
    start or its steps had degraded. The points are the KKT test's kind: groups of 2-6, q in {2, 3.5, 4, 8, 16},
    far and near the set."""
    import tvadapt.equations._projection as P
    calls = [0]
    inner = P._sum_at

    def counted(*args):
        calls[0] += 1
        return inner(*args)

    monkeypatch.setattr(P, "_sum_at", counted)
    rng = np.random.default_rng(1)
    n = 0
    for _ in range(400):
        m = int(rng.integers(2, 7))
        q = float(rng.choice([2.0, 3.5, 4.0, 8.0, 16.0]))
        z = rng.normal(size=m) * rng.uniform(0.5, 30.0)
        g, c, s = np.exp(rng.normal(size=m) * 3), rng.normal(size=m), np.exp(rng.normal(size=m))
        eps = float(rng.uniform(0.01, 0.9))
        before = calls[0]
        x = P.metric_projection(z, g, c, s, eps, q)
        if calls[0] > before:
            n += 1
            assert projection_function(x, c, s, eps, q) <= 1.0
    assert n > 300
    assert calls[0] / n <= 8.0


def test_metric_projection_of_an_overflowing_scaled_distance_ends():
    """A point whose scaled distance (z - c) / sigma overflows (here sigma = 1e-300) made the multiplier's
    bracket search double mu forever (found by `tvadapt design paper-single-link --set loop.delay=2`, where the
    compiled loop never returned): it now ends, on the set's centre, a point of the set."""
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        z = metric_projection(np.array([1e10, 1.0]), np.array([1.0, 1.0]), np.array([0.0, 0.0]), np.array([1e-300, 1.0]),
                              0.1, 8.0)
    np.testing.assert_array_equal(z, [0.0, 0.0])
