"""Smooth parameter projection (Pomet-Praly), eqs. (12)-(14), and its
discrete-time safeguard.

For one group of estimates ``theta`` (length m) with centre ``rho``,
half-widths ``sigma > 0``, ``0 < eps < 1`` and ``q >= 2``, with
``u = (theta - rho) / sigma``:

    P(theta) = (2/eps) [ sum_j |u_j|^q - 1 + eps ]                       (13)

``{P <= 0}`` is the inner set, ``{P <= 1} = {sum_j |u_j|^q <= 1 - eps/2}``
the set the estimates never leave.  ``P`` is convex (a sum of convex
``|u_j|^q``, q >= 2).  With ``y = Gamma * (raw gradient)``, Gamma diagonal
positive (the vector ``gamma``), the Gamma-weighted projection (14) is

    Proj(theta, y) = y                                  if P <= 0 or dP.y <= 0
                   = y - P (dP.y) Gamma dP^T / (dP Gamma dP^T)    otherwise (14)

(``dP`` = gradient of P as a row).  The factor ``P`` is capped at 1, which
changes nothing on the domain ``P <= 1`` of (14) and keeps the law finite
for any argument.

Why (a) never increases the Lyapunov term ``V = tt^T Gamma^-1 tt``
(``tt = theta - theta*``) relative to the unprojected step, when
``P(theta*) <= 0`` and ``P(theta) <= 1``: where Proj differs from y,
``Proj = y - a Gamma dP^T`` with ``a = P (dP.y) / (dP Gamma dP^T) >= 0``, so in
the Gamma^-1 norm

    |tt + Proj|^2 - |tt + y|^2 = -2 a dP.tt + a^2 dP Gamma dP^T - 2 a dP.y
                               = -2 a dP.tt - a (dP.y) (2 - P).

By convexity ``dP(theta).(theta - theta*) >= P(theta) - P(theta*) >= 0``
(P(theta) > 0 >= P(theta*) on the active branch), and ``a (dP.y) >= 0``,
``2 - P >= 1``: both terms are <= 0.  Dropping the quadratic terms gives the
continuous-time statement ``tt^T Gamma^-1 Proj <= tt^T Gamma^-1 y``.

The discrete (Euler) step ``theta + Proj(theta, step)`` may still leave
``{P <= 1}``.  Step (b) then replaces it by its metric projection in the
Gamma^-1 norm onto that closed convex set.  The projection onto a closed
convex set is non-expansive: for any point ``theta*`` of the set,
``|Pi(z) - theta*| <= |z - theta*|`` (from the variational inequality
``(z - Pi(z))^T Gamma^-1 (theta* - Pi(z)) <= 0``).  So (b) does not increase
V either, and (a)+(b) together give ``V(theta+) <= V(theta + step)``.

Metric projection: in u-coordinates the problem is
``min sum_j a_j (u_j - w_j)^2  s.t.  sum_j |u_j|^q <= r``, with
``a_j = sigma_j^2 / gamma_j``, ``w = (z - rho)/sigma``, ``r = 1 - eps/2``.
KKT: ``u_j = sign(w_j) v_j`` where ``v_j`` solves the monotone scalar
equation ``v + lam_j v^(q-1) = |w_j|``, ``lam_j = mu q / (2 a_j)``; the
multiplier ``mu >= 0`` makes ``sum_j v_j^q = r``.  The scalar equations are
solved by Newton from the right (convex; warm-started from the radii at a
smaller multiplier), ``mu`` by safeguarded Newton on ``log s`` against
``log mu`` from a close start (:func:`_kkt_radii`); radii on the feasible
side of the multiplier are returned and then checked with
:func:`projection_function` itself, so the result has ``P <= 1`` exactly
as computed.

All functions are plain loops over float64 arrays (int64 group ids) so that
``numba.njit`` can compile them unchanged.  Working with ``u`` (and ratios
``|u_j| / max|u|``) avoids overflow for large q.
"""

import math

import numpy as np

from ._views import row_view, rows_view, vector_view

