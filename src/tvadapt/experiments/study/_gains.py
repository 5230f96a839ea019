"""The study's gains rule: one controller designed per (T, p, r), the same pole locations for all.

Why a rule: changing the disturbance order r changes how many disturbance coefficients (and
gains) there are, and the interval T changes how strongly each one acts. Truncating the r = 3
gains to r = 1 would compare a badly designed controller against a well designed one. Here every
grid point is designed by the same rule, from one number w0 per scenario, as the built-in
scenarios' comments do for their own (T, p, r).

**Disturbance gains (pole placement).** Linearised about exact parameter estimates, the s-loop of
one joint with inertia I under law (10) and the disturbance estimator (17) is

    I s' = -Kv s - D_0 + d,        D_k' = (k + 1) D_{k+1} + b_k s     (k = 0 .. r-1, D_r = 0)

where ``D_k = d_hat^(k) / k!`` is the estimated polynomial re-centred at the current time (it is
continuous across a ``recentre`` boundary) and ``b_k`` is the gain from s into ``D_k``, averaged
over an interval. With the update integrated exactly over each sample (docs/method.md), the
estimate applied at sample n (tau_n = n Ts, n = 0 .. N-1, T = N Ts) moves by

    Delta l_j = Gamma_j s int_{tau_n}^{tau_n + Ts} tau^j dtau,  so   b_k = sum_{j>=k} C(j, k) Gamma_j m_jk,
    m_jk = (1/N) sum_n tau_n^(j-k) (1/Ts) int_{tau_n}^{tau_n+Ts} tau^j dtau                  (interval_moment)

Differentiating the s equation r times gives the characteristic polynomial

    I s^(r+1) + Kv s^r + sum_k k! b_k s^(r-1-k)   =   I (s + w0)^(r+1)                       (all poles at -w0)

so ``Kv = (r+1) I w0`` and ``k! b_k = I C(r+1, k+2) w0^(k+2)``: the binomial coefficients of
(s + w0)^(r+1). **How T enters:** through the moments m_jk. For T = Ts (N = 1) every sample is at
tau = 0, the cross moments vanish and ``Gamma_k = (k+1) I C(r+1, k+2) w0^(k+2) / (k! Ts^k)``: for
r = 3 that is the paper-two-link comment (Kv = 4 I w0, G_l0 = 6 I w0^2, G_l1 T/2 = 4 I w0^3,
2 G_l2 T^2/3 = I w0^4). For N > 1 the higher coefficients also feed the lower ``D_k`` (the
cross moments m_jk, j > k), and the triangular system is solved from k = r-1 down. When w0 T is
large that feed-through alone exceeds the wanted lower gain and the solution has a gain <= 0:
no positive gains put the averaged loop's poles at -w0 (and the averaging, which needs the
interval short against 1/w0, no longer describes the loop). :func:`disturbance_gains` then
raises :class:`NoDesign` and the study marks the cell "no design" instead of running a
controller that is not the rule's.

**Parameter gains (equal adaptation rate).** The parameter estimators do not enter the s-loop's
poles in this linearisation (their regressors vanish when the estimates are exact), so their
gains are not placed: Gamma_k0 of each parameter is the scenario's own, and each higher
coefficient i is given the same adaptation rate as k0, ``Gamma_ki <|W_i|^2> = Gamma_k0 <|Y1|^2>``,
with W_i = tau^i Y1 + (i/2) tau^(i-1) Y2 (10) and the means taken over an interval (tau uniform
in [0, T)) and along the desired trajectory (Y1 at q = q_d, dq = dq_r = dq_d, ddq_r = ddq_d; Y2 at
x = 2 dq_d), summed over the joints (:func:`parameter_gains`). A long interval makes tau^i Y1
large and its gain small; a short one leaves (i/2) tau^(i-1) Y2 as the excitation.
"""

from __future__ import annotations

from math import comb, factorial

import numpy as np

from ..._errors import ScenarioError


class NoDesign(ScenarioError):
    """The rule has no positive gains for this point (w0 T too large for the averaged loop)."""


def interval_moment(j: int, k: int, N: int, Ts: float) -> float:
    """m_jk: the mean over the N samples of an interval of tau_n^(j-k) times the sample mean of tau^j."""
    if not (j >= k >= 0 and N >= 1 and Ts > 0):
        raise ValueError(f"interval_moment: needs j >= k >= 0, N >= 1, Ts > 0, got j={j}, k={k}, N={N}, Ts={Ts}")
    n = np.arange(N, dtype=float)
    # (1/Ts) int_{n Ts}^{(n+1) Ts} tau^j dtau = Ts^j ((n+1)^(j+1) - n^(j+1)) / (j+1); 0^0 = 1 (numpy's too)
    return float(Ts ** (2 * j - k) * np.mean(n ** (j - k) * ((n + 1) ** (j + 1) - n ** (j + 1)) / (j + 1)))


def target_polynomial(inertia: float, w0: float, r: int) -> np.ndarray:
    """Coefficients (highest power first) of I (s + w0)^(r+1): the characteristic polynomial the rule places."""
    return inertia * np.array([comb(r + 1, k) * w0 ** k for k in range(r + 2)], float)


