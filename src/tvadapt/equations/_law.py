"""The one numerical core behind every controller: law (10) with estimation laws (15)-(17).

All controllers in tvadapt are this law with different data (see :mod:`.factory`):

    tau = -Kv s + Phi(tau_) theta_hat - rho(q, dq, dqr) * sgn(s)                         (10)
    d theta_hat / dt = Proj(-Gamma Phi(tau_)^T s)                                        (15)-(17)

with ``s = de + Lambda e``, ``dqr = dqd - Lambda e``, ``ddqr = ddqd - Lambda de``, ``tau_ = t - t0``,
and the *design regressor* ``Phi`` gathering, column by column, one estimated coefficient each:

* a Taylor coefficient ``k_{i,j}`` of parameter ``phi_j`` (order ``i < p_j``): column
  ``W_i = tau_^i Y1[:, j] + (i/2) tau_^(i-1) Y2[:, j]`` (docs/corrections.md; ``W_0 = Y1``),
  with ``Y1 = Y1(q, dq, dqr, ddqr)`` and ``Y2 = Y2(q, dq + dqr)`` (the paper's garbled
  ``Y1(q, dq, ddqr, ddqr)`` and ``Y2(q, dq + ddqr)`` read this way, docs/corrections.md);
* a friction coefficient: column of ``Yf(dq, sgn(dqr or dq))``;
* a disturbance coefficient ``l_{j}`` of joint a: column ``-tau_^j e_a`` so that
  ``-Gamma Phi^T s`` is the ``+Gamma tau_^j s`` of (17).

The robust term (10) is taken component-wise, a tighter valid form of the paper's norms:
``rho_a = sum_j |Y1_aj| dphi_j + 1/2 sum_j |Y2_aj| ddphi_j + dd_a`` where dphi, ddphi, dd bound
``|delta_phi|`` (5), ``|d delta_phi/dt|`` (7), ``|delta_d|`` (9). Then
``s^T(Y1 delta_phi + 1/2 Y2 d delta_phi - delta_d) <= sum_a rho_a |s_a|``, which is what
the proof of Theorem 4.1 needs.

Under zero-order hold ``s``, ``Y1``, ``Y2`` are constant over a sample, so the update is
integrated exactly: the powers ``tau_^i`` in Phi are replaced by ``int tau_^i dt`` over the
sample (docs/method.md: with T = Ts every sample falls at tau_ = 0 and an Euler step would never
adapt ``l_1``). The same function builds Phi for both, from a vector of weights.

Everything here is a plain function of floats and arrays.
"""

from __future__ import annotations

import numpy as np


def tracking_errors(q, dq, qd, dqd, ddqd, lam):
    """e, de, s = de + Lambda e, dqr = dqd - Lambda e, ddqr = ddqd - Lambda de (Section 4)."""
    n = q.shape[0]
    return tracking_errors_into(q, dq, qd, dqd, ddqd, lam, np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n))


def tracking_errors_into(q, dq, qd, dqd, ddqd, lam, e, de, s, dqr, ddqr):
    """:func:`tracking_errors` into the five given vectors (the same operations, element by element)."""
    for a in range(q.shape[0]):
        e[a] = q[a] - qd[a]
        de[a] = dq[a] - dqd[a]
        s[a] = de[a] + lam[a] * e[a]
        dqr[a] = dqd[a] - lam[a] * e[a]
        ddqr[a] = ddqd[a] - lam[a] * de[a]
    return e, de, s, dqr, ddqr


def design_regressor(Y1, Y2, Yf, w, coef_param, coef_order, fric_col, dist_joint, dist_order, out):
    """Fill ``out`` (n x N) with Phi for power weights ``w`` (w[i] stands for tau_^i).

    ``w`` is ``basis(tau_)`` for the control law, ``basis_integral`` over a sample for the
    update. Entries are laid out: Taylor coefficients, then friction, then disturbance.
    """
    n = out.shape[0]
    for a in range(n):  # zeros, element by element (numba's slice assignment is a general broadcast loop)
        for c in range(out.shape[1]):
            out[a, c] = 0.0
    col = 0
    for e in range(coef_param.shape[0]):
        j = coef_param[e]
        i = coef_order[e]
        for a in range(n):
            v = w[i] * Y1[a, j]
            if i >= 1:
                v += 0.5 * i * w[i - 1] * Y2[a, j]
            out[a, col] = v
        col += 1
    for e in range(fric_col.shape[0]):
        c = fric_col[e]
        for a in range(n):
            out[a, col] = w[0] * Yf[a, c]
        col += 1
    for e in range(dist_joint.shape[0]):
        out[dist_joint[e], col] = -w[dist_order[e]]
        col += 1
    return out