__all__ = [
    "projection_function",
    "projection_gradient",
    "smooth_projection",
    "metric_projection",
    "project_step",
    "project_step_into",
    "clip_to_set",
    "clip_to_set_into",
    "validate_projection_parameters",
]

_NEWTON_ITERS = 60
_MU_ITERS = 200
_SHRINK_ITERS = 64


def qpower(x, q):
    """``x ** q`` for ``x >= 0``: by repeated squaring when ``q`` is a whole number in 1..64, else ``pow``.

    The exponents of (13) are whole numbers in practice (q = 8 in the paper's scenarios), and a
    ``pow`` costs as much as the rest of the projection of a one-component group: the squarings
    (three for q = 8) are the same IEEE multiplications compiled or run by Python, so the two paths
    stay bitwise equal, and differ from ``pow`` by a few ulp. For ``x >= 1`` no intermediate exceeds
    the result, so they overflow only where the power itself does.
    """
    if 1.0 <= q <= 64.0 and q == math.floor(q):
        k = int(q)
        r = 1.0
        b = x
        while True:
            if k & 1:
                r *= b
            k >>= 1
            if k == 0:
                return r
            b *= b
    return x**q


def projection_function(theta, centre, half_width, eps, q):
    """P(theta) of eq. (13) for one group.

    Evaluated as ``umax^q sum (|u_j|/umax)^q``; returns ``inf`` (without an
    overflow) when ``umax^q`` exceeds the float64 range; the ``log`` of that
    guard is taken only when ``umax > 1`` (below, ``umax^q < 1``), so an
    estimate inside its set costs no transcendental function when q is a
    whole number (``qpower``).
    """
    m = theta.shape[0]
    umax = 0.0
    for j in range(m):
        umax = max(umax, abs((theta[j] - centre[j]) / half_width[j]))
    if umax == 0.0:
        return (2.0 / eps) * (eps - 1.0)
    if umax > 1.0 and q * math.log(umax) > 700.0:
        return math.inf
    if m == 1:  # the sum below is qpower(umax / umax, q) = 1.0 exactly: the same value without its division and power
        return (2.0 / eps) * (qpower(umax, q) * 1.0 - 1.0 + eps)
    s = 0.0
    for j in range(m):
        s += qpower(abs((theta[j] - centre[j]) / half_width[j]) / umax, q)
    return (2.0 / eps) * (qpower(umax, q) * s - 1.0 + eps)


def projection_gradient(theta, centre, half_width, eps, q, out=None):
    """Gradient of (13): ``dP/dtheta_j = (2/eps) q |u_j|^(q-1) sign(u_j) / sigma_j``."""
    m = theta.shape[0]
    if out is None:
        out = np.empty(m)
    for j in range(m):
        u = (theta[j] - centre[j]) / half_width[j]
        out[j] = (2.0 / eps) * q * math.copysign(abs(u) ** (q - 1.0), u) / half_width[j]
    return out


def smooth_projection(theta, y, gamma, centre, half_width, eps, q):
    """Gamma-weighted smooth projection Proj(theta, y), eq. (14) (corrected).

    ``y`` is the unprojected update (Gamma times the raw gradient).  Returns
    ``y`` if ``P(theta) <= 0`` or ``dP.y <= 0``, else
    ``y - min(P, 1) (dP.y) Gamma dP^T / (dP Gamma dP^T)``.  The direction is
    computed from ``|u_j|^(q-1)`` scaled by ``max|u|`` (the formula is
    invariant to scaling of dP), so no overflow occurs.
    """
    m = theta.shape[0]
    return smooth_projection_into(theta, y, gamma, centre, half_width, eps, q, np.empty(m), np.empty(m))


