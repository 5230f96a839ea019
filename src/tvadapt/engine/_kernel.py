"""The whole sampled-data loop as plain functions over arrays: compiled by numba, or run by Python.

One numerical core: the law is :mod:`tvadapt.equations._law` (10), (15)-(17), the projection
:mod:`tvadapt.equations._projection` (12)-(14), the Taylor basis :mod:`tvadapt.equations._taylor`; this module adds
only the loop around them (plant RK4 substeps with the Coulomb sign frozen per substep,
sensing, delay, saturation, faults, interval resets, logging). ``tvadapt.simulation._step.step``
is :func:`control_step` run by Python.

The model functions are *not* imported here: every function that needs them takes ``fns``, the
tuple of the plant model's and the design model's functions (:data:`tvadapt.engine._fnptr.MODEL_SLOTS`),
and calls them through :mod:`tvadapt.engine._fnptr`: C addresses compiled, the functions themselves
run by Python. The kernel is therefore one compiled function for every model.

Rules that keep the compiled and the Python runs bitwise identical: scalar loops in a fixed order
(no BLAS ``@``), float exponents in ``**`` (numba turns an integer exponent into repeated
multiplication, Python calls ``pow``), ``np.rint`` for rounding, no ``fastmath``.
"""

import math

import numpy as np

from ..equations._law import law_increment_into, law_torque_into, tracking_errors_into
from ..equations._projection import PROJECT_WORK_ROWS, clip_to_set_into, project_step_into
from ..equations._taylor import basis_integral_into, basis_into, taylor_shift_into
from ..models._base import friction_regressor_into
from ..models._reduction import reduced_link1
from ._fnptr import DM_INERTIA, DM_MASS, DM_REGRESSOR, LAW, PM_MASS, PM_TERMS, call3, call5, call6, call_law
from ._layout import CONTROL_WORK, MAX_SENT, PREDICT_WORK_ROWS, REALTIME_STATE, views_source
from ._pack import (
    DesignArrays,  # noqa: F401 - the generated design_view builds it
    Prediction,
    RealtimeState,
    Reset,
    control_work_size,
    design_view_source,
    realtime_state_size,
)
from ._views import matrix_view, row_view, vector_view

# the law's prediction over the delay (Design.prediction): kinematic (L1) or through the design model (L4)
DESIRED, MODEL = Prediction.DESIRED.code, Prediction.MODEL.code
# status codes of run_loop
OK, NONFINITE_TORQUE, NONFINITE_STATE, POSITION_LIMIT, VELOCITY_LIMIT, REFLEX, REFUSED = 0, 1, 2, 3, 4, 5, 6
# the largest torque magnitude a step may command (N m, or N for a prismatic joint; docs/reliability.md): a step whose
# torque would exceed it or not be finite, or whose new estimates would not be finite, is refused (law_flat returns
# REFUSED_STEP, the state unchanged). 1e150: the squares of such torques summed over a run of the longest allowed length
# (5e7 samples) stay finite (5e7 * 1e300 < 1.8e308), and no physical actuator comes within a hundred orders of it
TORQUE_BOUND = 1e150
REFUSED_STEP = 3  # law_flat's code for a refused step (1: a step, 0: a non-finite input, 2: a wrong shape)
# reset codes (Design.reset)
RECENTRE, HOLD, RESTART, SMOOTH = Reset.RECENTRE.code, Reset.HOLD.code, Reset.RESTART.code, Reset.SMOOTH.code
# (*) numba types a constant argument as a literal and compiles the callee for it: a heavy function called once
# with a constant and once with a variable compiles twice (seconds each), so such arguments are computed


# --------------------------------------------------------------------------------------------
# the controller: law (10) and the exact-ZOH update (15)-(17), one sample
# --------------------------------------------------------------------------------------------

def factorial_f(p):
    """p! as a float (exact for the small orders used here)."""
    f = 1.0
    for i in range(2, p + 1):
        f *= i
    return f


def residues(D, tau_, dphi, ddphi, dd):
    """Residue bounds (5), (7), (9): over the whole interval (the design's), or at the elapsed tau_ (into ``dphi``,
    ``ddphi`` (length m) and ``dd`` (length nc), work space)."""
    if not D.residue_elapsed:
        return D.dphi, D.ddphi, D.dd
    m = D.order_phi.shape[0]
    for j in range(m):
        p = D.order_phi[j]
        dphi[j] = D.c_phi[j] * tau_ ** float(p) / factorial_f(p)
        ddphi[j] = D.c_phi[j] * tau_ ** float(p - 1) / factorial_f(p - 1)
    r = D.order_d
    scale = tau_ ** float(r) / factorial_f(r) if r > 0 else 1.0
    for a in range(D.c_d.shape[0]):
        dd[a] = D.c_d[a] * scale
    return dphi, ddphi, dd


def interval_reset(D, theta):
    """The estimates at an interval boundary (docs/method.md; the paper leaves this open)."""
    if D.reset == HOLD:
        return theta
    N = theta.shape[0]
    return interval_reset_into(D, theta, np.empty(N), np.empty((PROJECT_WORK_ROWS + 3, N)))


def interval_reset_into(D, theta, out, W):
    """:func:`interval_reset` into ``out`` (length N, not ``theta``) with ``W`` (PROJECT_WORK_ROWS + 3, N) as work space."""
    N = theta.shape[0]
    if D.reset == HOLD:
        for c in range(N):
            out[c] = theta[c]
        return out
    ncoef = D.coef_param.shape[0]
    base = ncoef + D.fric_col.shape[0]
    if D.reset == RESTART:
        for c in range(N):
            out[c] = theta[c]
        for e in range(ncoef):
            out[e] = D.centre[e]
        for e in range(base, N):
            out[e] = D.centre[e]
        return out
    # recentre: Taylor shift of each estimated polynomial to the new t0 (a continuous estimate);
    # smooth: the same shift, then each polynomial's highest coefficient contracted toward its centre (S2)
    tmp = W[PROJECT_WORK_ROWS]
    for c in range(N):
        tmp[c] = theta[c]
    for j in range(D.order_phi.shape[0]):
        p = D.order_phi[j]
        if p > 1:
            c = W[PROJECT_WORK_ROWS + 1, :p]
            for e in range(ncoef):
                if D.coef_param[e] == j:
                    c[D.coef_order[e]] = tmp[e]
            sh = taylor_shift_into(c, D.interval, W[PROJECT_WORK_ROWS + 2, :p])
            if D.reset == SMOOTH:
                smooth_polynomial(D, D.coef_param, D.coef_order, base - base, j, p, c, sh)  # not the literal 0 (*)
            for e in range(ncoef):
                if D.coef_param[e] == j:
                    tmp[e] = sh[D.coef_order[e]]
    r = D.order_d
    if r > 1:
        for a in range(D.joints.shape[0]):
            c = W[PROJECT_WORK_ROWS + 1, :r]
            for e in range(D.dist_joint.shape[0]):
                if D.dist_joint[e] == a:
                    c[D.dist_order[e]] = tmp[base + e]
            sh = taylor_shift_into(c, D.interval, W[PROJECT_WORK_ROWS + 2, :r])
            if D.reset == SMOOTH:
                smooth_polynomial(D, D.dist_joint, D.dist_order, base, a, r, c, sh)
            for e in range(D.dist_joint.shape[0]):
                if D.dist_joint[e] == a:
                    tmp[base + e] = sh[D.dist_order[e]]
    return clip_to_set_into(tmp, D.gamma_safe, D.centre, D.half_width, D.eps, D.q_exp, D.group, D.n_groups, out,
                            W[:PROJECT_WORK_ROWS])


