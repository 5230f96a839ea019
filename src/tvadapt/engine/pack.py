"""The Design, the plant and the loop flattened into arrays (named tuples numba passes as structs).

Everything the loop needs is here before the loop starts: the plant's signals phi(t), dphi/dt
and d(t) tabulated on the RK4 stage times with ``values(times, order)`` (so any signal kind that
implements it runs in the compiled loop), the desired trajectory on the control grid, the fault
draws. A constant table has one row and a row step of 0.
"""

from __future__ import annotations

import dataclasses
import weakref
from typing import NamedTuple

import numpy as np

from ..reduction import view_mode
from ..sensing import lowpass_coefficient
from .faults import fault_tables


class DesignArrays(NamedTuple):
    joints: np.ndarray
    open_loop: np.ndarray
    Kv: np.ndarray
    lam: np.ndarray
    Ts: float
    interval_samples: int
    interval: float
    reset: int
    coef_param: np.ndarray
    coef_order: np.ndarray
    fric_col: np.ndarray
    friction_sign_dqr: bool
    dist_joint: np.ndarray
    dist_order: np.ndarray
    theta0: np.ndarray
    gamma: np.ndarray
    gamma_safe: np.ndarray
    centre: np.ndarray
    half_width: np.ndarray
    group: np.ndarray
    eps: np.ndarray
    q_exp: np.ndarray
    n_groups: int
    dphi: np.ndarray
    ddphi: np.ndarray
    dd: np.ndarray
    residue_elapsed: bool
    order_phi: np.ndarray
    order_d: int
    boundary_layer: float
    feedforward: bool
    c_phi: np.ndarray
    c_d: np.ndarray
    pmax: int
    adapts: bool
    des_offset: np.ndarray  # the desired trajectory's sines, for the real-time step
    des_A: np.ndarray
    des_w: np.ndarray
    des_ph: np.ndarray


class LoopArrays(NamedTuple):
    N: int
    nsub: int
    Tc: float
    h: float
    cpr: int
    diff_vel: bool
    alpha: float
    delay: int
    limit: np.ndarray  # torque limit per plant joint, empty = none
    rate_limit: np.ndarray
    position_limit: np.ndarray
    velocity_limit: np.ndarray
    friction: np.ndarray
    q0: np.ndarray
    dq0: np.ndarray
    phi_tab: np.ndarray  # (rows, m): row 3 i + {0, 1, 2} = start, middle, end of substep i
    phi_step: int
    dphi_tab: np.ndarray
    dphi_step: int
    dist_tab: np.ndarray
    dist_step: int
    qd_tab: np.ndarray  # (N, n_controlled)
    dqd_tab: np.ndarray
    ddqd_tab: np.ndarray
    position_faults: bool
    noise: np.ndarray  # (N, n)
    spikes: np.ndarray
    dropout: np.ndarray  # (N,) bool
    view_mode: int  # 0 none, 1 the plant's phi, d; 2 link 1 of the two-link arm


class LogArrays(NamedTuple):
    q: np.ndarray
    dq: np.ndarray
    q_meas: np.ndarray
    dq_meas: np.ndarray
    tau: np.ndarray
    tau_cmd: np.ndarray
    robust: np.ndarray
    s: np.ndarray
    theta: np.ndarray
    phi_hat: np.ndarray
    d_hat: np.ndarray
    phi_true: np.ndarray
    d_true: np.ndarray
    t0: np.ndarray
    V_kinetic: np.ndarray
    q_end: np.ndarray
    dq_end: np.ndarray


class RealtimeState(NamedTuple):
    theta: np.ndarray
    count: np.ndarray  # (1,) int64
    t0: np.ndarray  # (1,) float
    qd: np.ndarray
    dqd: np.ndarray
    ddqd: np.ndarray
    s: np.ndarray
    robust: np.ndarray


RESET_CODES = {"recentre": 0, "hold": 1, "restart": 2}
_DESIGN_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _f(x) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=np.float64)


def _i(x) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=np.int64)


def design_arrays(D) -> DesignArrays:
    """The Design as arrays (cached per Design object)."""
    got = _DESIGN_CACHE.get(D)
    if got is not None:
        return got
    bank = D.desired
    A = DesignArrays(
        joints=_i(D.joints), open_loop=_f(D.open_loop), Kv=_f(D.Kv), lam=_f(D.lam), Ts=float(D.Ts),
        interval_samples=int(D.interval_samples), interval=float(D.interval) if D.interval_samples else 0.0,
        reset=RESET_CODES[D.reset] if D.reset in RESET_CODES else 0,
        coef_param=_i(D.coef_param), coef_order=_i(D.coef_order), fric_col=_i(D.fric_col),
        friction_sign_dqr=D.friction_sign == "dqr", dist_joint=_i(D.dist_joint), dist_order=_i(D.dist_order),
        theta0=_f(D.theta0), gamma=_f(D.gamma), gamma_safe=_f(D.gamma_safe), centre=_f(D.centre),
        half_width=_f(D.half_width), group=_i(D.group), eps=_f(D.eps), q_exp=_f(D.q_exp),
        n_groups=len(D.group_names), dphi=_f(D.dphi), ddphi=_f(D.ddphi), dd=_f(D.dd),
        residue_elapsed=bool(D.residue_elapsed), order_phi=_i(D.order_phi), order_d=int(D.order_d),
        boundary_layer=float(D.boundary_layer), feedforward=bool(D.feedforward_desired),
        c_phi=_f(D.c_phi), c_d=_f(D.c_d), pmax=int(D.pmax), adapts=bool(D.adapts),
        des_offset=_f(bank.offset), des_A=_f(bank.A), des_w=_f(bank.w), des_ph=_f(bank.ph),
    )
    _DESIGN_CACHE[D] = A
    return A