def smooth_projection_into(theta, y, gamma, centre, half_width, eps, q, out, work):
    """:func:`smooth_projection` into ``out`` (length m), with ``work`` (length m) as work space."""
    m = theta.shape[0]
    for j in range(m):
        out[j] = y[j]
    P = projection_function(theta, centre, half_width, eps, q)
    if not P > 0.0:
        return out
    g = work  # dP up to a positive factor
    u0 = (theta[0] - centre[0]) / half_width[0]
    if m == 1 and math.isfinite(u0):  # |u| / umax = 1.0 exactly (P > 0: u != 0) and qpower(1.0, q - 1) = 1.0: the same
        g[0] = math.copysign(1.0, u0) / half_width[0]  # g without the division and the power
    else:
        umax = 0.0
        for j in range(m):
            umax = max(umax, abs((theta[j] - centre[j]) / half_width[j]))
        for j in range(m):
            u = (theta[j] - centre[j]) / half_width[j]
            g[j] = math.copysign(qpower(abs(u) / umax, q - 1.0), u) / half_width[j]
    gy = 0.0
    gGg = 0.0
    for j in range(m):
        gy += g[j] * y[j]
        gGg += g[j] * gamma[j] * g[j]
    if not (gy > 0.0 and gGg > 0.0):
        return out
    a = min(P, 1.0) * gy / gGg
    for j in range(m):
        out[j] = y[j] - a * gamma[j] * g[j]
    return out


def _solve_scalar(b, lam, q, upper, ntol):
    """Root ``v`` in ``[0, upper]`` of ``h(v) = v + lam v^(q-1) - b = 0`` (``b >= 0``, ``lam >= 0``, q >= 2), where
    ``upper`` has ``h(upper) >= 0``: ``b`` itself, or the root at a smaller ``lam`` (the radius at a smaller multiplier,
    as the multiplier search passes it: each radius shrinks as ``lam`` grows).

    h is increasing and convex, so Newton from a point with ``h >= 0`` decreases monotonically to the root. It starts
    from ``upper`` unless the power term there exceeds ``2 b`` (a far start, where Newton would shrink by only a
    factor (q-2)/(q-1) per step), then from ``(b/lam)^(1/(q-1))``, where ``lam v^(q-1) = b`` (so ``h >= 0``), within
    ``2^(1/(q-1))`` of ``upper``'s value of that bound: one ``pow``, where the bracket of the earlier algorithm took
    three logarithms and two exponentials at every call. The error after a Newton step ``dv`` is at most
    ``(q-2)/2 (dv/v)^2 v`` (h''/2h' <= (q-2)/2v), so a step ``|dv| <= ntol v`` with ``ntol = sqrt(2^-53 / (q-1))``
    ends the iteration with the root to within the last bit. Iterates that leave the bracket ``[lo, hi]`` (round-off
    near the root) are replaced by bisection.
    """
    if b <= 0.0:
        return 0.0
    if lam <= 0.0:
        return b
    hi = min(upper, b)
    if hi > 1.0:  # (the power could overflow: compared by logarithms, the first trials' far components only)
        if math.log(lam) + (q - 1.0) * math.log(hi) > math.log(2.0 * b):
            hi = min(hi, math.exp((math.log(b) - math.log(lam)) / (q - 1.0)))
    elif lam * qpower(hi, q - 1.0) > 2.0 * b:  # (then b / lam < 1/2)
        hi = min(hi, (b / lam) ** (1.0 / (q - 1.0)))
    lo = 0.0
    v = hi
    for _ in range(_NEWTON_ITERS):
        p = qpower(v, q - 2.0)
        g = v + lam * (p * v) - b
        if g == 0.0:
            return v
        if g > 0.0:
            hi = v
        else:
            lo = v
        vn = v - g / (1.0 + lam * (q - 1.0) * p)
        if abs(vn - v) <= ntol * v:  # a Newton step this short: the root to the last bit (a bisection's may not be)
            return vn
        if not (lo < vn < hi):
            vn = 0.5 * (lo + hi)
        if hi - lo <= 1e-16 * hi:
            return vn
        v = vn
    return v