def smooth_polynomial(D, owner, order, offset, which, p, old, new):
    """The boundary rule "smooth" on one estimated polynomial (docs/method.md (S1)-(S4)), in place on ``new``.

    ``old``: its p coefficients about the old t0; ``new``: the same polynomial shifted to the new t0
    (every coefficient but the highest is kept: the estimated function and its first p - 2 derivatives
    are continuous). The highest coefficient (unchanged by the shift) is pulled toward its set centre,
    ``k_top <- c_top + lam (k_top - c_top)``, with the largest ``lam`` in [0, 1] for which the
    Gamma^-1-weighted distance of the polynomial's coefficients to their centres does not grow (S2):
    ``lam^2 = (D_old - A) / B``; ``lam = 0`` when even that cannot keep it (the least growth any rule
    continuous in those derivatives allows). ``owner``/``order``/``offset``: which entries of theta
    hold the polynomial (coef_param/coef_order/0 for a parameter, dist_joint/dist_order/base for d).
    """
    d_old = 0.0
    A = 0.0
    B = 0.0
    top = 0.0
    e_top = -1
    for e in range(owner.shape[0]):
        if owner[e] == which:
            i = order[e]
            ce = D.centre[offset + e]
            ga = D.gamma_safe[offset + e]
            d_old += (old[i] - ce) * (old[i] - ce) / ga
            if i < p - 1:
                A += (new[i] - ce) * (new[i] - ce) / ga
            else:
                B = (old[i] - ce) * (old[i] - ce) / ga
                top = ce
                e_top = e
    if e_top < 0 or B <= 0.0:
        return
    if A + B > d_old:  # else lam = 1: the shift alone keeps the distance (and "smooth" is "recentre")
        lam = math.sqrt((d_old - A) / B) if d_old > A else 0.0
        new[p - 1] = top + lam * (old[p - 1] - top)


def estimated_functions(D, theta, tau_, phi_hat, d_hat):
    """phi_hat(t) and d_hat(t): the estimated polynomials (4), (8) at tau_ = t - t0, into the outputs.

    A continuously re-expanded design (slotine-li-bias-rate) is always at its own origin: tau_ = 0 (B1)."""
    if D.reexpand:
        tau_ = 0.0
    for j in range(phi_hat.shape[0]):
        phi_hat[j] = 0.0
    for e in range(D.coef_param.shape[0]):
        phi_hat[D.coef_param[e]] += theta[e] * power(tau_, D.coef_order[e])
    for a in range(d_hat.shape[0]):
        d_hat[a] = 0.0
    base = D.coef_param.shape[0] + D.fric_col.shape[0]
    for e in range(D.dist_joint.shape[0]):
        d_hat[D.dist_joint[e]] += theta[base + e] * power(tau_, D.dist_order[e])


def power(x, i):
    """x^i for a small integer i >= 0 by repeated multiplication (the same operations compiled or not)."""
    p = 1.0
    for _ in range(i):
        p *= x
    return p


def binomial_f(k, j):
    """C(k, j) as a float (exact for the small orders used here)."""
    c = 1.0
    for i in range(j):
        c = c * (k - i) / (i + 1)
    return c


def reexpansion_drift(D, theta, delta):
    """Add to ``delta`` the drift of a continuously re-expanded disturbance polynomial over one sample (B3).

    With ``d_hat(t + u) = sum_j l_j u^j`` re-expanded at every instant, ``dl_j/dt = (j + 1) l_(j+1) + gamma_j s``.
    Under zero-order hold (s constant over Ts) the exact solution is
    ``l_j(t + Ts) = sum_(k>=j) C(k, j) [l_k Ts^(k-j) + delta_k Ts^(k-j) / (k - j + 1)]`` with
    ``delta_k = gamma_k s Ts`` (what :func:`law_increment_into` put in ``delta``); this adds the terms
    ``k > j`` to ``delta`` in place, lowest order first (each uses only higher orders, not yet changed).
    """
    base = D.coef_param.shape[0] + D.fric_col.shape[0]
    nd = D.dist_joint.shape[0]
    for e in range(nd):
        a = D.dist_joint[e]
        j = D.dist_order[e]
        v = 0.0
        for f in range(nd):
            k = D.dist_order[f]
            if D.dist_joint[f] == a and k > j:
                c = binomial_f(k, j) * power(D.Ts, k - j)
                v += c * theta[base + f] + (c / (k - j + 1)) * delta[base + f]
        delta[base + e] += v


def control_step(D, fns, theta, count, t0, qd, dqd, ddqd, q_full, dq_full, tau_out, s_out, robust_out, sent):
    """One sample of law (10) and the exact-ZOH update of (15)-(17).

    Fills ``tau_out`` (all plant joints), ``s_out`` and ``robust_out`` (controlled joints);
    returns the new ``(theta, count, t0)`` (a new array), or a count of -1 when the step is refused (its torque not
    finite or beyond :data:`TORQUE_BOUND`, or its estimates not finite: nothing written, ``sent`` unchanged). ``sent``: the commands in flight with
    ``prediction = "model"`` (``lookahead`` rows of the controlled joints' commands, oldest first; the
    model prediction's state (L4)), updated in place. :func:`control_step_into` with its work
    space allocated here (two allocations per call).
    """
    N = D.theta0.shape[0]
    nc = D.joints.shape[0]
    W = np.zeros(control_work_size(nc, N, D.order_phi.shape[0], D.pmax))
    flight = np.zeros(MAX_SENT * nc)  # the commands in flight as control_step_into keeps them (MAX_SENT rows)
    k = sent.shape[0]
    flight[:k] = sent
    out = control_step_into(D, fns, W, flight, np.empty(N), theta, count, t0, qd, dqd, ddqd, q_full, dq_full, tau_out, s_out,
                            robust_out)
    sent[:] = flight[:k]
    return out