def disturbance_gains(inertia: float, w0: float, r: int, N: int, Ts: float) -> tuple[float, list[float]]:
    """(Kv, [Gamma_l0 .. Gamma_l(r-1)]) placing every pole of the averaged s-loop at -w0 (module docstring).

    ``N`` is the interval in samples (T = N Ts). r = 0 (no disturbance estimate) gives Kv = I w0
    and no gains. Raises :class:`NoDesign` if a gain would be <= 0.
    """
    if r < 0 or N < 1 or not (inertia > 0 and w0 > 0 and Ts > 0):
        raise ScenarioError(f"gains rule: needs r >= 0, N >= 1, I > 0, w0 > 0, Ts > 0; got r={r}, N={N}, I={inertia}, w0={w0}, Ts={Ts}")
    target = target_polynomial(inertia, w0, r)
    kv = float(target[1])
    gam = [0.0] * r
    for k in reversed(range(r)):
        b = target[k + 2] / factorial(k) - sum(comb(j, k) * gam[j] * interval_moment(j, k, N, Ts) for j in range(k + 1, r))
        gam[k] = b / interval_moment(k, k, N, Ts)
        if not gam[k] > 0:
            raise NoDesign(f"gains rule: no positive Gamma_l{k} places the poles at -w0 for r = {r}, "
                           f"T = {N} x {Ts:g} s (w0 T = {w0 * N * Ts:.3g}); the interval is too long for w0")
    return kv, [float(x) for x in gam]


def loop_matrix(inertia: float, kv: float, gammas, N: int, Ts: float) -> np.ndarray:
    """The averaged linear s-loop's state matrix, state (s, D_0 .. D_{r-1}) (module docstring); its eigenvalues are the poles."""
    r = len(gammas)
    A = np.zeros((r + 1, r + 1))
    A[0, 0] = -kv / inertia
    if r:
        A[0, 1] = -1.0 / inertia
    for k in range(r):
        A[1 + k, 0] = sum(comb(j, k) * gammas[j] * interval_moment(j, k, N, Ts) for j in range(k, r))
        if k + 1 < r:
            A[1 + k, 2 + k] = k + 1.0
    return A


def tau_mean(m: int, T: float) -> float:
    """<tau^m> for tau uniform in [0, T)."""
    return T ** m / (m + 1)


def parameter_gains(gamma0: float, y1sq: float, y12: float, y2sq: float, p: int, T: float) -> list[float]:
    """[Gamma_k0 .. Gamma_k(p-1)] of one parameter: Gamma_ki <|W_i|^2> = Gamma_k0 <|Y1|^2> (module docstring).

    ``y1sq``, ``y12``, ``y2sq``: the trajectory means of |Y1_c|^2, Y1_c . Y2_c and |Y2_c|^2 of the
    parameter's regressor columns.
    """
    if not (gamma0 > 0 and y1sq > 0 and T > 0 and p >= 1):
        raise ScenarioError(f"gains rule: needs Gamma_k0 > 0, <|Y1|^2> > 0, T > 0, p >= 1; got {gamma0}, {y1sq}, {T}, {p}")
    out = [float(gamma0)]
    for i in range(1, p):
        w2 = tau_mean(2 * i, T) * y1sq + i * tau_mean(2 * i - 1, T) * y12 + i * i / 4 * tau_mean(2 * i - 2, T) * y2sq
        out.append(float(gamma0 * y1sq / w2))
    return out


def regressor_moments(model, desired, duration: float, samples: int = 4001) -> dict:
    """{parameter: (<|Y1_c|^2>, <Y1_c . Y2_c>, <|Y2_c|^2>)} along the desired trajectory over [0, duration]."""
    t = np.linspace(0.0, duration, samples)
    q, dq, ddq = (desired.values(t, k) for k in range(3))
    y1 = np.array([model.regressor(q[i], dq[i], dq[i], ddq[i]) for i in range(len(t))])  # (time, n, m)
    y2 = np.array([model.inertia_regressor(q[i], 2.0 * dq[i]) for i in range(len(t))])
    return {pn: (float(np.mean(np.sum(y1[:, :, c] ** 2, axis=1))), float(np.mean(np.sum(y1[:, :, c] * y2[:, :, c], axis=1))),
                 float(np.mean(np.sum(y2[:, :, c] ** 2, axis=1))))
            for c, pn in enumerate(model.parameter_names)}


def sampled_poles(inertia: float, kv: float, gammas, N: int, Ts: float) -> np.ndarray:
    """The continuous-equivalent poles (rad/s) of the exact sampled linear s-loop, logm(M) / T.

    M maps the state (s, l_0 .. l_{r-1}) over one interval: at each sample the zero-order-hold torque
    -Kv s_n - sum_j l_j tau_n^j, the update integrated over the sample, then the ``recentre`` Taylor
    shift at the boundary. The rule places the poles of its Ts -> 0 limit; this shows how far the
    sampled loop is from that at a given Ts (docs/recommendation.md).
    """
    from scipy.linalg import logm

    r = len(gammas)
    M = np.eye(r + 1)
    for n in range(N):
        tn = n * Ts
        A = np.eye(r + 1)
        A[0, 0] -= Ts * kv / inertia
        for j in range(r):
            A[0, 1 + j] -= Ts * tn ** j / inertia
            A[1 + j, 0] += gammas[j] * ((tn + Ts) ** (j + 1) - tn ** (j + 1)) / (j + 1)
        M = A @ M
    S = np.eye(r + 1)
    for k in range(r):
        for j in range(k, r):
            S[1 + k, 1 + j] = comb(j, k) * (N * Ts) ** (j - k)
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # logm's accuracy estimate (~1e-11 here)
        return np.linalg.eigvals(logm(S @ M) / (N * Ts))
