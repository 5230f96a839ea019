"""The fault options of ``[loop]``: sensor noise and spikes, lost commands, slew-rate and state
limits. All random draws are made here, before the loop, from ``numpy.random.default_rng(seed)``
streams (one independent stream per kind, so switching one fault on does not change another's
draws): a run is bitwise reproducible and the compiled and Python loops see the same faults.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .._errors import ScenarioError


class FaultTables(NamedTuple):
    position_faults: bool
    noise: np.ndarray  # (N, n) added to each measured position
    spikes: np.ndarray  # (N, n) outliers of +-spike_size
    dropout: np.ndarray  # (N,) True: the sample's new command is lost
    rate_limit: np.ndarray  # per joint, N m/s; empty = none
    position_limit: np.ndarray  # per joint, rad; empty = none
    velocity_limit: np.ndarray  # per joint, rad/s; empty = none
    torque_rate_limit: np.ndarray  # per joint, N m/s; empty = none (the reflex: kernel.torque_rate_reflex)


def _per_joint(values, n: int, key: str, unit: str) -> np.ndarray:
    """A per-joint limit: empty (off), one value for every joint, or one per joint; each > 0."""
    v = np.asarray(values, float)
    if v.size == 0:
        return np.zeros(0)
    if v.size == 1:
        v = np.full(n, float(v[0]))
    if v.shape != (n,) or not np.all(v > 0) or not np.all(np.isfinite(v)):
        raise ScenarioError(f"loop.{key}: needs one value > 0 ({unit}) for every joint or {n} values (one per plant joint), got {list(values)}")
    return v


def _probability(p: float, key: str, upper_open: bool = False) -> float:
    if not (math.isfinite(p) and 0.0 <= p and (p < 1.0 if upper_open else p <= 1.0)):
        allowed = "0 <= p < 1" if upper_open else "0 <= p <= 1"
        raise ScenarioError(f"loop.{key}: must be a probability per sample, {allowed}, got {p}")
    return float(p)


def check_faults(L, n: int) -> None:
    """Validate the fault keys of ``[loop]`` for a plant with ``n`` joints (one-line errors)."""
    fault_tables(L, 0, n, False, seed=0)


def fault_tables(scenario_or_loop, N: int, n: int, continuous: bool, seed: int | None = None) -> FaultTables:
    """Validate the fault keys and draw the random faults of an ``N``-sample run."""
    L = getattr(scenario_or_loop, "loop", scenario_or_loop)
    seed = getattr(scenario_or_loop, "seed", 0) if seed is None else seed
    noise_std = float(L.position_noise)
    if not (math.isfinite(noise_std) and noise_std >= 0):
        raise ScenarioError(f"loop.position_noise: must be >= 0 (rad, standard deviation), got {noise_std}")
    p_spike = _probability(L.spike_probability, "spike_probability")
    size = float(L.spike_size)
    if not (math.isfinite(size) and size >= 0):
        raise ScenarioError(f"loop.spike_size: must be >= 0 (rad), got {size}")
    if p_spike > 0 and size == 0:
        raise ScenarioError("loop.spike_size: must be > 0 (rad) when loop.spike_probability > 0")
    p_drop = _probability(L.dropout_probability, "dropout_probability", upper_open=True)
    rate = _per_joint(L.rate_limit, n, "rate_limit", "N m/s")
    pos = _per_joint(L.position_limit, n, "position_limit", "rad")
    vel = _per_joint(L.velocity_limit, n, "velocity_limit", "rad/s")
    reflex = _per_joint(L.torque_rate_limit, n, "torque_rate_limit", "N m/s")
    if continuous and (noise_std or p_spike or p_drop):
        raise ScenarioError("loop.mode: 'continuous' has ideal sensing and actuation; position_noise, spike_probability "
                            "and dropout_probability need mode = 'sampled'")
    position_faults = bool(noise_std > 0 or p_spike > 0)
    if not (position_faults or p_drop > 0):  # nothing to draw: the generators are not made (a sizeable part of a run)
        return FaultTables(position_faults=False, noise=np.zeros((0, n)), spikes=np.zeros((0, n)), dropout=np.zeros(N, bool),
                           rate_limit=rate, position_limit=pos, velocity_limit=vel,
                       torque_rate_limit=reflex)
    noise_rng, spike_rng, drop_rng = np.random.default_rng(seed).spawn(3)
    rows = N if position_faults else 0  # the loop reads the position faults' tables only when there are some
    noise = noise_rng.normal(0.0, noise_std, (N, n)) if noise_std > 0 else np.zeros((rows, n))
    if p_spike > 0:
        hit = spike_rng.random((N, n)) < p_spike
        sign = np.where(spike_rng.random((N, n)) < 0.5, -1.0, 1.0)
        spikes = np.where(hit, sign * size, 0.0)
    else:
        spikes = np.zeros((rows, n))
    dropout = drop_rng.random(N) < p_drop if p_drop > 0 else np.zeros(N, bool)
    return FaultTables(position_faults=position_faults, noise=noise, spikes=spikes,
                       dropout=np.ascontiguousarray(dropout), rate_limit=rate, position_limit=pos, velocity_limit=vel,
                       torque_rate_limit=reflex)
