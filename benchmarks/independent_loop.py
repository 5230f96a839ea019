"""Independent speed baseline: the closed loop of scenario ``paper-two-link-ideal`` in plain numba.

Written from the paper (its equations as corrected in docs/corrections.md) and
tvadapt's documentation (docs/method.md, docs/corrections.md, docs/scenarios.md), not from
tvadapt's code: this file does not import tvadapt and copies none of its functions. The numbers
come from the scenario TOML, read with tomllib by path.

What is simulated (20 s by default):

* plant: the two-link direct-drive arm (29)-(31), horizontal (no gravity), p1, p2, p3 constant
  (the time variation seen by link 1 comes from link 2's motion), viscous and Coulomb friction
  per joint ([plant] viscous / coulomb). RK4 at ``loop.substep`` under the torque held over each
  control period ``loop.Ts`` (zero-order hold), the Coulomb sign frozen at the start of each
  substep; ideal sensing (q, dq at t_k exactly); torques saturated at ``loop.torque_limit``.
* link 2: open loop, ``control.open_loop_torque[1]`` = 4 N m.
* link 1: ``taylor-adaptive`` on the reduced single-link model (33), ``I q1'' + I' q1' = u1 + d``
  (so Y1 = q''_r, Y2(x) = x, C = 0):

      tau1 = -Kv s + k0 Y1 + sum_{i>=1} k_i W_i + fv dq1 + fc sgn(dq_r) - sum_j l_j tau_^j - rho sgn(s)
      W_i  = tau_^i Y1 + (i/2) tau_^(i-1) Y2(dq + dq_r),      tau_ = t - t0
      rho  = |Y1| c_I T^p/p! + 1/2 |Y2| c_I T^(p-1)/(p-1)! + c_r T^r/r!     (5), (7), (9) at T

  estimator (15)-(17): theta' = Proj(-Gamma Phi^T s), integrated exactly over each sample under
  zero-order hold (tau_^i replaced by its integral over the sample); the smooth projection
  (13)-(14), Gamma-weighted, applied at theta to the whole step, then the Gamma^-1-metric
  projection onto P <= 1 if the step left it; at each interval boundary (``interval`` = T) the
  Taylor shift of every estimated polynomial to the new t0 (``reset = "recentre"``), then each
  group kept in P <= 1 by the same metric projection. Projection groups: one per Taylor order of
  the parameters (k0: {I0}, k1: {I1}), the friction coefficients {fv1, fc1}, one per Taylor order
  of the disturbance (l0, l1, l2 of d1).

API: ``run(duration=20.0, path=DEFAULT_TOML) -> dict``, ``peak_error_link1_after(t_settle=10.0)``,
``stage_times()``. ``python benchmarks/independent_loop.py`` prints the timings and the error.
"""

from __future__ import annotations

import math
import time
import tomllib
from pathlib import Path

import numpy as np
from numba import njit

# the scenario file of this checkout, read as data (tvadapt itself is not imported)
# the hand-made gains the built-in carried before its designs (sgn robust term, no boundary layer: what this loop
# implements); the built-in paper-two-link-ideal now carries a design with a boundary layer
DEFAULT_TOML = str(Path(__file__).resolve().parents[1] / "src" / "tvadapt" / "scenarios" / "builtin" / "hand-made"
                   / "paper-two-link-ideal.toml")

# ---------------------------------------------------------------------------------------------
# configuration: everything numeric comes from the scenario file
# ---------------------------------------------------------------------------------------------