def _sum_at(mu, w, a, q, upper, v, ntol):
    """Fill ``v`` with the KKT radii for multiplier ``mu`` (each Newton solve started from ``upper``, the radii at a
    smaller multiplier); return ``s = sum v^q`` and ``-mu ds/dmu`` (>= 0, for the Newton step on the multiplier).
    Differentiating the scalar equation, ``dv_j/dmu = -(q/2a_j) v_j^(q-1) / (1 + lam_j (q-1) v_j^(q-2))``, and with
    ``lam_j v_j^(q-1) = b_j - v_j`` (the equation itself) ``-mu dv_j^q/dmu = q v_j^q (b_j - v_j) / (v_j + (q-1)(b_j - v_j))``:
    no power beyond ``v^q`` (nothing overflows that ``s`` does not)."""
    s = 0.0
    ms = 0.0
    for j in range(w.shape[0]):
        b = abs(w[j])
        vj = _solve_scalar(b, mu * q / (2.0 * a[j]), q, upper[j], ntol)
        v[j] = vj
        vq = qpower(vj, q)
        s += vq
        d = b - vj
        if d > 0.0:
            ms += q * vq * d / (vj + (q - 1.0) * d)
    return s, ms


def _feasible_multiplier(w, a, q, r, B, K):
    """A multiplier at which the KKT radii are feasible (``sum v^q <= r``), close above the root when the point is
    far outside; ``B`` and ``K`` (length m) are work space.

    Each radius is at most ``min(|w_j|, (|w_j|/lam_j)^(1/(q-1)))`` (``h >= 0`` at both, :func:`_solve_scalar`), so
    ``s(mu) <= sum_j min(|w_j|^q, K_j mu^(-p'))`` with ``K_j = (2 a_j |w_j| / q)^p'``, ``p' = q/(q-1)``, and the
    multiplier where that bound equals ``r`` is feasible. With ``N = ((2/q) big / mu)^p'`` (``big = max a_j|w_j|``)
    the bound is ``f(N) = sum_j min(B_j, k_j N)``, ``k_j = (a_j |w_j| / big)^p' <= 1``, ``B_j = min(|w_j|, 1)^q``
    (capping ``B_j`` at 1 > r changes no root: at the root every term is at most r): piecewise linear, concave and
    increasing, so Newton from ``N0 = r / sum k_j`` (where ``f <= r``) climbs to its leftmost root in at most m+1
    steps, staying below it (the feasible side). With every ``k_j`` unsaturated this is the explicit bound
    ``(2/q) big (sum k_j / r)^(1/p')`` of the earlier algorithm, which is up to 10^8 times the root on the Panda's
    estimates far outside their set (tools' captures of panda-pick-place); this one is within a few times."""
    m = w.shape[0]
    pc = q / (q - 1.0)
    big = 0.0
    for j in range(m):
        big = max(big, a[j] * abs(w[j]))
    acc = 0.0
    for j in range(m):
        K[j] = (a[j] * abs(w[j]) / big) ** pc
        B[j] = qpower(min(abs(w[j]), 1.0), q)
        acc += K[j]
    N = r / acc
    for _ in range(m + 1):
        f = -r
        slope = 0.0
        for j in range(m):
            x = K[j] * N
            if x >= B[j]:
                f += B[j]
            else:
                f += x
                slope += K[j]
        if not (f < 0.0 and slope > 0.0):
            break
        Nn = N - f / slope
        if not Nn > N:
            break
        N = Nn
    return (2.0 / q) * big * N ** (-1.0 / pc)


