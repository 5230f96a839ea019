"""The declared derivative bounds c_p and c_r against the realised derivatives along a run.

The robust term's residue bounds (5), (7), (9) rest on ``c_p >= sup|phi^(p)|`` and ``c_r >= sup|d^(r)|``. When the
true parameters and disturbance are known signals the controller computes them; when they come out of the run (a
reduced design model, as the two-link twin's I(t) and d(t) from link 2's motion) the scenario declares them and
nothing checks them before the run. After the run the logged true signals are known at the control rate, and the
``p``-th divided difference of samples ``Ts`` apart equals ``f^(p)`` at some point between them (the mean value
theorem for divided differences), so its largest magnitude is a lower bound of ``sup|f^(p)|``: a declared bound
below it is certainly exceeded, and the run warns.

The first logged sample (t = 0) is left out: it is the scenario's initial state, where a quantity with a sgn(dq) of
a joint starting at rest (the two-link twin's d(t) holds link 2's Coulomb friction) takes sgn(0) = 0 while every
later instant has the sign of the motion; the signal of the run is the one from t = 0+ on.
"""

from __future__ import annotations

import warnings

import numpy as np

from .._errors import BoundExceededWarning

__all__ = ["realised_sup", "warn_exceeded_bounds"]


def realised_sup(x: np.ndarray, order: int, Ts: float) -> float:
    """max |p-th divided difference| of samples Ts apart after the first: a lower bound of sup|x^(p)| over
    (0, duration] (p = ``order``)."""
    x = np.asarray(x, float)[1:]  # from t = 0+ (module docstring)
    if order < 1 or x.shape[0] <= order:
        return float(np.max(np.abs(x))) if order == 0 and x.size else 0.0
    d = np.diff(x, n=order) / Ts ** order
    d = d[np.isfinite(d)]
    return float(np.max(np.abs(d))) if d.size else 0.0


def warn_exceeded_bounds(D, phi_true, d_true, where: str = "controllers") -> list[str]:
    """Warn (one line each) where a declared c_p (``derivative_bound``) or c_r (``disturbance_derivative_bound``) is
    below the realised sup along the run; returns the messages. Entries with no bound (0) are skipped."""
    messages = []
    names = D.model.parameter_names
    for j in range(D.order_phi.shape[0]):
        c, p = float(D.c_phi[j]), int(D.order_phi[j])
        if c > 0 and phi_true is not None and p >= 1:
            got = realised_sup(phi_true[:, j], p, D.Ts)
            if got > c:
                name = names[j]
                messages.append(f"{where}.{D.name}: derivative_bound.{name} = {c:g} is exceeded along the run: "
                                f"sup|d^{p} {name}/dt^{p}| >= {got:.4g}; the robust term's residue bounds (5), (7) do not hold")
    r = int(D.order_d)
    for a in range(D.c_d.shape[0]):
        c = float(D.c_d[a])
        if c > 0 and d_true is not None and r >= 1:
            got = realised_sup(d_true[:, a], r, D.Ts)
            if got > c:
                messages.append(f"{where}.{D.name}: disturbance_derivative_bound[{a}] = {c:g} is exceeded along the run: "
                                f"sup|d^({r})| >= {got:.4g}; the robust term's residue bound (9) does not hold")
    for msg in messages:
        warnings.warn(msg, BoundExceededWarning, stacklevel=3)
    return messages