def load_config(path: str = DEFAULT_TOML) -> dict:
    """Flatten the scenario's numbers into arrays for the compiled loop."""
    with open(path, "rb") as fh:
        sc = tomllib.load(fh)
    plant, loop, ctl = sc["plant"], sc["loop"], sc["control"]
    g = ctl["gains"]
    assert plant["model"] == "two-link" and ctl.get("design_model") == "single-link"
    assert ctl["joints"] == [0] and sc["controller"] == "taylor-adaptive"
    assert g["reset"] == "recentre" and g["robust"] == "bounds"
    assert g.get("residue_window", "interval") == "interval"
    assert g.get("boundary_layer", 0.0) == 0.0 and g["friction"] == "estimate"
    assert loop.get("mode", "sampled") == "sampled" and loop.get("delay", 0) == 0
    assert loop.get("counts_per_rev", 0) == 0  # ideal sensing

    par = plant["parameters"]
    pl = np.array([par["p1"], par["p2"], par["p3"], *plant["viscous"], *plant["coulomb"]], float)

    Ts = float(loop["Ts"])
    nsub = int(round(Ts / float(loop["substep"])))
    assert abs(nsub * float(loop["substep"]) - Ts) < 1e-12
    T = float(g["interval"])
    nint = int(round(T / Ts))
    assert abs(nint * Ts - T) < 1e-12

    p = int(g["order"]["I"])                 # control.gains.order.I
    r = int(g["disturbance_order"])          # control.gains.disturbance_order
    des = ctl["desired"][0]
    assert len(des["amplitude"]) == 1

    # estimate vector: [k_0..k_{p-1} of I, fv1, fc1, l_0..l_{r-1} of d1]
    gam = g["gamma"]
    sets = g["sets"]
    gamma = np.array([*gam["I"][:p], gam["fv1"][0], gam["fc1"][0], *gam["d1"][:r]], float)
    centre = np.array([*sets["I"]["centre"][:p], sets["fv1"]["centre"][0],
                       sets["fc1"]["centre"][0], *sets["d1"]["centre"][:r]], float)
    half = np.array([*sets["I"]["half_width"][:p], sets["fv1"]["half_width"][0],
                     sets["fc1"]["half_width"][0], *sets["d1"]["half_width"][:r]], float)
    init = g.get("initial")
    theta0 = centre.copy() if init is None else None
    assert theta0 is not None, "control.gains.initial not handled: the scenario uses the centres"
    # projection groups (start, stop): one per parameter order, friction together, one per
    # disturbance order (a single controlled joint: each order group has one entry)
    groups = [(i, i + 1) for i in range(p)] + [(p, p + 2)] + [(p + 2 + j, p + 3 + j) for j in range(r)]
    grp = np.array(groups, np.int64)

    cI = float(g["derivative_bound"]["I"])
    cr = float(g["disturbance_derivative_bound"][0])
    # residue bounds (5), (7), (9) at the interval length T
    dphi = cI * T ** p / math.factorial(p)
    dphidot = cI * T ** (p - 1) / math.factorial(p - 1)
    dd = cr * T ** r / math.factorial(r)

    sign_dqr = 1.0 if g["friction_sign"] == "dqr" else 0.0
    ctlv = np.array([
        float(g["Kv"][0]), float(g["Lambda"][0]), T, dphi, dphidot, dd,
        float(g["eps"]), float(g["q_exponent"]), sign_dqr,
        float(des["amplitude"][0]), 2.0 * math.pi * float(des["frequency"][0]),
        float(des.get("offset", 0.0)), float(des.get("phase", [0.0])[0]),
    ], float)
    lim = np.array(loop.get("torque_limit", [np.inf, np.inf]), float)
    olt = np.array(ctl["open_loop_torque"], float)
    x0 = np.array([*plant["q0"], *plant["dq0"]], float)
    return dict(pl=pl, Ts=Ts, nsub=nsub, nint=nint, p=p, r=r, gamma=gamma, centre=centre,
                half=half, theta0=theta0, grp=grp, ctl=ctlv, lim=lim, olt=olt, x0=x0,
                settle=float(loop.get("settle_time", 1.0)), duration=float(loop["duration"]))


# ---------------------------------------------------------------------------------------------
# plant (29)-(31) with friction
# ---------------------------------------------------------------------------------------------


@njit(cache=False, inline="always")
def _sgn(x):
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