def _kkt_radii(w, a, q, r, v, v_hi, v_lo):
    """The KKT radii ``v_hi`` of the metric projection (module docstring): the multiplier mu at the root of
    ``s(mu) = sum v(mu)^q = r``, returning radii on its feasible side (``sum v_hi^q <= r``); ``v`` and ``v_lo``
    (the radii at the largest infeasible multiplier tried) are work space.

    ``s`` is continuous and decreasing (each radius shrinks as mu grows) and ``s(0) > r`` (the point is outside).
    The search is Newton's method on ``F = log s - log r`` against ``log mu``, where each far component's
    ``v_j^q ~ mu^(-q/(q-1))`` is a straight line (``dF/dlog mu = mu s'/s``, :func:`_sum_at`), safeguarded by the
    bracket ``[mu_lo, mu_hi]`` of the trials so far (a step leaving it is replaced by the bracket's geometric
    mean, or, before a feasible trial, by :func:`_feasible_multiplier`). It starts, for a point near the set
    (``s(0) < 2r``), from the Newton step at ``mu = 0`` (``F'(0)`` in closed form) lengthened by 0.1 %, else from
    :func:`_feasible_multiplier`. It ends at a feasible trial with ``F >= -delta``, ``delta = (q + 4) 2^-52``
    the round-off in evaluating F (q ulp in each ``v^q`` from its radius's last bit, a few for the sum and the
    logarithm; closer to the root than that, the sign of ``s - r`` is mostly noise), aiming each
    step at ``F = -delta/2`` so that the last lands there rather than just outside; or where the bracket's
    relative width is 1e-15. Every radius is solved by Newton from the radius at ``mu_lo``
    (:func:`_solve_scalar`), no transcendental function in the usual case.

    Evaluations of ``s`` per projection (tests/test_projection.py counts them): about 5 on the Panda's estimates
    (panda-pick-place, up to 10^4 half-widths outside), 3 at 1e-6 outside; the regula falsi of the earlier
    algorithm took 15 on the former, bisection about 50."""
    m = w.shape[0]
    ntol = math.sqrt(2.0**-53 / (q - 1.0))
    delta = (q + 4.0) * 2.0**-52
    Lr = math.log(r)
    umax = 0.0
    for j in range(m):
        umax = max(umax, abs(w[j]))
        v_lo[j] = abs(w[j])  # the radii at mu = 0: upper ends for every Newton solve below
    if not umax < math.inf:  # an overflowed scaled distance: no nearest point to scale (the caller returns the centre)
        for j in range(m):
            v_hi[j] = math.inf
        return
    mu_lo = 0.0
    mu_hi = math.inf
    mu = -1.0
    if umax <= 2.0 and q <= 64.0:
        s0 = 0.0
        d0 = 0.0
        for j in range(m):
            b = abs(w[j])
            p1 = qpower(b, q - 1.0)
            s0 += p1 * b
            d0 += (q * q / (2.0 * a[j])) * p1 * p1  # -s'(0)
        if s0 < 2.0 * r and d0 > 0.0:
            mu = (math.log(s0) - Lr) * s0 / d0 * (1.0 + 1e-3)  # Newton on F from mu = 0, lengthened
    if not (0.0 < mu < math.inf):
        mu = _feasible_multiplier(w, a, q, r, v, v_hi)
    mu_f = -1.0  # _feasible_multiplier's value, once computed for a fallback
    for _ in range(_MU_ITERS):
        s, ms = _sum_at(mu, w, a, q, v_lo, v, ntol)
        F = math.log(s) - Lr if s > 0.0 else -math.inf
        if s > r:
            mu_lo = mu
            for j in range(m):
                v_lo[j] = v[j]
        else:
            mu_hi = mu
            for j in range(m):
                v_hi[j] = v[j]
            if F >= -delta:
                return
        if mu_hi < math.inf and mu_hi - mu_lo <= 1e-15 * mu_hi:
            return
        dF = -ms / s if s > 0.0 else 0.0
        x = -(F + 0.5 * delta) / dF if dF < 0.0 else 0.0
        mun = mu * math.exp(max(-50.0, min(50.0, x))) if x == x else mu
        if not (mu_lo < mun < mu_hi):
            if mu_hi == math.inf:
                if mu_f < 0.0:
                    mu_f = _feasible_multiplier(w, a, q, r, v, v_hi)
                mun = max(mu_f, 2.0 * mu_lo)
                if not mun < math.inf:
                    break
            elif mu_lo > 0.0:
                mun = math.sqrt(mu_lo) * math.sqrt(mu_hi)
                if not (mu_lo < mun < mu_hi):
                    mun = 0.5 * (mu_lo + mu_hi)
                    if not (mu_lo < mun < mu_hi):
                        return
            else:
                mun = 0.1 * mu_hi
        mu = mun
    if mu_hi == math.inf:  # no feasible multiplier within float64 (an overflowed radius): the caller returns the centre
        for j in range(m):
            v_hi[j] = math.inf