def robust_gain(Y1, Y2, dphi, ddphi, dd, out):
    """rho_a = sum_j |Y1_aj| dphi_j + 1/2 sum_j |Y2_aj| ddphi_j + dd_a (robust term of (10))."""
    n, m = Y1.shape
    for a in range(n):
        r = dd[a]
        for j in range(m):
            r += abs(Y1[a, j]) * dphi[j] + 0.5 * abs(Y2[a, j]) * ddphi[j]
        out[a] = r
    return out


def switching(s, boundary_layer, out):
    """sgn(s) component-wise, or the saturation s/width clipped to [-1, 1] with a boundary layer."""
    for a in range(s.shape[0]):
        if boundary_layer > 0.0:
            v = s[a] / boundary_layer
            out[a] = 1.0 if v > 1.0 else (-1.0 if v < -1.0 else v)
        else:
            out[a] = 1.0 if s[a] > 0.0 else (-1.0 if s[a] < 0.0 else 0.0)
    return out


def law_torque(s, Y1, Y2, Yf, theta, w, Kv, coef_param, coef_order, fric_col, dist_joint, dist_order,
               dphi, ddphi, dd, boundary_layer, Phi):
    """Law (10): ``u = -Kv s + Phi(w) theta - rho * sgn(s)``; returns (u, robust term).

    ``w = basis(t - t0)``; ``Phi`` (n x N) is work space and holds Phi(w) on return.
    """
    n = s.shape[0]
    return law_torque_into(s, Y1, Y2, Yf, theta, w, Kv, coef_param, coef_order, fric_col, dist_joint, dist_order,
                           dphi, ddphi, dd, boundary_layer, Phi, np.empty(n), np.empty(n), np.empty(n))


def law_torque_into(s, Y1, Y2, Yf, theta, w, Kv, coef_param, coef_order, fric_col, dist_joint, dist_order,
                    dphi, ddphi, dd, boundary_layer, Phi, robust, sw, u):
    """:func:`law_torque` into ``u`` and ``robust`` (length n), ``sw`` (length n) work space."""
    n = s.shape[0]
    design_regressor(Y1, Y2, Yf, w, coef_param, coef_order, fric_col, dist_joint, dist_order, Phi)
    robust_gain(Y1, Y2, dphi, ddphi, dd, robust)
    switching(s, boundary_layer, sw)
    for a in range(n):
        robust[a] *= sw[a]
        v = -Kv[a] * s[a] - robust[a]
        for c in range(theta.shape[0]):
            v += Phi[a, c] * theta[c]
        u[a] = v
    return u, robust


def law_increment(s, Y1, Y2, Yf, w_int, gamma, coef_param, coef_order, fric_col, dist_joint, dist_order, Phi):
    """(15)-(17) over one zero-order-hold sample: ``delta = -Gamma (int Phi dt)^T s``.

    ``w_int = basis_integral(t - t0, t - t0 + Ts)``; the projection is applied by the caller.
    """
    return law_increment_into(s, Y1, Y2, Yf, w_int, gamma, coef_param, coef_order, fric_col, dist_joint, dist_order, Phi,
                              np.empty(gamma.shape[0]))


def law_increment_into(s, Y1, Y2, Yf, w_int, gamma, coef_param, coef_order, fric_col, dist_joint, dist_order, Phi, delta):
    """:func:`law_increment` into ``delta`` (length N)."""
    design_regressor(Y1, Y2, Yf, w_int, coef_param, coef_order, fric_col, dist_joint, dist_order, Phi)
    N = gamma.shape[0]
    for c in range(N):
        v = 0.0
        for a in range(s.shape[0]):
            v += Phi[a, c] * s[a]
        delta[c] = -gamma[c] * v
    return delta