@njit(cache=False, inline="always")
def _accel(pl, q2, dq1, dq2, t1, t2, sg1, sg2):
    p1, p2, p3 = pl[0], pl[1], pl[2]
    c2 = math.cos(q2)
    s2 = math.sin(q2)
    m11 = p1 + 2.0 * p3 * c2
    m12 = p2 + p3 * c2
    m22 = p2
    # C(q, dq) dq with C = [[-p3 dq2 s2, -p3 (dq1 + dq2) s2], [p3 dq1 s2, 0]]
    h1 = -p3 * s2 * (dq2 * dq1 + (dq1 + dq2) * dq2)
    h2 = p3 * s2 * dq1 * dq1
    b1 = t1 - h1 - pl[3] * dq1 - pl[5] * sg1
    b2 = t2 - h2 - pl[4] * dq2 - pl[6] * sg2
    det = m11 * m22 - m12 * m12
    return (m22 * b1 - m12 * b2) / det, (m11 * b2 - m12 * b1) / det


@njit(cache=False, inline="always")
def _rk4_sample(pl, x, t1, t2, h, nsub):
    """Advance x = [q1, q2, dq1, dq2] over one control period (nsub RK4 substeps, torque held)."""
    q1, q2, w1, w2 = x[0], x[1], x[2], x[3]
    for _ in range(nsub):
        sg1 = _sgn(w1)   # Coulomb sign frozen over the substep
        sg2 = _sgn(w2)
        a1, a2 = _accel(pl, q2, w1, w2, t1, t2, sg1, sg2)
        k1q1, k1q2, k1w1, k1w2 = w1, w2, a1, a2
        a1, a2 = _accel(pl, q2 + 0.5 * h * k1q2, w1 + 0.5 * h * k1w1, w2 + 0.5 * h * k1w2,
                        t1, t2, sg1, sg2)
        k2q1, k2q2, k2w1, k2w2 = w1 + 0.5 * h * k1w1, w2 + 0.5 * h * k1w2, a1, a2
        a1, a2 = _accel(pl, q2 + 0.5 * h * k2q2, w1 + 0.5 * h * k2w1, w2 + 0.5 * h * k2w2,
                        t1, t2, sg1, sg2)
        k3q1, k3q2, k3w1, k3w2 = w1 + 0.5 * h * k2w1, w2 + 0.5 * h * k2w2, a1, a2
        a1, a2 = _accel(pl, q2 + h * k3q2, w1 + h * k3w1, w2 + h * k3w2, t1, t2, sg1, sg2)
        k4q1, k4q2, k4w1, k4w2 = w1 + h * k3w1, w2 + h * k3w2, a1, a2
        q1 += h / 6.0 * (k1q1 + 2.0 * k2q1 + 2.0 * k3q1 + k4q1)
        q2 += h / 6.0 * (k1q2 + 2.0 * k2q2 + 2.0 * k3q2 + k4q2)
        w1 += h / 6.0 * (k1w1 + 2.0 * k2w1 + 2.0 * k3w1 + k4w1)
        w2 += h / 6.0 * (k1w2 + 2.0 * k2w2 + 2.0 * k3w2 + k4w2)
    x[0] = q1
    x[1] = q2
    x[2] = w1
    x[3] = w2


@njit(cache=False, inline="always")
def _powq(x, qe):
    """x**qe for x >= 0; a whole-number exponent (q = 8 here) by repeated squaring, not pow."""
    n = int(qe)
    if n == qe and 0 <= n <= 64:
        res = 1.0
        base = x
        while n > 0:
            if n & 1:
                res *= base
            base *= base
            n >>= 1
        return res
    return x ** qe


# ---------------------------------------------------------------------------------------------
# smooth projection (13)-(14) and the metric projection onto P <= 1
# ---------------------------------------------------------------------------------------------


@njit(cache=False)
def _kkt_v(w, ma, qe):
    """The root v in [0, w] of v + ma v^(q-1) = w (increasing, convex: Newton from v = w)."""
    v = w
    for _ in range(100):
        f = v + ma * _powq(v, qe - 1.0) - w
        df = 1.0 + ma * (qe - 1.0) * _powq(v, qe - 2.0)
        dv = f / df
        v -= dv
        if v <= 0.0:
            return 0.0
        if abs(dv) <= 1e-16 * v:
            break
    return v