def metric_projection(z, gamma, centre, half_width, eps, q):
    """Gamma^-1-weighted projection of ``z`` onto ``{P <= 1}`` for one group.

    ``argmin_x sum_j (x_j - z_j)^2 / gamma_j  s.t.  P(x) <= 1``.  Returns a
    copy of ``z`` if it already satisfies ``P(z) <= 1``; otherwise a point
    with ``P <= 1`` exactly (as evaluated by :func:`projection_function`).
    See the module docstring for the algorithm.
    """
    m = z.shape[0]
    return metric_projection_into(z, gamma, centre, half_width, eps, q, np.empty(m), np.empty((4, m)))


def metric_projection_into(z, gamma, centre, half_width, eps, q, out, W):
    """:func:`metric_projection` into ``out`` (length m, not ``z``), with ``W`` (4, >= m) as work space."""
    m = z.shape[0]
    if projection_function(z, centre, half_width, eps, q) <= 1.0:
        for j in range(m):
            out[j] = z[j]
        return out
    _metric_projection_outside(z, gamma, centre, half_width, eps, q, out, W)
    return out  # (an argument: what a function compiled without numba's runtime may return)


def _metric_projection_outside(z, gamma, centre, half_width, eps, q, out, W):
    """:func:`metric_projection_into` of a point outside the set (the rare path: a separate function, so that
    the compiled kernel inlines only the test above)."""
    m = z.shape[0]
    for j in range(m):
        if not math.isfinite(z[j]):  # an overflowed step: no projection exists (the bisection below would not end);
            for i in range(m):        # returned as is, so that the loop reports the divergence
                out[i] = z[i]
            return out
    r = 1.0 - 0.5 * eps
    w = W[0, :m]
    a = W[1, :m]
    for j in range(m):
        w[j] = (z[j] - centre[j]) / half_width[j]
        a[j] = half_width[j] * half_width[j] / gamma[j]
    v_hi = W[3, :m]
    if m == 1:
        # one component: {P <= 1} is the interval |u| <= r^(1/q) and P(z) > 1 puts z outside it, so the
        # KKT radius below is its end, v = r^(1/q), in closed form (the bisection would converge to it)
        v_hi[0] = r ** (1.0 / q)
    else:
        _kkt_radii(w, a, q, r, W[2, :m], v_hi, out)  # out: work space until the result is written
    for j in range(m):
        if not math.isfinite(v_hi[j]):  # an overflowed radius (see _kkt_radii): no nearest point to scale; the centre
            for i in range(m):
                out[i] = centre[i]
            return out
    # Feasible end of the bracket; shrink toward the centre until P <= 1 holds
    # as evaluated (round-off in rho + sigma u).  The centre itself has P < 0.
    scale = 1.0
    for k in range(_SHRINK_ITERS):
        for j in range(m):
            out[j] = centre[j] + half_width[j] * math.copysign(scale * v_hi[j], w[j])
        if projection_function(out, centre, half_width, eps, q) <= 1.0:
            return out
        scale *= 1.0 - 2.0 ** (k - 52)
    for j in range(m):
        out[j] = centre[j]
    return out


def project_step(theta, step, gamma, centre, half_width, eps, q, group, n_groups):
    """One projected estimator step, group by group.

    ``theta, step, gamma, centre, half_width``: length-N float64 vectors
    (``step`` = Gamma times the raw gradient integrated over the sample);
    ``group``: int64 group id per component in ``0..n_groups-1``; ``eps``,
    ``q``: float64 arrays of length ``n_groups``.  For each group:
    (a) ``theta+ = theta + Proj(theta, step)`` (14); (b) if ``P(theta+) > 1``,
    ``theta+`` is replaced by its Gamma^-1 metric projection onto
    ``{P <= 1}``.  Requires ``P(theta) <= 1`` per group for the Lyapunov
    property; the result always has ``P <= 1`` per group.
    """
    N = theta.shape[0]
    return project_step_into(theta, step, gamma, centre, half_width, eps, q, group, n_groups, np.empty(N), np.empty((PROJECT_WORK_ROWS, N)))