def pure_sines(bank) -> bool:
    """True if every component of ``bank`` is only its sines (no ramp, expression or other kind),
    so that the compiled real-time step can evaluate it from ``offset, A, w, ph``."""
    core = {"offset", "amplitude", "frequency", "phase"}
    for s in bank.signals:
        for f in dataclasses.fields(s):
            if f.name not in core and getattr(s, f.name):
                return False
    return True


def stage_times(N: int, nsub: int, Tc: float) -> np.ndarray:
    """The RK4 stage times, row 3 (k nsub + i) + {0, 1, 2} = ts, ts + h/2, ts + h with
    ts = k Tc + i h: the same floating-point operations as the per-substep loop."""
    h = Tc / nsub
    k = np.repeat(np.arange(N), nsub).astype(float)
    i = np.tile(np.arange(nsub), N).astype(float)
    ts = k * Tc + i * h
    return np.stack([ts, ts + 0.5 * h, ts + h], axis=1).reshape(-1)


def _table(bank, times, order):
    if getattr(bank, "constant", False):
        return np.ascontiguousarray(bank.values(times[:1], order)), 0
    return np.ascontiguousarray(bank.values(times, order)), 1


def loop_arrays(scenario, plant, D, nsub: int, limit) -> LoopArrays:
    """The loop's settings, signal tables and fault draws (before the loop)."""
    L = scenario.loop
    continuous = L.mode == "continuous"
    Tc = D.Ts
    N = int(round(L.duration / Tc))
    n = plant.n
    times = stage_times(N, nsub, Tc)
    phi_tab, phi_step = _table(plant.phi, times, 0)
    dphi_tab, dphi_step = _table(plant.phi, times, 1)
    dist_tab, dist_step = _table(plant.dist, times, 0)
    grid = np.arange(N) * Tc
    faults = fault_tables(scenario, N, n, continuous)
    return LoopArrays(
        N=N, nsub=nsub, Tc=float(Tc), h=float(Tc / nsub), cpr=0 if continuous else int(L.counts_per_rev),
        diff_vel=(L.velocity == "difference") and not continuous,
        alpha=float(lowpass_coefficient(L.velocity_cutoff, Tc)), delay=0 if continuous else int(L.delay),
        limit=_f(limit if limit is not None else []), rate_limit=faults.rate_limit,
        position_limit=faults.position_limit, velocity_limit=faults.velocity_limit,
        friction=_f(plant.friction), q0=_f(plant.q0), dq0=_f(plant.dq0),
        phi_tab=phi_tab, phi_step=phi_step, dphi_tab=dphi_tab, dphi_step=dphi_step, dist_tab=dist_tab, dist_step=dist_step,
        qd_tab=_f(D.desired.values(grid, 0)), dqd_tab=_f(D.desired.values(grid, 1)), ddqd_tab=_f(D.desired.values(grid, 2)),
        position_faults=faults.position_faults, noise=faults.noise, spikes=faults.spikes, dropout=faults.dropout,
        view_mode=view_mode(plant, D),
    )


def log_arrays(N: int, n: int, nc: int, n_theta: int, m: int) -> LogArrays:
    def nan(*shape):
        return np.full(shape, np.nan)
    return LogArrays(q=nan(N, n), dq=nan(N, n), q_meas=nan(N, n), dq_meas=nan(N, n), tau=nan(N, n), tau_cmd=nan(N, n),
                     robust=nan(N, nc), s=nan(N, nc), theta=nan(N, n_theta), phi_hat=nan(N, m), d_hat=nan(N, nc),
                     phi_true=nan(N, m), d_true=nan(N, nc), t0=np.zeros(N), V_kinetic=nan(N),
                     q_end=nan(n), dq_end=nan(n))


def realtime_state(D) -> RealtimeState:
    nc = D.joints.shape[0]
    return RealtimeState(theta=_f(D.theta0).copy(), count=np.zeros(1, np.int64), t0=np.zeros(1), qd=np.empty(nc),
                         dqd=np.empty(nc), ddqd=np.empty(nc), s=np.empty(nc), robust=np.empty(nc))