@njit(cache=False)
def _kkt_sum(mu, th, lo, hi, gamma, centre, half, qe):
    tot = 0.0
    for j in range(lo, hi):
        w = abs((th[j] - centre[j]) / half[j])
        tot += _powq(_kkt_v(w, mu * qe * gamma[j] / (half[j] * half[j]), qe), qe)
    return tot


@njit(cache=False)
def _metric_project_group(th, lo, hi, gamma, centre, half, eps, qe):
    """Replace th[lo:hi] by its Gamma^-1-metric projection onto {P <= 1}, if it lies outside.

    P <= 1  <=>  sum |u_j|^q <= R := 1 - eps/2,  u_j = (th_j - c_j)/sigma_j.
    KKT: u_j = sgn(w_j) v_j with v_j + mu a_j v_j^(q-1) = |w_j|, a_j = q gamma_j / sigma_j^2,
    and mu >= 0 such that sum v_j^q = R (bisection on mu; Newton for each v_j).
    """
    R = 1.0 - 0.5 * eps
    S = 0.0
    for j in range(lo, hi):
        S += _powq(abs((th[j] - centre[j]) / half[j]), qe)
    if S <= R:
        return
    if hi - lo == 1:  # closed form: the set's end
        u = (th[lo] - centre[lo]) / half[lo]
        th[lo] = centre[lo] + half[lo] * _sgn(u) * R ** (1.0 / qe)
        return

    mlo, mhi = 0.0, 1e-12
    while _kkt_sum(mhi, th, lo, hi, gamma, centre, half, qe) > R:
        mlo = mhi
        mhi *= 4.0
    for _ in range(200):
        mid = 0.5 * (mlo + mhi)
        if mid <= mlo or mid >= mhi:
            break
        if _kkt_sum(mid, th, lo, hi, gamma, centre, half, qe) > R:
            mlo = mid
        else:
            mhi = mid
        if mhi - mlo <= 1e-15 * mhi:
            break
    mu = mhi  # the feasible end
    for j in range(lo, hi):
        u = (th[j] - centre[j]) / half[j]
        v = _kkt_v(abs(u), mu * qe * gamma[j] / (half[j] * half[j]), qe)
        th[j] = centre[j] + half[j] * _sgn(u) * v


@njit(cache=False, inline="always")
def _outside(th, lo, hi, centre, half, eps, qe):
    """P(th[lo:hi]) > 1, i.e. sum |u_j|^q > 1 - eps/2 (inlined test; the projection is a call)."""
    S = 0.0
    for j in range(lo, hi):
        S += _powq(abs((th[j] - centre[j]) / half[j]), qe)
    return S > 1.0 - 0.5 * eps


@njit(cache=False, inline="always")
def _project_step(th, dth, grp, gamma, centre, half, eps, qe):
    """th <- th + Proj(dth) per group ((14), Gamma-weighted, evaluated at th), then P <= 1."""
    for g in range(grp.shape[0]):
        lo, hi = grp[g, 0], grp[g, 1]
        S = 0.0
        for j in range(lo, hi):
            S += _powq(abs((th[j] - centre[j]) / half[j]), qe)
        P = (2.0 / eps) * (S - 1.0 + eps)
        if P > 0.0:
            gy = 0.0
            gGg = 0.0
            for j in range(lo, hi):
                u = (th[j] - centre[j]) / half[j]
                dP = (2.0 / eps) * qe * _powq(abs(u), qe - 1.0) * _sgn(u) / half[j]
                gy += dP * dth[j]
                gGg += dP * gamma[j] * dP
            if gy > 0.0 and gGg > 0.0:
                f = P * gy / gGg
                for j in range(lo, hi):
                    u = (th[j] - centre[j]) / half[j]
                    dP = (2.0 / eps) * qe * _powq(abs(u), qe - 1.0) * _sgn(u) / half[j]
                    dth[j] -= f * gamma[j] * dP
        for j in range(lo, hi):
            th[j] += dth[j]
        if _outside(th, lo, hi, centre, half, eps, qe):   # rare path: a call
            _metric_project_group(th, lo, hi, gamma, centre, half, eps, qe)