# rows of the work space of project_step_into: the group's theta, step, gamma, centre, half-width,
# Proj, theta + Proj, the projected group, then the four of metric_projection_into
PROJECT_WORK_ROWS = 12


def project_step_into(theta, step, gamma, centre, half_width, eps, q, group, n_groups, out, W):
    """:func:`project_step` into ``out`` (length N, not ``theta``) with ``W`` (PROJECT_WORK_ROWS, N)
    as work space: no allocation (the compiled real-time step calls it with preallocated arrays).

    Groups stored contiguously in ``group`` order (as tvadapt's designs lay them out) are
    projected on views of the arrays; any other layout is gathered into rows of ``W`` first.
    The arithmetic is the same either way."""
    N = theta.shape[0]
    for j in range(N):
        out[j] = theta[j]
    if _contiguous(group):
        a = 0
        for g in range(n_groups):
            b = a
            while b < N and group[b] == g:
                b += 1
            m = b - a
            if m == 0:
                continue
            d, z, work = row_view(W, 5, m), row_view(W, 6, m), row_view(W, 7, m)
            th, ga, ce, hw = vector_view(theta, a, m), vector_view(gamma, a, m), vector_view(centre, a, m), vector_view(half_width, a, m)
            smooth_projection_into(th, vector_view(step, a, m), ga, ce, hw, eps[g], q[g], d, work)
            for i in range(m):
                z[i] = th[i] + d[i]
            metric_projection_into(z, ga, ce, hw, eps[g], q[g], vector_view(out, a, m), rows_view(W, 8, 4))
            a = b
        return out
    _project_step_gathered(theta, step, gamma, centre, half_width, eps, q, group, n_groups, out, W)
    return out  # (an argument: what a function compiled without numba's runtime may return)


def _project_step_gathered(theta, step, gamma, centre, half_width, eps, q, group, n_groups, out, W):
    """:func:`project_step_into` for groups not stored contiguously: each gathered into rows of ``W``."""
    for g in range(n_groups):
        m = _group_size(group, g)
        if m == 0:
            continue
        th, st, ga, ce, hw = W[0, :m], W[1, :m], W[2, :m], W[3, :m], W[4, :m]
        d, z, new = W[5, :m], W[6, :m], W[7, :m]
        _gather(group, g, theta, th)
        _gather(group, g, step, st)
        _gather(group, g, gamma, ga)
        _gather(group, g, centre, ce)
        _gather(group, g, half_width, hw)
        smooth_projection_into(th, st, ga, ce, hw, eps[g], q[g], d, new)
        for i in range(m):
            z[i] = th[i] + d[i]
        metric_projection_into(z, ga, ce, hw, eps[g], q[g], new, W[8:12])
        _scatter(group, g, new, out)
    return out


def clip_to_set(theta, gamma, centre, half_width, eps, q, group, n_groups):
    """Step (b) of :func:`project_step` alone: per group, the Gamma^-1 metric
    projection onto ``{P <= 1}`` (identity for groups already inside).  Used
    after re-centring the estimates at an interval boundary."""
    N = theta.shape[0]
    return clip_to_set_into(theta, gamma, centre, half_width, eps, q, group, n_groups, np.empty(N), np.empty((PROJECT_WORK_ROWS, N)))


def clip_to_set_into(theta, gamma, centre, half_width, eps, q, group, n_groups, out, W):
    """:func:`clip_to_set` into ``out`` (not ``theta``) with ``W`` (PROJECT_WORK_ROWS, N) as work space
    (contiguous groups on views, as in :func:`project_step_into`)."""
    N = theta.shape[0]
    for j in range(N):
        out[j] = theta[j]
    if _contiguous(group):
        a = 0
        for g in range(n_groups):
            b = a
            while b < N and group[b] == g:
                b += 1
            if b > a:
                m = b - a
                metric_projection_into(vector_view(theta, a, m), vector_view(gamma, a, m), vector_view(centre, a, m),
                                       vector_view(half_width, a, m), eps[g], q[g], vector_view(out, a, m), rows_view(W, 8, 4))
            a = b
        return out
    _clip_to_set_gathered(theta, gamma, centre, half_width, eps, q, group, n_groups, out, W)
    return out  # (an argument: what a function compiled without numba's runtime may return)


