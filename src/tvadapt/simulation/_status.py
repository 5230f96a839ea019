"""Why a run stopped early: the kernel's state codes as one-line messages with the time and the values."""

from __future__ import annotations

import numpy as np

from ..engine import _kernel as kernel


def reflex_message(done: int, Tc: float, tau_cmd, limit) -> str:
    """Why the torque-rate reflex stopped a run at sample ``done - 1`` (``tau_cmd``: the commands logged up to it,
    ``limit``: loop.torque_rate_limit per joint): the first joint over its limit, the time and the rate, as
    kernel.torque_rate_reflex found it (the command before the first sample is 0)."""
    cmd = np.asarray(tau_cmd[done - 1], float)
    prev = np.asarray(tau_cmd[done - 2], float) if done >= 2 else np.zeros_like(cmd)
    rate = np.abs(cmd - prev) / Tc
    limit = np.asarray(limit, float)
    j = int(np.argmax(np.abs(cmd - prev) > limit * Tc))
    return (f"torque-rate reflex at t = {(done - 1) * Tc:.6g} s: joint {j}'s commanded torque changed at {rate[j]:.4g} N m/s, "
            f"over loop.torque_rate_limit = {limit[j]:.4g} N m/s (the robot stops)")


def state_message(code: int, done: int, Tc: float, q, dq, LA) -> str:
    """Why the state after sample ``done - 1`` ended the run (a ``kernel.state_status`` code), with the time and values."""
    t = done * Tc
    if code == kernel.NONFINITE_STATE:
        return f"non-finite state at t = {t:.6g} s: q = {q}, dq = {dq}"
    if code == kernel.POSITION_LIMIT:
        return f"position beyond loop.position_limit = {LA.position_limit} rad at t = {t:.6g} s: q = {q}"
    return f"velocity beyond loop.velocity_limit = {LA.velocity_limit} rad/s at t = {t:.6g} s: dq = {dq}"


def refused_message(t: float, q_meas, dq_meas) -> str:
    """Why the controller ended a run at time ``t``: it refused its step (``kernel.REFUSED``: the torque would not be
    finite or exceed ``kernel.TORQUE_BOUND``, or the new estimates would not be finite), with the measurement."""
    with np.printoptions(precision=4, threshold=12, edgeitems=3):
        return (f"the controller refused its step at t = {t:.6g} s (a torque beyond +-{kernel.TORQUE_BOUND:.0e} or not "
                f"finite, or an estimate not finite; no command sent): measured q = {np.asarray(q_meas)}, "
                f"dq = {np.asarray(dq_meas)}")