@njit(cache=False, inline="always")
def _taylor_shift(th, lo, n, T):
    """Re-expand sum_k x_k tau^k (x = th[lo:lo+n]) about tau = T: y_i = sum_{k>=i} C(k,i) T^(k-i) x_k."""
    for i in range(n):  # in place, ascending i only reads x_k, k >= i, not yet overwritten
        acc = 0.0
        binom = 1.0  # C(k, i) for k = i
        Tp = 1.0
        for k in range(i, n):
            acc += binom * Tp * th[lo + k]
            binom = binom * (k + 1) / (k + 1 - i)
            Tp *= T
        th[lo + i] = acc


# ---------------------------------------------------------------------------------------------
# the law (10) + estimator (15)-(17) for one sample
# ---------------------------------------------------------------------------------------------


@njit(cache=False, inline="always")
def _law(k, t, q1, dq1, th, dth, p, r, nint, Ts, grp, gamma, centre, half, ctl, lim1, out):
    """Torque of link 1 at sample k from the estimates th; updates th over the sample in place.

    out (len >= 6): e, s, rho, tau (unsaturated), I_hat(t), d_hat(t).
    """
    Kv, Lam, T = ctl[0], ctl[1], ctl[2]
    dphi, dphidot, dd = ctl[3], ctl[4], ctl[5]
    eps, qe, sign_dqr = ctl[6], ctl[7], ctl[8]
    A, w, off, ph = ctl[9], ctl[10], ctl[11], ctl[12]
    sn = math.sin(w * t + ph)
    cs = math.cos(w * t + ph)
    qd = off + A * sn
    dqd = A * w * cs
    ddqd = -A * w * w * sn
    e = q1 - qd
    de = dq1 - dqd
    s = de + Lam * e
    dqr = dqd - Lam * e
    ddqr = ddqd - Lam * de
    Y1 = ddqr                  # single-link design model: Y1 phi = I q''_r
    Y2 = dq1 + dqr             # Y2(q, x) phi' = I' x with x = dq + dq_r
    a = (k % nint) * Ts        # tau_ at the sample
    b = a + Ts
    ycs = _sgn(dqr) if sign_dqr > 0.0 else _sgn(dq1)
    # torque (10): -Kv s + Phi theta - rho sgn(s)
    tau = -Kv * s
    Ihat = 0.0
    ai = 1.0      # a^i
    aim1 = 0.0    # a^(i-1), 0 for i = 0
    for i in range(p):
        Wi = ai * Y1 + 0.5 * i * aim1 * Y2
        tau += Wi * th[i]
        Ihat += ai * th[i]
        aim1 = ai
        ai *= a
    tau += dq1 * th[p] + ycs * th[p + 1]
    dhat = 0.0
    aj = 1.0
    for j in range(r):
        dhat += aj * th[p + 2 + j]
        aj *= a
    tau -= dhat
    rho = abs(Y1) * dphi + 0.5 * abs(Y2) * dphidot + dd
    tau -= rho * _sgn(s)
    out[0] = e
    out[1] = s
    out[2] = rho
    out[3] = tau
    out[4] = Ihat
    out[5] = dhat
    # exact-ZOH update: dtheta = -Gamma (int_a^b Phi dtau)^T s
    ai1 = a      # a^(i+1)
    bi1 = b
    ai = 1.0
    bi = 1.0
    for i in range(p):
        # int W_i = Y1 (b^(i+1) - a^(i+1))/(i+1) + (i/2) Y2 (b^i - a^i)/i
        iW = Y1 * (bi1 - ai1) / (i + 1)
        if i > 0:
            iW += 0.5 * Y2 * (bi - ai)
        dth[i] = -gamma[i] * iW * s
        ai = ai1
        bi = bi1
        ai1 *= a
        bi1 *= b
    dth[p] = -gamma[p] * dq1 * Ts * s
    dth[p + 1] = -gamma[p + 1] * ycs * Ts * s
    ai1 = a
    bi1 = b
    for j in range(r):
        dth[p + 2 + j] = gamma[p + 2 + j] * (bi1 - ai1) / (j + 1) * s   # +Gamma_dj int tau_^j s
        ai1 *= a
        bi1 *= b
    _project_step(th, dth, grp, gamma, centre, half, eps, qe)
    # interval boundary after this sample: recentre (Taylor shift), then keep each group in P <= 1
    if (k + 1) % nint == 0:
        _taylor_shift(th, 0, p, T)
        _taylor_shift(th, p + 2, r, T)
        for g in range(grp.shape[0]):
            if _outside(th, grp[g, 0], grp[g, 1], centre, half, eps, qe):
                _metric_project_group(th, grp[g, 0], grp[g, 1], gamma, centre, half, eps, qe)
    if tau > lim1:
        tau = lim1
    elif tau < -lim1:
        tau = -lim1
    return tau