def _generated(name, source):
    """The function ``name`` defined by ``source`` in this module's namespace (numba compiles it like the others)."""
    exec(compile(source, f"<tvadapt.engine: {name}>", "exec"), globals())
    return globals()[name]


# the views of the step's work buffer and of the real-time state, generated from their tables (engine.layout)
control_views = _generated("control_views", views_source(CONTROL_WORK, "control_views", "W"))
state_views = _generated("state_views", views_source(REALTIME_STATE, "state_views", "S"))


def _take(W, o, k):
    """``W[o:o + k]`` and the next offset (carving a work buffer)."""
    return vector_view(W, o, k), o + k


def control_step_into(D, fns, W, sent, theta_out, theta, count, t0, qd, dqd, ddqd, q_full, dq_full, tau_out, s_out,
                      robust_out):
    """:func:`control_step` with its work space ``W`` (length :func:`control_work_size`, carved by the table
    engine.layout.CONTROL_WORK) and the new estimates written into ``theta_out`` (not ``theta``): no allocation when
    the residue window is off. ``sent``: the commands in flight (MAX_SENT rows of nc, the state's), updated in place.
    A refused step (count -1, see :func:`control_step`) writes none of ``tau_out``, ``s_out``, ``robust_out`` and the
    commands in flight.

    ``fns``: the model functions (:data:`tvadapt.engine._fnptr.MODEL_SLOTS`); the law calls the design model's."""
    nc = D.joints.shape[0]
    N = D.theta0.shape[0]
    m = D.order_phi.shape[0]
    (q, dq, e, de, s, dqr, ddqr, x, robust, sw, u, Y1, Y2, Yf, Phi, wb, wi, delta, stepped, PW, RW, r_dphi, r_ddphi, r_dd,
     PR) = control_views(W, nc, N, m, D.pmax)
    for a in range(nc):
        q[a] = q_full[D.joints[a]]
        dq[a] = dq_full[D.joints[a]]
    if D.lookahead > 0 and D.prediction == MODEL:  # the commands in flight through the design model (docs/method.md (L4))
        model_prediction_into(D.coef_param, D.coef_order, D.fric_col, D.dist_joint, D.dist_order, D.Ts, D.lookahead, fns, theta,
                              (0.0 if D.reexpand else count * D.Ts), sent, q, dq, Y1, Y2, PR)
    elif D.lookahead > 0:  # the delay-aware law: the state predicted to t + k Ts (docs/method.md (L1))
        h = D.lookahead * D.Ts
        for a in range(nc):
            q[a] = q[a] + h * dq[a] + (0.5 * h * h) * ddqd[a]
            dq[a] = dq[a] + h * ddqd[a]
    tracking_errors_into(q, dq, qd, dqd, ddqd, D.lam, e, de, s, dqr, ddqr)
    # tau_ = t - t0 (+ k Ts with lookahead: the polynomials evaluated when the torque applies, (L2));
    # a continuously re-expanded design is always at its own origin (docs/method.md (B1))
    tau_ = (0.0 if D.reexpand else count * D.Ts) + D.lookahead * D.Ts
    if D.feedforward:
        call5(fns[DM_REGRESSOR], qd, dqd, dqd, ddqd, Y1)
        Y2.fill(0.0)
        friction_regressor_into(dqd, dqd, Yf)
    else:
        call5(fns[DM_REGRESSOR], q, dq, dqr, ddqr, Y1)
        for a in range(nc):
            x[a] = dq[a] + dqr[a]
        call3(fns[DM_INERTIA], q, x, Y2)
        friction_regressor_into(dq, dqr if D.friction_sign_dqr else dq, Yf)
    # the elapsed window's bounds at the end of the held sample: the torque computed at tau_ acts until tau_ + Ts
    dphi, ddphi, dd = residues(D, tau_ + D.Ts, r_dphi, r_ddphi, r_dd)
    law_torque_into(s, Y1, Y2, Yf, theta, basis_into(tau_, D.pmax, wb), D.Kv, D.coef_param, D.coef_order, D.fric_col,
                    D.dist_joint, D.dist_order, dphi, ddphi, dd, D.boundary_layer, Phi, robust, sw, u)
    new = theta
    if D.adapts:
        if D.reexpand:  # every coefficient's gradient unweighted by tau_ over the sample (B2)
            for i in range(D.pmax):
                wi[i] = D.Ts
        else:
            basis_integral_into(tau_, tau_ + D.Ts, D.pmax, wi)
        law_increment_into(s, Y1, Y2, Yf, wi, D.gamma, D.coef_param, D.coef_order, D.fric_col, D.dist_joint, D.dist_order,
                           Phi, delta)
        if D.reexpand:
            reexpansion_drift(D, theta, delta)
        new = project_step_into(theta, delta, D.gamma_safe, D.centre, D.half_width, D.eps, D.q_exp, D.group, D.n_groups,
                                stepped, PW)
    count = count + 1
    if D.interval_samples > 0 and count >= D.interval_samples:
        interval_reset_into(D, new, theta_out, RW)
        count = 0
        t0 = t0 + D.interval
    else:
        for c in range(N):
            theta_out[c] = new[c]
    ok = True  # the step's result, checked before anything is written (docs/reliability.md "A step that is refused")
    for a in range(nc):
        ok = ok and abs(u[a]) <= TORQUE_BOUND  # false for a NaN too
    for c in range(N):
        ok = ok and math.isfinite(theta_out[c])
    if not ok:  # refused: tau_out, s_out, robust_out and the commands in flight untouched; count -1 says so
        return theta_out, -1, t0
    for a in range(tau_out.shape[0]):
        tau_out[a] = D.open_loop[a]
    for a in range(nc):
        tau_out[D.joints[a]] = u[a]
        s_out[a] = s[a]
        robust_out[a] = robust[a]
    if D.lookahead > 0 and D.prediction == MODEL:  # the commands in flight, oldest first
        for j in range(D.lookahead - 1):
            for a in range(nc):
                sent[j * nc + a] = sent[(j + 1) * nc + a]
        for a in range(nc):
            sent[(D.lookahead - 1) * nc + a] = u[a]
    return theta_out, count, t0


