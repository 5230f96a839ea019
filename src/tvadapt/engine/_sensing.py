"""What the controller sees and what the motor does: quantised positions, estimated velocities,
computation delay and torque saturation. Plain functions with their state passed explicitly."""

from __future__ import annotations

import math

import numpy as np


def quantise(q, counts_per_rev: int):
    """Position read by an encoder/resolver with ``counts_per_rev`` counts (0 = ideal)."""
    if counts_per_rev <= 0:
        return np.array(q, float)
    lsb = 2.0 * math.pi / counts_per_rev
    return np.round(np.asarray(q) / lsb) * lsb


def lowpass_coefficient(cutoff_hz: float, Ts: float) -> float:
    """alpha of ``v <- alpha v + (1 - alpha) v_raw``: exact discretisation of a first-order lag."""
    return 0.0 if cutoff_hz <= 0.0 else math.exp(-2.0 * math.pi * cutoff_hz * Ts)


def velocity_estimate(q_meas, q_prev, v_prev, Ts: float, alpha: float):
    """Backward difference of measured positions, then the first-order low-pass."""
    raw = (q_meas - q_prev) / Ts
    return alpha * v_prev + (1.0 - alpha) * raw


def saturate(tau, limit):
    """Clip each joint's torque to ``+-limit`` (an empty limit means none)."""
    if limit is None or len(limit) == 0:
        return tau
    return np.clip(tau, -limit, limit)