# log columns
COLS = ("t", "q1", "q2", "dq1", "dq2", "qd1", "e1", "s1", "tau1", "tau2", "rho1",
        "k0_I", "k1_I", "fv1", "fc1", "l0_d1", "l1_d1", "l2_d1", "I_hat", "d_hat")


@njit(cache=False)
def _loop(N, x0, pl, Ts, nsub, nint, p, r, th0, grp, gamma, centre, half, ctl, lim, olt, log):
    x = x0.copy()
    th = th0.copy()
    dth = np.zeros(th.shape[0])
    out = np.zeros(6)
    h = Ts / nsub
    tau2 = olt[1]
    if tau2 > lim[1]:
        tau2 = lim[1]
    elif tau2 < -lim[1]:
        tau2 = -lim[1]
    ne = th.shape[0]
    for k in range(N):
        t = k * Ts
        row = log[k]
        row[0] = t
        row[1] = x[0]
        row[2] = x[1]
        row[3] = x[2]
        row[4] = x[3]
        for j in range(ne):         # the estimates the torque of this sample uses
            row[11 + j] = th[j]
        tau1 = _law(k, t, x[0], x[2], th, dth, p, r, nint, Ts, grp, gamma, centre, half, ctl,
                    lim[0], out)
        row[5] = x[0] - out[0]
        row[6] = out[0]
        row[7] = out[1]
        row[8] = tau1
        row[9] = tau2
        row[10] = out[2]
        row[11 + ne] = out[4]
        row[12 + ne] = out[5]
        _rk4_sample(pl, x, tau1, tau2, h, nsub)
    return x


# ---------------------------------------------------------------------------------------------
# stage kernels (for stage_times)
# ---------------------------------------------------------------------------------------------


@njit(cache=False)
def _plant_only(N, x0, pl, Ts, nsub, t1, t2):
    x = x0.copy()
    h = Ts / nsub
    for _ in range(N):
        _rk4_sample(pl, x, t1, t2, h, nsub)
    return x


@njit(cache=False)
def _law_only(N, qs, dqs, Ts, nint, p, r, th0, grp, gamma, centre, half, ctl, lim1, taus):
    th = th0.copy()
    dth = np.zeros(th.shape[0])
    out = np.zeros(6)
    for k in range(N):
        taus[k] = _law(k, k * Ts, qs[k], dqs[k], th, dth, p, r, nint, Ts, grp, gamma, centre,
                       half, ctl, lim1, out)
    return th


# ---------------------------------------------------------------------------------------------
# Python API
# ---------------------------------------------------------------------------------------------

_CFG: dict = {}
_LAST: dict = {}


def _cfg(path: str) -> dict:
    if path not in _CFG:
        _CFG[path] = load_config(path)
    return _CFG[path]


def _kernel(c: dict, N: int, log: np.ndarray):
    return _loop(N, c["x0"], c["pl"], c["Ts"], c["nsub"], c["nint"], c["p"], c["r"],
                 c["theta0"], c["grp"], c["gamma"], c["centre"], c["half"], c["ctl"], c["lim"],
                 c["olt"], log)


