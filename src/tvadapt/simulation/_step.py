"""One sample of a controller run by Python: law (10) and the exact-ZOH update (15)-(17) through the engine's kernel.

:func:`step` is :func:`tvadapt.engine._kernel.control_step` run by Python, the same function the compiled loop runs
(the reference the compiled step is tested against).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..controllers._design import ControllerState, Design, sent_length


class StepInfo(NamedTuple):
    s: np.ndarray  # e_v per controlled joint
    e: np.ndarray
    robust: np.ndarray  # the robust term rho * sgn(s) subtracted
    tau_local: float  # the paper's tau = t - t0, the time since the interval's start (4), (8)


def desired_at(D: Design, t: float) -> np.ndarray:
    """The design's own desired trajectory as the step reads it at time ``t``: the rows q_d, dq_d, ddq_d (3, nc) of the
    controlled joints at ``t + lookahead Ts``, when the torque computed at ``t`` applies (docs/method.md (L1))."""
    td = t + D.lookahead * D.Ts
    return np.stack([D.desired.value(td), D.desired.derivative(td, 1), D.desired.derivative(td, 2)])


def step(D: Design, state: ControllerState, t: float, q_full, dq_full, desired=None):
    """One sample of law (10) and the exact-ZOH update of (15)-(17).

    Returns ``(tau, new_state, info)``; ``tau`` has one entry per plant joint. This is
    :func:`tvadapt.engine._kernel.control_step` run by Python, the same function the compiled
    loop runs. ``desired``: the rows q_d, dq_d, ddq_d (3, nc) of the controlled joints at ``t + lookahead Ts``
    (a planner's, checked by the caller), or None: the design's own trajectory (:func:`desired_at`).
    A step whose torque would not be finite or exceed ``kernel.TORQUE_BOUND``, or whose estimates would not be finite,
    raises ValueError (:func:`refused_message`) and changes nothing (docs/reliability.md).
    """
    from ..engine._build import engine_for
    from ..engine._pack import design_arrays

    K = engine_for(None, D.model, compiled=False)
    A = design_arrays(D)
    q = np.asarray(q_full, float)
    dq = np.asarray(dq_full, float)
    rows = desired_at(D, t) if desired is None else np.asarray(desired, float)
    qd, dqd, ddqd = np.ascontiguousarray(rows[0]), np.ascontiguousarray(rows[1]), np.ascontiguousarray(rows[2])
    nc = D.joints.shape[0]
    tau = np.empty(D.open_loop.shape[0])
    s = np.empty(nc)
    robust = np.empty(nc)
    tau_local = state.count * D.Ts
    sent = np.zeros(sent_length(D)) if state.sent is None else np.array(state.sent, dtype=float)
    if sent.shape[0] != sent_length(D):
        raise ValueError(f"ControllerState.sent: {sent_length(D)} commands in flight for this design, got {sent.shape[0]}")
    with np.errstate(over="ignore", invalid="ignore"):  # an absurd measurement overflows on the way: refused below
        theta, count, t0 = K.control_step(A, state.theta, state.count, state.t0, qd, dqd, ddqd, q, dq, tau, s, robust, sent)
    if count < 0:  # the kernel refused the step's result: ``state`` is left as it was
        raise ValueError(refused_message(t, q, dq))
    # the error now: against the trajectory at t (the planner's rows are for t + lookahead Ts: with them, against those)
    e = q[D.joints] - (qd if D.lookahead == 0 or desired is not None else D.desired.value(t))
    return tau, ControllerState(theta, int(count), float(t0), sent), StepInfo(s, e, robust, tau_local)


def refused_message(t, q, dq) -> str:
    """The one line of a refused step (``kernel.control_step``'s count -1, ``law_flat``'s 3): what was measured, the rule."""
    from ..engine._kernel import TORQUE_BOUND
    with np.printoptions(precision=4, threshold=12, edgeitems=3):
        return (f"step refused at t = {float(t):.6g} s: with q = {np.asarray(q)}, dq = {np.asarray(dq)} the law's torque would "
                f"not be finite or exceed {TORQUE_BOUND:.0e} in magnitude, or its new estimates would not be finite "
                "(docs/reliability.md); the controller's state is unchanged: check the measurement and step again")


def interval_reset(D: Design, theta: np.ndarray) -> np.ndarray:
    """The estimates at an interval boundary (docs/method.md; the paper leaves this open)."""
    from ..engine._build import engine_for
    from ..engine._pack import design_arrays

    return engine_for(None, D.model, compiled=False).interval_reset(design_arrays(D), theta)


def estimated_functions(D: Design, theta: np.ndarray, tau_local: float):
    """phi_hat(t) and d_hat(t): the estimated polynomials evaluated at the paper's tau = t - t0 (``tau_local``) (4), (8)."""
    from ..engine import _kernel as kernel
    from ..engine._pack import design_arrays

    phi_hat = np.zeros(D.order_phi.shape[0])
    d_hat = np.zeros(D.joints.shape[0])
    kernel.estimated_functions(design_arrays(D), np.asarray(theta, float), tau_local, phi_hat, d_hat)
    return phi_hat, d_hat