def _clip_to_set_gathered(theta, gamma, centre, half_width, eps, q, group, n_groups, out, W):
    """:func:`clip_to_set_into` for groups not stored contiguously: each gathered into rows of ``W``."""
    for g in range(n_groups):
        m = _group_size(group, g)
        if m == 0:
            continue
        th, ga, ce, hw, new = W[0, :m], W[2, :m], W[3, :m], W[4, :m], W[7, :m]
        _gather(group, g, theta, th)
        _gather(group, g, gamma, ga)
        _gather(group, g, centre, ce)
        _gather(group, g, half_width, hw)
        metric_projection_into(th, ga, ce, hw, eps[g], q[g], new, W[8:12])
        _scatter(group, g, new, out)
    return out


def _contiguous(group):
    """True if the group ids never decrease along the vector (each group one contiguous run, in order)."""
    for j in range(1, group.shape[0]):
        if group[j] < group[j - 1]:
            return False
    return True


def _group_size(group, g):
    m = 0
    for j in range(group.shape[0]):
        if group[j] == g:
            m += 1
    return m


def _gather(group, g, src, dst):
    """``dst[:m] = src[group == g]`` without allocating."""
    k = 0
    for j in range(group.shape[0]):
        if group[j] == g:
            dst[k] = src[j]
            k += 1


def _scatter(group, g, src, dst):
    """``dst[group == g] = src[:m]`` without allocating."""
    k = 0
    for j in range(group.shape[0]):
        if group[j] == g:
            dst[j] = src[k]
            k += 1


def validate_projection_parameters(gamma, centre, half_width, eps, q, group, n_groups):
    """Check the set-up arguments of :func:`project_step` once (not hot).

    Raises ``ValueError`` naming the offending argument.  Returns the
    arguments converted to contiguous float64 / int64 arrays (and int
    ``n_groups``) in the same order.
    """
    if isinstance(n_groups, bool) or not isinstance(n_groups, (int, np.integer)) or n_groups < 1:
        raise ValueError(f"n_groups must be an integer >= 1, got {n_groups!r}")
    n_groups = int(n_groups)
    vecs = []
    for name, v in (("gamma", gamma), ("centre", centre), ("half_width", half_width)):
        arr = np.ascontiguousarray(v, dtype=np.float64)
        if arr.ndim != 1 or not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be a 1-D array of finite numbers")
        vecs.append(arr)
    gamma, centre, half_width = vecs
    if not (gamma.shape == centre.shape == half_width.shape):
        raise ValueError(
            f"gamma, centre and half_width must have equal lengths, got "
            f"{gamma.size}, {centre.size}, {half_width.size}"
        )
    if np.any(gamma <= 0):
        raise ValueError("gamma must be > 0 componentwise")
    if np.any(half_width <= 0):
        raise ValueError("half_width must be > 0 componentwise")
    group_arr = np.asarray(group)
    if group_arr.shape != gamma.shape or group_arr.dtype.kind not in "iu":
        raise ValueError(f"group must be an integer array of length {gamma.size}")
    if np.any(group_arr < 0) or np.any(group_arr >= n_groups):
        raise ValueError(f"group ids must be in 0..{n_groups - 1}")
    group_arr = np.ascontiguousarray(group_arr, dtype=np.int64)
    eps = np.ascontiguousarray(eps, dtype=np.float64).reshape(-1)
    q = np.ascontiguousarray(q, dtype=np.float64).reshape(-1)
    if eps.shape != (n_groups,) or not np.all((eps > 0) & (eps < 1)):
        raise ValueError(f"eps must be {n_groups} value(s) with 0 < eps < 1")
    if q.shape != (n_groups,) or not np.all(np.isfinite(q) & (q >= 2)):
        raise ValueError(f"q must be {n_groups} finite value(s) >= 2")
    return gamma, centre, half_width, eps, q, group_arr, n_groups