def solve_spd_into(A, b, out):
    """out = A^-1 b by Gaussian elimination without pivoting (A symmetric positive definite, a mass matrix), in place
    on ``A`` and ``b`` (export/law.c tva_solve_spd: the same operations)."""
    n = b.shape[0]
    for k in range(n):
        for i in range(k + 1, n):
            f = A[i, k] / A[k, k]
            for j in range(k, n):
                A[i, j] = A[i, j] - f * A[k, j]
            b[i] = b[i] - f * b[k]
    for i in range(n - 1, -1, -1):
        v = b[i]
        for j in range(i + 1, n):
            v -= A[i, j] * out[j]
        out[i] = v / A[i, i]


def model_acceleration_into(coef_param, coef_order, fric_col, dist_joint, dist_order, fns, theta, tau_, q, dq, u, Y1, Y2,
                            phi, dphi, zero, dh, rhs, Mh, out):
    """The design model's acceleration under the held command ``u``, with the current estimates at ``tau_`` (L4):
    ``M(q, phi_hat) ddq = u + d_hat - (C(q, dq) dq + g(q, phi_hat)) - M(q, dphi_hat/dt) dq - friction_hat(dq)``, into ``out``.

    ``M`` column by column from the inertia regressor, ``Y2(q, e_b) phi = M e_b``; ``C dq + g`` is ``Y1(q, dq, dq, 0) phi``."""
    nc = q.shape[0]
    m = phi.shape[0]
    for j in range(m):
        phi[j] = 0.0
        dphi[j] = 0.0
    for e in range(coef_param.shape[0]):
        i = coef_order[e]
        phi[coef_param[e]] += theta[e] * power(tau_, i)
        if i > 0:
            dphi[coef_param[e]] += i * theta[e] * power(tau_, i - 1)
    ncoef = coef_param.shape[0]
    base = ncoef + fric_col.shape[0]
    for a in range(nc):
        dh[a] = 0.0
        zero[a] = 0.0
    for e in range(dist_joint.shape[0]):
        dh[dist_joint[e]] += theta[base + e] * power(tau_, dist_order[e])
    call5(fns[DM_REGRESSOR], q, dq, dq, zero, Y1)
    call3(fns[DM_INERTIA], q, dq, Y2)
    for a in range(nc):
        v = u[a] + dh[a]
        for j in range(m):
            v -= Y1[a, j] * phi[j] + Y2[a, j] * dphi[j]
        rhs[a] = v
    for c in range(fric_col.shape[0]):  # the friction regressor's columns (models.base.friction_regressor), sgn(dq)
        col = fric_col[c]
        if col < nc:
            rhs[col] -= theta[ncoef + c] * dq[col]
        else:
            rhs[col - nc] -= theta[ncoef + c] * np.sign(dq[col - nc])
    for b in range(nc):
        zero[b] = 1.0
        call3(fns[DM_INERTIA], q, zero, Y2)
        zero[b] = 0.0
        for a in range(nc):
            v = 0.0
            for j in range(m):
                v += Y2[a, j] * phi[j]
            Mh[a, b] = v
    solve_spd_into(Mh, rhs, out)


def model_prediction_into(coef_param, coef_order, fric_col, dist_joint, dist_order, Ts, lookahead, fns, theta, tau0, sent, q,
                          dq, Y1, Y2, PR):
    """The state at ``t + lookahead Ts`` predicted through the design model (L4), in place on ``q``, ``dq``: one RK4
    step per sample (L6), each under the command sent for it (``sent``: the last ``lookahead`` commands, oldest
    first), the estimates of the current sample with their polynomials at ``tau0 +`` the stage's time (L5).
    ``PR``: work (:data:`tvadapt.engine._pack.PREDICT_WORK_ROWS` rows of nc, then 2 m + nc^2). The four stages are one
    loop (one call of the acceleration: the compiled law stays small)."""
    nc = q.shape[0]
    m = Y1.shape[1]
    q1 = PR[0:nc]
    V = matrix_view(PR[nc:5 * nc], 4, nc)  # the stages' velocities
    Acc = matrix_view(PR[5 * nc:9 * nc], 4, nc)  # and accelerations
    zero = PR[9 * nc:10 * nc]
    dh = PR[10 * nc:11 * nc]
    rhs = PR[11 * nc:12 * nc]
    o = PREDICT_WORK_ROWS * nc
    phi = PR[o:o + m]
    dphi = PR[o + m:o + 2 * m]
    Mh = matrix_view(PR[o + 2 * m:o + 2 * m + nc * nc], nc, nc)
    for j in range(lookahead):
        u = sent[j * nc:(j + 1) * nc]
        tj = tau0 + j * Ts
        for a in range(nc):
            q1[a] = q[a]
            V[0, a] = dq[a]
        for st in range(4):  # the stages at tj + (0, 1/2, 1/2, 1) Ts (L6)
            node = 0.0 if st == 0 else (1.0 if st == 3 else 0.5)
            model_acceleration_into(coef_param, coef_order, fric_col, dist_joint, dist_order, fns, theta, tj + node * Ts, q1, V[st],
                                    u, Y1, Y2, phi, dphi, zero, dh, rhs, Mh, Acc[st])
            if st < 3:
                hs = (1.0 if st == 2 else 0.5) * Ts
                for a in range(nc):
                    q1[a] = q[a] + hs * V[st, a]
                    V[st + 1, a] = dq[a] + hs * Acc[st, a]
        for a in range(nc):
            q[a] = q[a] + (Ts / 6.0) * (V[0, a] + 2.0 * V[1, a] + 2.0 * V[2, a] + V[3, a])
            dq[a] = dq[a] + (Ts / 6.0) * (Acc[0, a] + 2.0 * Acc[1, a] + 2.0 * Acc[2, a] + Acc[3, a])


def smootherstep(x, order):
    """The ramps' S(x) = 10x^3 - 15x^4 + 6x^5 (order 0) or its first or second derivative at x, by Horner from the
    highest power, the same operations as ``scenarios._signals._horner`` on ``_S_COEF[order]``."""
    if order == 0:
        return ((((6.0 * x + -15.0) * x + 10.0) * x + 0.0) * x + 0.0) * x + 0.0
    if order == 1:
        return (((30.0 * x + -60.0) * x + 30.0) * x + 0.0) * x + 0.0
    return ((120.0 * x + -180.0) * x + 60.0) * x + 0.0


