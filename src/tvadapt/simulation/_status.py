"""Why a run stopped early: the kernel's state codes as one-line messages with the time and the values."""

from __future__ import annotations

from ..engine import _kernel as kernel


def state_message(code: int, done: int, Tc: float, q, dq, LA) -> str:
    """Why the state after sample ``done - 1`` ended the run (a ``kernel.state_status`` code), with the time and values."""
    t = done * Tc
    if code == kernel.NONFINITE_STATE:
        return f"non-finite state at t = {t:.6g} s: q = {q}, dq = {dq}"
    if code == kernel.POSITION_LIMIT:
        return f"position beyond loop.position_limit = {LA.position_limit} rad at t = {t:.6g} s: q = {q}"
    return f"velocity beyond loop.velocity_limit = {LA.velocity_limit} rad/s at t = {t:.6g} s: dq = {dq}"
