"""The Lyapunov function (18) along a run, with the true Taylor coefficients of each interval.

    V = 1/2 s^T M(q, phi) s + 1/2 sum_e (theta_hat_e - theta_e)^2 / gamma_e              (18)

over the entries that adapt (gamma_e > 0), where theta_e is the true coefficient for the
interval that the sample lies in: ``k_{i,j} = phi_j^(i)(t0) / i!``, ``l_{j,a} = d_a^(j)(t0) / j!``
(4), (8), the true friction coefficients for friction entries. V may jump at interval boundaries
(the true coefficients change there; docs/method.md). Where the plant's signals are known in closed form
the derivatives are exact; for the reduced two-link model they are finite differences of the
logged true I(t), d(t) (second-order central, at the control rate).
"""

from __future__ import annotations

import math

import numpy as np


def true_coefficients(D, plant, times, t0s, log=None) -> np.ndarray:
    """theta_true for intervals starting at ``t0s`` (len(t0s), n_theta).

    Exact derivatives when the design model is the plant's; otherwise finite differences of the
    logged ``phi_true``/``d_true`` series (``times`` at the control rate, ``log`` required).
    """
    theta = np.tile(D.theta0, (t0s.shape[0], 1))  # non-adapting entries: irrelevant (gamma = 0)
    for e, vals in true_columns(D, plant, t0s, log):
        theta[:, e] = vals
    return theta


def true_columns(D, plant, t0s, log=None):
    """The columns of :func:`true_coefficients` that it computes, as ``(entry, values)``, one at a time (a column is
    a vector of the run's length, the whole table one of ``n_theta`` times that)."""
    n_samples = t0s.shape[0]
    same = plant.model.name == D.model.name and D.joints.shape[0] == plant.n
    idx0 = np.clip(np.rint(t0s / D.Ts).astype(int), 0, n_samples - 1)

    done: dict = {}  # (series, column) -> its derivatives so far: each order once

    def series_derivative(key, col, order):
        ds = done.setdefault((key, col), [log[key][:, col]])
        while len(ds) <= order:
            x = ds[-1]
            ds.append(np.gradient(x, D.Ts, edge_order=2) if x.shape[0] > 2 else np.zeros_like(x))
        return ds[order]

    for e in range(D.coef_param.shape[0]):
        j, i = D.coef_param[e], D.coef_order[e]
        if same:
            vals = plant.phi.values(t0s, i)[:, j]
        else:
            vals = series_derivative("phi_true", j, i)[idx0]
        yield e, vals / math.factorial(i)
    base = D.coef_param.shape[0]
    fr = np.concatenate([plant.friction[: plant.n][D.joints], plant.friction[plant.n:][D.joints]])
    for e, c in enumerate(D.fric_col):
        yield base + e, np.full(n_samples, fr[c])
    base += D.fric_col.shape[0]
    for e in range(D.dist_joint.shape[0]):
        a, j = D.dist_joint[e], D.dist_order[e]
        if same:
            vals = plant.dist.values(t0s, j)[:, a]
        else:
            vals = series_derivative("d_true", a, j)[idx0]
        yield base + e, vals / math.factorial(j)


def lyapunov_function(D, plant, times, t0s, log, kinetic=None) -> np.ndarray:
    """V (18) per sample; ``kinetic``, if given, is its first term already computed (the compiled loop logs it)."""
    if kinetic is not None:
        V = np.array(kinetic, float)
    else:
        q = log["q"][:, D.joints]
        dq = log["dq"][:, D.joints]
        e = q - log["qd"]
        s = (dq - log["dqd"]) + D.lam * e  # the true e_v, from the true state
        V = np.empty(times.shape[0])
        for k in range(times.shape[0]):
            M = D.model.mass_matrix(q[k], log["phi_true"][k])
            V[k] = 0.5 * s[k] @ M @ s[k]
    if D.adapts:  # column by column: no table of the run's length times n_theta (each a fresh block of pages)
        for e, vals in true_columns(D, plant, t0s, log):
            if D.gamma[e] > 0:
                err = log["theta"][:, e] - vals
                V += (0.5 / D.gamma_safe[e]) * (err * err)
    return V