def sine_values(offset, A, w, ph, r_start, r_dur, r_change, t, order, out):
    """``SineBank`` components at one time, sines and ramps (order 0, 1 or 2: the operations of ``SineBank.value``
    and ``SineBank.derivative``: the sines' sum, the offset, then the ramps' sum, lowest ramp first)."""
    shift = order * math.pi / 2
    ramps = False
    for a in range(r_change.shape[0]):
        for j in range(r_change.shape[1]):
            ramps = ramps or r_change[a, j] != 0.0
    for a in range(out.shape[0]):
        v = 0.0
        for j in range(A.shape[1]):
            v += A[a, j] * w[a, j] ** float(order) * math.sin(w[a, j] * t + ph[a, j] + shift)
        v = v + offset[a] if order == 0 else v
        if ramps:
            r = 0.0
            for j in range(r_change.shape[1]):
                c = r_change[a, j]
                if c == 0.0:
                    continue
                D = r_dur[a, j]
                if D == 0.0:  # a jump: its value from start on, no derivative
                    if order == 0 and t >= r_start[a, j]:
                        r += c
                    continue
                x = (t - r_start[a, j]) / D
                if order == 0:
                    r += c * (1.0 if x >= 1.0 else (smootherstep(x, 0) if x > 0.0 else 0.0))
                elif x > 0.0 and x < 1.0:
                    r += c * smootherstep(x, order) / D ** float(order)
            v = v + r
        out[a] = v


design_view = _generated("design_view", design_view_source())


def state_view(S, C, D):
    """The RealtimeState of ``engine.pack.flat_state`` for design ``D`` rebuilt from its buffers (views, no copy; the
    rows of engine.layout.REALTIME_STATE)."""
    theta, t0, qd, dqd, ddqd, s, robust, sent, theta_new, work = state_views(S, D.joints.shape[0], D.theta0.shape[0],
                                                                             D.order_phi.shape[0], D.pmax)
    return RealtimeState(theta, C, t0, qd, dqd, ddqd, s, robust, sent, theta_new, work)


def realtime_step_flat(F, I, S, C, t, q, dq, tau_out, fns, desired):
    """The controller's step on the flat buffers of ``engine.pack.flat_design`` / ``flat_state``: :func:`law_flat`,
    called through its handle ``fns[LAW]`` (compiled: the address of the law's C function, compiled once on its own).

    Eight arrays to unbox per call instead of ~47. ``desired``: (3, nc) rows qd, dqd, ddqd, or
    (0, 0): from the design's sines. Returns 1 after a step, 0 (state left) when ``t``, ``q``,
    ``dq`` or ``desired`` is not finite, 2 when ``q``, ``dq``, ``tau_out`` or ``desired`` has the wrong shape
    (checked here: the compiled code has no bounds checks), 3 when the step's result is refused (:func:`law_flat`). The one step: the real-time
    controller, the MuJoCo loop and the compiled loop all run it.
    """
    return call_law(fns[LAW], F, I, S, C, t, q, dq, tau_out, fns, desired)


def law_flat(F, I, S, C, t, q, dq, tau_out, fns, desired):
    """``Controller.step``: the desired trajectory at ``t``, then the law, on the flat buffers of
    ``engine.pack.flat_design`` / ``flat_state`` (what :func:`realtime_step_flat` calls; see there).

    ``desired``: the rows qd, dqd, ddqd at ``t + lookahead Ts`` (3, nc), or an empty array: then the
    trajectory is evaluated here from its sines and ramps. The state (``theta``, ``count``, ``t0``) and the work
    arrays are ``S`` and ``C`` (:func:`state_view`). Returns 1 after a step, 0 (the state left) when
    ``t``, ``q``, ``dq`` or ``desired`` is not finite, 2 when an array has the wrong shape, 3 (REFUSED_STEP: the state
    and ``tau_out`` left) when the step's torque would not be finite or exceed :data:`TORQUE_BOUND`, or its new
    estimates would not be finite (a finite but absurd measurement, docs/reliability.md).

    One function, not a call of a step on the named tuples: compiled, this body is the law's C function
    itself (``engine._build._law_c``), and each level of numba's IR inlining deep-copies the whole callee."""
    D = design_view(F, I)
    n = D.open_loop.shape[0]
    if q.shape[0] != n or dq.shape[0] != n or tau_out.shape[0] != n:
        return 2
    if S.shape[0] != realtime_state_size(D.joints.shape[0], D.theta0.shape[0], D.order_phi.shape[0], D.pmax) or C.shape[0] != 1:
        return 2  # the state's buffers against their table (engine.layout), once: the compiled code has no bounds checks
    if desired.shape[0] != 0 and (desired.shape[0] != 3 or desired.shape[1] != D.joints.shape[0]):
        return 2
    R = state_view(S, C, D)
    ok = math.isfinite(t)
    for a in range(q.shape[0]):
        ok = ok and math.isfinite(q[a]) and math.isfinite(dq[a])
    for r in range(desired.shape[0]):
        for a in range(desired.shape[1]):
            ok = ok and math.isfinite(desired[r, a])
    if not ok:
        return 0
    if desired.shape[0] == 0:
        td = t + D.lookahead * D.Ts  # the desired trajectory when the torque applies (lookahead, (L1))
        sine_values(D.des_offset, D.des_A, D.des_w, D.des_ph, D.des_r_start, D.des_r_dur, D.des_r_change, td, 0, R.qd)
        sine_values(D.des_offset, D.des_A, D.des_w, D.des_ph, D.des_r_start, D.des_r_dur, D.des_r_change, td, 1, R.dqd)
        sine_values(D.des_offset, D.des_A, D.des_w, D.des_ph, D.des_r_start, D.des_r_dur, D.des_r_change, td, 2, R.ddqd)
    else:
        for a in range(R.qd.shape[0]):
            R.qd[a] = desired[0, a]
            R.dqd[a] = desired[1, a]
            R.ddqd[a] = desired[2, a]
    theta, count, t0 = control_step_into(D, fns, R.work, R.sent, R.theta_new, R.theta, R.count[0], R.t0[0], R.qd, R.dqd, R.ddqd, q, dq,
                                         tau_out, R.s, R.robust)
    if count < 0:  # refused (control_step_into): theta, count and t0 left as they were
        return REFUSED_STEP
    for c in range(theta.shape[0]):
        R.theta[c] = theta[c]
    R.count[0] = count
    R.t0[0] = t0
    return 1


