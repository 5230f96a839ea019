"""Figures of merit of a run, each a pure function of the Result (formulas in the docstrings)."""

from __future__ import annotations

import numpy as np


def _lists(x) -> list:
    """Per-joint floats; a non-finite value (only in a diverged run) becomes None (JSON null)."""
    return [float(v) if np.isfinite(v) else None for v in np.atleast_1d(x)]


def estimates_within_sets(result) -> bool:
    """Every adapting estimate group has P(theta_hat) <= 1 (13) at every sample."""
    D = result.design
    if not D.adapts:
        return True
    return bool(np.all(group_P(result) <= 1.0 + 1e-12))


def group_P(result) -> np.ndarray:
    """P (13) of each projection group at each sample: shape (N, n_groups)."""
    D = result.design
    G = len(D.group_names)
    out = np.zeros((result.t.shape[0], G))
    for g in range(G):
        idx = D.group == g
        out[:, g] = projection_values(result.theta[:, idx], D.centre[idx], D.half_width[idx], D.eps[g], D.q_exp[g])
    return out


def projection_values(theta, centre, half_width, eps, q) -> np.ndarray:
    """:func:`tvadapt.equations._projection.projection_function` of every row of ``theta`` (n_samples, m) at once.

    The same evaluation, ``umax^q sum (|u_j|/umax)^q`` (inf when ``umax^q`` would overflow), vectorised over the
    samples (tests/test_metrics_vector.py compares it with the function, row by row).
    """
    u = np.abs((theta - centre) / half_width)
    umax = u.max(axis=1) if u.shape[1] else np.zeros(u.shape[0])
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        s = ((u / umax[:, None]) ** q).sum(axis=1)
        P = (2.0 / eps) * (umax**q * s - 1.0 + eps)
        P = np.where(q * np.log(umax) > 700.0, np.inf, P)
    return np.where(umax == 0.0, (2.0 / eps) * (eps - 1.0), P)


def saturated_fraction(result) -> np.ndarray:
    """Per plant joint: the fraction of samples whose command |tau_cmd| exceeds loop.torque_limit (zeros without a limit)."""
    lim = result.scenario.loop.torque_limit
    n = result.tau_cmd.shape[1]
    if not lim or result.tau_cmd.shape[0] == 0:
        return np.zeros(n)
    return (np.abs(result.tau_cmd) > np.asarray(lim, float)).mean(axis=0)


def estimate_excursion(result) -> dict:
    """Per projection group: max over the run and the group's entries of |theta_hat - centre| / half_width.

    1 = an estimate at the edge of its set along its own axis (the set P <= 1 (13) reaches
    (1 - eps/2)^(1/q) of the half-width there, 0.994 for eps = 0.1, q = 8); a group stuck near 1 is
    the drift the projection stops. Only entries that adapt and have a set (not the bias-rate's
    unbounded rate l1, not the fixed estimates of robust and pd-ff); ``{}`` when there are none.
    """
    from ..controllers._build import WIDE
    D = result.design
    out = {}
    for g, name in enumerate(D.group_names):
        idx = (D.group == g) & (D.gamma > 0) & (D.half_width < WIDE)
        if not idx.any() or result.theta.shape[0] == 0:
            continue
        u = np.abs(result.theta[:, idx] - D.centre[idx]) / D.half_width[idx]
        v = float(u.max())
        out[name] = v if np.isfinite(v) else None
    return out


def lyapunov_jumps(result) -> np.ndarray:
    """V(after) - V(before) at each interval boundary (where t0 changes)."""
    if result.V is None or result.V.shape[0] < 2:
        return np.zeros(0)
    b = np.flatnonzero(np.diff(result.t0) > 0) + 1
    return result.V[b] - result.V[b - 1]


def compute_metrics(result) -> dict:
    """The metrics.json of a run.

    peak/rms error: max|e| and sqrt(mean e^2) per controlled joint, whole run and for
    t >= settle_time; torque: max|tau| and rms per plant joint (applied torque);
    torque_variation_per_s: sum_k |tau_{k+1} - tau_k| / duration at the control rate, the
    chattering figure; peak_robust_term: max |rho sgn(s)|; estimates_within_sets: P <= 1 always.
    peak_torque_command and saturated_fraction: the controller's command before the actuator
    (delay, saturation, slew limit), max|tau_cmd| and the fraction of samples with |tau_cmd| above
    ``loop.torque_limit`` (0 without a limit). The plant clips at the limit, so ``peak_torque``
    cannot show that a command saturated; these two can (the tuner's torque constraint).
    estimate_excursion: per projection group, max |theta_hat - centre| / half_width
    (:func:`estimate_excursion`), and estimate_excursion_max, the largest of them.
    """
    sc = result.scenario
    e = result.e
    settle = sc.loop.settle_time
    m = result.t >= settle
    dur = max(result.t[-1] - result.t[0], result.design.Ts) if result.t.shape[0] > 1 else result.design.Ts
    tv = np.abs(np.diff(result.tau, axis=0)).sum(axis=0) / dur
    out = {
        "scenario": sc.name,
        "controller": result.controller,
        "status": result.status,
        "complete": bool(result.complete),
        "peak_error": _lists(np.abs(e).max(axis=0)),
        "rms_error": _lists(np.sqrt((e**2).mean(axis=0))),
        "peak_error_settled": _lists(np.abs(e[m]).max(axis=0)) if m.any() else None,
        "rms_error_settled": _lists(np.sqrt((e[m] ** 2).mean(axis=0))) if m.any() else None,
        "settle_time": float(settle),
        "peak_torque": _lists(np.abs(result.tau).max(axis=0)),
        "rms_torque": _lists(np.sqrt((result.tau**2).mean(axis=0))),
        "torque_variation_per_s": _lists(tv),
        "peak_torque_command": _lists(np.abs(result.tau_cmd).max(axis=0)),
        "saturated_fraction": _lists(saturated_fraction(result)),
        "peak_robust_term": _lists(np.abs(result.robust).max(axis=0)),
        "estimates_within_sets": estimates_within_sets(result),
    }
    exc = estimate_excursion(result)
    out["estimate_excursion"] = exc
    vals = [v for v in exc.values() if v is not None]
    out["estimate_excursion_max"] = max(vals) if vals and len(vals) == len(exc) else None
    if result.V is not None and np.all(np.isfinite(result.V)):
        jumps = lyapunov_jumps(result)
        out["lyapunov"] = {
            "V_initial": float(result.V[0]),
            "V_final": float(result.V[-1]),
            "V_max": float(result.V.max()),
            "boundaries": int(jumps.shape[0]),
            "largest_jump": float(jumps.max()) if jumps.size else 0.0,
            "positive_jump_fraction": float((jumps > 0).mean()) if jumps.size else 0.0,
        }
    return out