def run(duration: float = 20.0, path: str = DEFAULT_TOML) -> dict:
    """Run the closed loop; returns the logs (control grid, N = duration / Ts samples)."""
    c = _cfg(path)
    N = int(round(duration / c["Ts"]))
    assert c["p"] == 2 and c["r"] == 3, "the log columns are laid out for p = 2, r = 3"
    log = np.empty((N, len(COLS)))
    _kernel(c, N, log)
    res = {name: log[:, i] for i, name in enumerate(COLS)}
    res["q"] = log[:, 1:3]
    res["dq"] = log[:, 3:5]
    res["tau"] = log[:, 8:10]
    res["estimates"] = log[:, 11:18]
    res["log"] = log
    res["columns"] = COLS
    _LAST.clear()
    _LAST.update(res)
    return res


def peak_error_link1_after(t_settle: float = 10.0, result: dict | None = None) -> float:
    """max |q1 - qd1| over the samples t >= t_settle (of ``result``, default the last run)."""
    res = result if result is not None else (_LAST or run())
    m = res["t"] >= t_settle
    return float(np.max(np.abs(res["e1"][m])))


def _best(fn, reps=5):
    best = math.inf
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def stage_times(duration: float = 20.0, reps: int = 5, path: str = DEFAULT_TOML) -> dict:
    """Best-of-``reps`` wall times (s) of the whole loop and of its two stages separately.

    plant: the RK4 substeps only, under a fixed torque (the open-loop torques, link 1 at 0 N m);
    law: the law + estimator + projection + resets only, on the state sequence of a recorded run.
    """
    c = _cfg(path)
    N = int(round(duration / c["Ts"]))
    log = np.empty((N, len(COLS)))
    _kernel(c, N, log)  # compile + record
    qs = np.ascontiguousarray(log[:, 1])
    dqs = np.ascontiguousarray(log[:, 3])
    taus = np.empty(N)
    t1, t2 = 0.0, float(c["olt"][1])

    def plant():
        _plant_only(N, c["x0"], c["pl"], c["Ts"], c["nsub"], t1, t2)

    def law():
        _law_only(N, qs, dqs, c["Ts"], c["nint"], c["p"], c["r"], c["theta0"], c["grp"],
                  c["gamma"], c["centre"], c["half"], c["ctl"], c["lim"][0], taus)

    plant()
    law()
    assert np.array_equal(taus, log[:, 8]), "law-only replay differs from the closed loop"
    full = _best(lambda: _kernel(c, N, log), reps)
    tp = _best(plant, reps)
    tl = _best(law, reps)
    return {"samples": N, "loop_s": full, "plant_s": tp, "law_s": tl,
            "loop_per_sample_us": full / N * 1e6, "plant_per_sample_us": tp / N * 1e6,
            "law_per_sample_us": tl / N * 1e6}


if __name__ == "__main__":
    c = _cfg(DEFAULT_TOML)
    dur = 20.0
    N = int(round(dur / c["Ts"]))
    t0 = time.perf_counter()
    run(dur)  # compile run
    t_compile = time.perf_counter() - t0
    log = np.empty((N, len(COLS)))
    t_kernel = _best(lambda: _kernel(c, N, log), 5)
    t_run = _best(lambda: run(dur), 5)
    res = run(dur)
    err = peak_error_link1_after(10.0, res)
    print(f"first run (compiles): {t_compile:.2f} s")
    print(f"warm {dur:.0f} s run, best of 5: {t_kernel * 1e3:.2f} ms compiled loop "
          f"({t_kernel / N * 1e6:.3f} us per sample, N = {N}); run() with its Python wrapper "
          f"{t_run * 1e3:.2f} ms")
    print(f"link-1 peak tracking error after 10 s: {err:.3e} rad "
          f"(rms {np.sqrt(np.mean(res['e1'][res['t'] >= 10.0] ** 2)):.2e} rad, "
          f"peak |tau1| {np.max(np.abs(res['tau1'])):.1f} N m, peak rho {np.max(res['rho1']):.3f})")
    st = stage_times(dur)
    print(f"stages, best of 5: plant RK4 only {st['plant_s'] * 1e3:.2f} ms "
          f"({st['plant_per_sample_us']:.3f} us/sample), law only {st['law_s'] * 1e3:.2f} ms "
          f"({st['law_per_sample_us']:.3f} us/sample)")