# --------------------------------------------------------------------------------------------
# the plant: (1) with friction, RK4 substeps under a held torque
# --------------------------------------------------------------------------------------------

def solve_small(M, b, out, L):
    """out = M^-1 b: closed form for n <= 3, Cholesky (M is symmetric positive definite) above, with ``L`` (n, n)
    as work space."""
    n = b.shape[0]
    if n == 1:
        out[0] = b[0] / M[0, 0]
    elif n == 2:
        det = M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
        out[0] = (M[1, 1] * b[0] - M[0, 1] * b[1]) / det
        out[1] = (M[0, 0] * b[1] - M[1, 0] * b[0]) / det
    elif n == 3:  # Cramer's rule with the cofactors, as tvadapt.scenarios._plant.solve_small
        c00 = M[1, 1] * M[2, 2] - M[1, 2] * M[2, 1]
        c01 = M[1, 2] * M[2, 0] - M[1, 0] * M[2, 2]
        c02 = M[1, 0] * M[2, 1] - M[1, 1] * M[2, 0]
        det = M[0, 0] * c00 + M[0, 1] * c01 + M[0, 2] * c02
        c10 = M[0, 2] * M[2, 1] - M[0, 1] * M[2, 2]
        c11 = M[0, 0] * M[2, 2] - M[0, 2] * M[2, 0]
        c12 = M[0, 1] * M[2, 0] - M[0, 0] * M[2, 1]
        c20 = M[0, 1] * M[1, 2] - M[0, 2] * M[1, 1]
        c21 = M[0, 2] * M[1, 0] - M[0, 0] * M[1, 2]
        c22 = M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
        out[0] = (c00 * b[0] + c10 * b[1] + c20 * b[2]) / det
        out[1] = (c01 * b[0] + c11 * b[1] + c21 * b[2]) / det
        out[2] = (c02 * b[0] + c12 * b[1] + c22 * b[2]) / det
    else:
        for i in range(n):
            for j in range(i + 1):
                v = M[i, j]
                for k in range(j):
                    v -= L[i, k] * L[j, k]
                L[i, j] = math.sqrt(v) if i == j else v / L[j, j]
        for i in range(n):
            v = b[i]
            for k in range(i):
                v -= L[i, k] * out[k]
            out[i] = v / L[i, i]
        for i in range(n - 1, -1, -1):
            v = out[i]
            for k in range(i + 1, n):
                v -= L[k, i] * out[k]
            out[i] = v / L[i, i]


def plant_acceleration(fns, q, dq, tau, sg, phi, dphi, rate, dist, friction, rhs, g, M, C, F, L, out):
    """ddq of (1): ``M ddq = tau + d - C dq - M(q, dphi) dq - g - fv dq - fc sgn(sg)``.

    ``rate``: False when dphi/dt is zero throughout (the term ``M(q, dphi) dq`` is then skipped);
    ``rhs``, ``g``, ``M``, ``C``, ``F``, ``L``: work arrays.
    """
    n = q.shape[0]
    call6(fns[PM_TERMS], q, dq, phi, M, C, g)  # the plant's M, C and g in one call
    for a in range(n):
        cd = 0.0
        for b in range(n):
            cd += C[a, b] * dq[b]
        rhs[a] = tau[a] + dist[a] - cd
    if rate:
        call3(fns[PM_MASS], q, dphi, F)
        for a in range(n):
            fd = 0.0
            for b in range(n):
                fd += F[a, b] * dq[b]
            rhs[a] = rhs[a] - fd
    for a in range(n):
        sgn = 1.0 if sg[a] > 0.0 else (-1.0 if sg[a] < 0.0 else 0.0)
        fr = friction[a] * dq[a] + friction[n + a] * sgn
        rhs[a] = rhs[a] - g[a] - fr
    solve_small(M, rhs, out, L)


def rk4_substep(fns, q, dq, tau, h, phi_tab, phi_step, dphi_tab, dphi_step, rate, dist_tab, dist_step, friction, row,
                q_new, dq_new, W, WM):
    """Advance (q, dq) by h under a held motor torque; Coulomb sign frozen at the substep's start.

    ``row``: the substep's rows in the signal tables (start, middle, end = row, row + 1, row + 2);
    ``W`` (11, n), ``WM`` (4 n n, four n-by-n matrices one after the other): work space.
    """
    n = q.shape[0]
    m = phi_tab.shape[1]
    nd = dist_tab.shape[1]
    r0, r1, r2 = row_view(phi_tab, row * phi_step, m), row_view(phi_tab, (row + 1) * phi_step, m), row_view(phi_tab, (row + 2) * phi_step, m)
    s0, s1, s2 = (row_view(dphi_tab, row * dphi_step, m), row_view(dphi_tab, (row + 1) * dphi_step, m),
                  row_view(dphi_tab, (row + 2) * dphi_step, m))
    d0, d1, d2 = (row_view(dist_tab, row * dist_step, nd), row_view(dist_tab, (row + 1) * dist_step, nd),
                  row_view(dist_tab, (row + 2) * dist_step, nd))
    sg, a1, a2, a3, a4, x = row_view(W, 0, n), row_view(W, 1, n), row_view(W, 2, n), row_view(W, 3, n), row_view(W, 4, n), row_view(W, 5, n)
    v2, v3, v4, rhs, g = row_view(W, 6, n), row_view(W, 7, n), row_view(W, 8, n), row_view(W, 9, n), row_view(W, 10, n)
    nn = n * n
    M, C = matrix_view(vector_view(WM, 0, nn), n, n), matrix_view(vector_view(WM, nn, nn), n, n)
    F, LW = matrix_view(vector_view(WM, 2 * nn, nn), n, n), matrix_view(vector_view(WM, 3 * nn, nn), n, n)
    for a in range(n):
        sg[a] = dq[a]
    plant_acceleration(fns, q, dq, tau, sg, r0, s0, rate, d0, friction, rhs, g, M, C, F, LW, a1)
    for a in range(n):
        v2[a] = dq[a] + 0.5 * h * a1[a]
        x[a] = q[a] + 0.5 * h * dq[a]
    plant_acceleration(fns, x, v2, tau, sg, r1, s1, rate, d1, friction, rhs, g, M, C, F, LW, a2)
    for a in range(n):
        v3[a] = dq[a] + 0.5 * h * a2[a]
        x[a] = q[a] + 0.5 * h * v2[a]
    plant_acceleration(fns, x, v3, tau, sg, r1, s1, rate, d1, friction, rhs, g, M, C, F, LW, a3)
    for a in range(n):
        v4[a] = dq[a] + h * a3[a]
        x[a] = q[a] + h * v3[a]
    plant_acceleration(fns, x, v4, tau, sg, r2, s2, rate, d2, friction, rhs, g, M, C, F, LW, a4)
    for a in range(n):
        q_new[a] = q[a] + (h / 6.0) * (dq[a] + 2.0 * v2[a] + 2.0 * v3[a] + v4[a])
        dq_new[a] = dq[a] + (h / 6.0) * (a1[a] + 2.0 * a2[a] + 2.0 * a3[a] + a4[a])


# --------------------------------------------------------------------------------------------
# the loop
# --------------------------------------------------------------------------------------------

def quantise_value(x, cpr):
    """A position read by an encoder with ``cpr`` counts per revolution (0 = ideal)."""
    if cpr <= 0:
        return x
    lsb = 2.0 * math.pi / cpr
    return np.rint(x / lsb) * lsb


def sense(L, k, q, dq, q_meas, dq_meas, q_prev, v_filt):
    """Sample k's measurement of the state (q, dq): quantised position with the position faults (noise,
    spikes), and the measured or the differenced and low-pass filtered velocity. ``q_prev`` (the last
    measured position) and ``v_filt`` (the filter's state) are updated. A stage of the sampled-data
    chain: the compiled loop and the MuJoCo loop both run it."""
    n = q.shape[0]
    Tc = L.Tc
    for j in range(n):
        x = quantise_value(q[j], L.cpr)
        if L.position_faults:
            x = x + L.noise[k, j] + L.spikes[k, j]
        q_meas[j] = x
    if L.diff_vel:
        if k > 0:
            for j in range(n):
                raw = (q_meas[j] - q_prev[j]) / Tc
                v_filt[j] = L.alpha * v_filt[j] + (1.0 - L.alpha) * raw
        for j in range(n):
            dq_meas[j] = v_filt[j]
    else:
        for j in range(n):
            dq_meas[j] = dq[j]
    for j in range(n):
        q_prev[j] = q_meas[j]


def actuate(L, k, tau_cmd, pending, head, tau_app):
    """Sample k's command ``tau_cmd`` to the torque applied over the next period, in place on ``tau_app`` (which
    holds the torque applied over the last one): delay by ``L.delay`` samples (``pending``, a ring of rows with
    its ``head``; the new head is returned), drop-out (the last applied torque held), saturation, slew rate.
    A stage of the sampled-data chain: the compiled loop and the MuJoCo loop both run it."""
    n = tau_cmd.shape[0]
    drop = L.dropout[k]
    for j in range(n):
        prev = tau_app[j]  # applied over the last period (0 before the first sample)
        if L.delay > 0:
            late = pending[head, j]
            pending[head, j] = tau_cmd[j]
        else:
            late = tau_cmd[j]
        v = prev if drop else late
        if L.limit.shape[0] > 0:
            lim = L.limit[j]
            if v < -lim:
                v = -lim
            elif v > lim:
                v = lim
        if L.rate_limit.shape[0] > 0:
            dmax = L.rate_limit[j] * L.Tc
            if v - prev > dmax:
                v = prev + dmax
            elif v - prev < -dmax:
                v = prev - dmax
        tau_app[j] = v
    if L.delay > 0:
        head = (head + 1) % L.delay
    return head


def torque_rate_reflex(L, tau_cmd, cmd_prev):
    """The robot's torque-rate reflex (``loop.torque_rate_limit``): the first joint whose commanded torque changed by
    more than its limit times Tc since the last command (``cmd_prev``; 0 before the first sample: the robot held
    none), or -1; ``cmd_prev`` then holds this command. A non-finite command is not a reflex (the loop reports it)."""
    hit = -1
    if L.torque_rate_limit.shape[0] > 0:
        for j in range(tau_cmd.shape[0]):
            if hit < 0 and abs(tau_cmd[j] - cmd_prev[j]) > L.torque_rate_limit[j] * L.Tc:
                hit = j
    for j in range(tau_cmd.shape[0]):
        cmd_prev[j] = tau_cmd[j]
    return hit


def state_status(L, q, dq):
    """OK, or why the state after a period ends the run: not finite, beyond the position or the velocity limit."""
    n = q.shape[0]
    for j in range(n):
        if not (math.isfinite(q[j]) and math.isfinite(dq[j])):
            return NONFINITE_STATE
    if L.position_limit.shape[0] > 0:
        for j in range(n):
            if abs(q[j]) > L.position_limit[j]:
                return POSITION_LIMIT
    if L.velocity_limit.shape[0] > 0:
        for j in range(n):
            if abs(dq[j]) > L.velocity_limit[j]:
                return VELOCITY_LIMIT
    return OK


def loop_work_size(n, nc, nphi_hat, delay):
    """Length of :func:`run_loop`'s float64 work arena for n plant joints, nc controlled, nphi_hat logged estimated
    parameters and a delay of ``delay`` samples (the layout is in run_loop)."""
    return 11 * n + 6 * nc + nphi_hat + max(delay, 1) * n + nc * nc + 11 * n + 4 * n * n


def run_loop(D, L, out, fns, F, I, S, C, arena):
    """The closed loop over ``L.N`` samples, logging into ``out``; returns (samples done, status).

    Per sample k (t = k Ts): sense (quantise, faults on the reading, differenced/filtered
    velocity), step the controller, the robot's torque-rate reflex, delay, drop-out, saturate, rate-limit, log,
    integrate the plant over Ts in ``L.nsub`` RK4 substeps, check the state. The state after the last
    integrated sample is left in ``out.q_end``, ``out.dq_end``.

    The controller is :func:`realtime_step_flat` on ``F, I`` (the design ``D`` flat,
    ``engine.pack.flat_design``) and ``S, C`` (its state, ``engine.pack.flat_state``, updated in
    place): compiled, one indirect call per sample of the law's own C function, so that the loop and
    the law compile apart (and at the same time, in two processes: docs/engine.md). ``arena``: every
    work array of the loop, :func:`loop_work_size` long (the kernel allocates nothing: compiled, it runs without
    numba's reference-counting runtime).
    """
    n = L.q0.shape[0]
    nc = D.joints.shape[0]
    N = D.theta0.shape[0]
    Tc = L.Tc
    nphi_hat = out.phi_hat.shape[1]
    ndelay = max(L.delay, 1)
    A = arena
    R = state_view(S, C, D)  # the law's state: estimates, interval count and start, s, robust term (updated by the law)
    theta = R.theta
    o = 0
    q, o = _take(A, o, n)
    dq, o = _take(A, o, n)
    q_next, o = _take(A, o, n)
    dq_next, o = _take(A, o, n)
    desired, o = _take(A, o, 3 * nc)
    desired = matrix_view(desired, 3, nc)
    q_meas, o = _take(A, o, n)
    dq_meas, o = _take(A, o, n)
    q_prev, o = _take(A, o, n)
    v_filt, o = _take(A, o, n)
    tau_cmd, o = _take(A, o, n)
    tau_app, o = _take(A, o, n)  # before the first sample the actuator holds 0
    cmd_prev, o = _take(A, o, n)  # the last command, for the torque-rate reflex (0 before the first)
    phi_hat, o = _take(A, o, nphi_hat)
    d_hat, o = _take(A, o, nc)
    pending, o = _take(A, o, ndelay * n)
    pending = pending.reshape((ndelay, n))
    head = 0
    nphi = out.phi_true.shape[1]
    qc, o = _take(A, o, nc)
    sv, o = _take(A, o, nc)
    Mc, o = _take(A, o, nc * nc)
    Mc = Mc.reshape((nc, nc))
    W, o = _take(A, o, 11 * n)
    W = W.reshape((11, n))
    WM, o = _take(A, o, 4 * n * n)
    if o != arena.shape[0]:  # the layout above and the arena's size must agree (compiled code has no bounds checks)
        raise RuntimeError("run_loop: the work arena's layout does not match its size")
    for j in range(n):
        q[j] = L.q0[j]
        dq[j] = L.dq0[j]
        v_filt[j] = L.dq0[j]
        cmd_prev[j] = 0.0
    for c in range(N):
        theta[c] = D.theta0[c]
    R.count[0] = 0
    R.t0[0] = 0.0
    rate = L.dphi_step > 0
    for i in range(L.dphi_tab.shape[0]):
        for j in range(L.dphi_tab.shape[1]):
            rate = rate or L.dphi_tab[i, j] != 0.0
    status = OK
    done = L.N
    for k in range(L.N):
        # --- sensing (t = k Tc) ---
        sense(L, k, q, dq, q_meas, dq_meas, q_prev, v_filt)
        # --- controller ---
        estimated_functions(D, theta, R.count[0] * Tc, phi_hat, d_hat)
        t0_before = R.t0[0]
        for c in range(theta.shape[0]):
            out.theta[k, c] = theta[c]
        kd = k + D.lookahead  # the tables run lookahead samples past N (engine.pack.loop_arrays)
        for a in range(nc):
            desired[0, a] = L.qd_tab[kd, a]
            desired[1, a] = L.dqd_tab[kd, a]
            desired[2, a] = L.ddqd_tab[kd, a]
        stepped = realtime_step_flat(F, I, S, C, k * Tc, q_meas, dq_meas, tau_cmd, fns, desired)
        if stepped != 1:
            for j in range(n):  # a measurement the law refuses (not finite): reported as a non-finite torque below,
                tau_cmd[j] = math.nan  # a step refused for its result (REFUSED_STEP) as REFUSED
        reflex = torque_rate_reflex(L, tau_cmd, cmd_prev)  # the robot checks the command as it receives it
        # --- actuator: delay, drop-out (hold the last applied torque), saturation, slew rate ---
        head = actuate(L, k, tau_cmd, pending, head, tau_app)
        # --- log the sample ---
        for j in range(n):
            out.q[k, j] = q[j]
            out.dq[k, j] = dq[j]
            out.q_meas[k, j] = q_meas[j]
            out.dq_meas[k, j] = dq_meas[j]
            out.tau[k, j] = tau_app[j]
            out.tau_cmd[k, j] = tau_cmd[j]
        for a in range(nc):
            out.s[k, a] = R.s[a]
            out.robust[k, a] = R.robust[a]
            out.d_hat[k, a] = d_hat[a]
        for i in range(phi_hat.shape[0]):
            out.phi_hat[k, i] = phi_hat[i]
        out.t0[k] = t0_before
        if L.view_mode > 0:
            row = 3 * k * L.nsub
            phi_t = row_view(L.phi_tab, row * L.phi_step, L.phi_tab.shape[1])
            d_t = row_view(L.dist_tab, row * L.dist_step, L.dist_tab.shape[1])
            if L.view_mode == 1:
                for i in range(nphi):
                    out.phi_true[k, i] = phi_t[i]
                for a in range(nc):
                    out.d_true[k, a] = d_t[a]
            else:
                inertia, dist = reduced_link1(q, dq, tau_app, phi_t, d_t, L.friction)
                out.phi_true[k, 0] = inertia
                out.d_true[k, 0] = dist
            for a in range(nc):
                qc[a] = q[D.joints[a]]
                e = qc[a] - L.qd_tab[k, a]
                sv[a] = (dq[D.joints[a]] - L.dqd_tab[k, a]) + D.lam[a] * e
            call3(fns[DM_MASS], qc, out.phi_true[k], Mc)
            M = Mc
            V = 0.0
            for b in range(nc):
                w = 0.0
                for a in range(nc):
                    w += (0.5 * sv[a]) * M[a, b]
                V += w * sv[b]
            out.V_kinetic[k] = V
        ok = True
        for j in range(n):
            ok = ok and math.isfinite(tau_app[j])
        for c in range(theta.shape[0]):
            ok = ok and math.isfinite(theta[c])
        if not ok:
            status = REFUSED if stepped == REFUSED_STEP else NONFINITE_TORQUE
            done = k + 1
            break
        if reflex >= 0:  # the robot stops: this sample's command is logged, the plant not advanced
            status = REFLEX
            done = k + 1
            break
        # --- the plant over one sample ---
        for i in range(L.nsub):
            rk4_substep(fns, q, dq, tau_app, L.h, L.phi_tab, L.phi_step, L.dphi_tab, L.dphi_step, rate, L.dist_tab, L.dist_step,
                        L.friction, 3 * (k * L.nsub + i), q_next, dq_next, W, WM)
            for j in range(n):
                q[j] = q_next[j]
                dq[j] = dq_next[j]
        for j in range(n):
            out.q_end[j] = q[j]
            out.dq_end[j] = dq[j]
        status = state_status(L, q, dq)
        if status != OK:
            done = k + 1
            break
    return done, status
