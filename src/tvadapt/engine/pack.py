"""The Design, the plant and the loop flattened into arrays (named tuples numba passes as structs).

Everything the loop needs is here before the loop starts: the plant's signals phi(t), dphi/dt
and d(t) tabulated on the RK4 stage times with ``values(times, order)`` (so any signal kind that
implements it runs in the compiled loop), the desired trajectory on the control grid, the fault
draws. A constant table has one row and a row step of 0.
"""

from __future__ import annotations

import dataclasses
import math
import weakref
from enum import StrEnum
from typing import NamedTuple

import numpy as np

from ..errors import ScenarioError
from ..models.reduction import view_mode
from .faults import fault_tables
from .sensing import lowpass_coefficient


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
    lookahead: int  # samples: the law computed for t + lookahead Ts (docs/method.md (L1)-(L3))
    reexpand: bool  # the disturbance polynomial re-expanded at every sample (slotine-li-bias-rate, (B1)-(B3))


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
    qd_tab: np.ndarray  # (N + lookahead, n_controlled)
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
    theta_new: np.ndarray  # control_step_into's result, copied into theta
    work: np.ndarray  # control_step_into's work space (control_work_size)



class Reset(StrEnum):
    """The rule for the estimates at an interval boundary (docs/method.md (S1)-(S4)): the one list of them.

    A member is its scenario name (``control.gains.reset``, a string); :attr:`code` is the integer the kernel
    compares ``DesignArrays.reset`` with (``engine.kernel.RECENTRE``, ... are these codes)."""

    RECENTRE = "recentre"
    HOLD = "hold"
    RESTART = "restart"
    SMOOTH = "smooth"

    @property
    def code(self) -> int:
        return _RESET_CODES[self]

    @classmethod
    def parse(cls, name, where: str = "reset") -> Reset:
        """The member named ``name``; any other value is a one-line ScenarioError naming ``where`` and the rules."""
        try:
            return cls(name)
        except ValueError:
            raise ScenarioError(f"{where}: must be one of {', '.join(cls)}, got {name!r}") from None


_RESET_CODES = {Reset.RECENTRE: 0, Reset.HOLD: 1, Reset.RESTART: 2, Reset.SMOOTH: 3}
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
        reset=Reset.parse(D.reset, "Design.reset").code,
        coef_param=_i(D.coef_param), coef_order=_i(D.coef_order), fric_col=_i(D.fric_col),
        friction_sign_dqr=D.friction_sign == "dqr", dist_joint=_i(D.dist_joint), dist_order=_i(D.dist_order),
        theta0=_f(D.theta0), gamma=_f(D.gamma), gamma_safe=_f(D.gamma_safe), centre=_f(D.centre),
        half_width=_f(D.half_width), group=_i(D.group), eps=_f(D.eps), q_exp=_f(D.q_exp),
        n_groups=len(D.group_names), dphi=_f(D.dphi), ddphi=_f(D.ddphi), dd=_f(D.dd),
        residue_elapsed=bool(D.residue_elapsed), order_phi=_i(D.order_phi), order_d=int(D.order_d),
        boundary_layer=float(D.boundary_layer), feedforward=bool(D.feedforward_desired),
        c_phi=_f(D.c_phi), c_d=_f(D.c_d), pmax=int(D.pmax), adapts=bool(D.adapts),
        des_offset=_f(bank.offset), des_A=_f(bank.A), des_w=_f(bank.w), des_ph=_f(bank.ph),
        lookahead=int(D.lookahead), reexpand=bool(D.reexpand),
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
    varying = not (getattr(plant.phi, "constant", False) and getattr(plant.dist, "constant", False))
    times = stage_times(N, nsub, Tc) if varying else np.zeros(1)  # constant signals: one row, at any time
    phi_tab, phi_step = _table(plant.phi, times, 0)
    dphi_tab, dphi_step = _table(plant.phi, times, 1)
    dist_tab, dist_step = _table(plant.dist, times, 0)
    grid = np.arange(N + int(D.lookahead)) * Tc  # lookahead: the law reads the desired trajectory k samples ahead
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
    """The loop's log for N samples, every record a view of one block of memory (a block per record would be a fresh
    mapping of pages for each, its pages faulted in at every run; one block is reused from run to run).

    ``kernel.run_loop`` writes every row of the per-sample records up to the last sample it ran (the Result keeps
    only those), so they start empty; the views of the true quantities, written only when there is one
    (``view_mode``), and the end state start as NaN."""
    shapes = {"q": (N, n), "dq": (N, n), "q_meas": (N, n), "dq_meas": (N, n), "tau": (N, n), "tau_cmd": (N, n),
              "robust": (N, nc), "s": (N, nc), "theta": (N, n_theta), "phi_hat": (N, m), "d_hat": (N, nc),
              "phi_true": (N, m), "d_true": (N, nc), "t0": (N,), "V_kinetic": (N,), "q_end": (n,), "dq_end": (n,)}
    block = np.empty(sum(math.prod(sh) for sh in shapes.values()))
    views, o = {}, 0
    for name, sh in shapes.items():
        k = math.prod(sh)
        views[name] = block[o:o + k].reshape(sh)
        o += k
    for name in ("phi_true", "d_true", "V_kinetic", "q_end", "dq_end"):
        views[name].fill(np.nan)
    return LogArrays(**views)


def realtime_state(D) -> RealtimeState:
    nc = D.joints.shape[0]
    from .kernel import control_work_size
    N = _f(D.theta0).shape[0]
    return RealtimeState(theta=_f(D.theta0).copy(), count=np.zeros(1, np.int64), t0=np.zeros(1), qd=np.empty(nc),
                         dqd=np.empty(nc), ddqd=np.empty(nc), s=np.empty(nc), robust=np.empty(nc), theta_new=np.empty(N),
                         work=np.empty(control_work_size(nc, N, len(D.order_phi), int(D.pmax))))


# --------------------------------------------------------------------------------------------
# the real-time step's arguments as a few flat buffers
# --------------------------------------------------------------------------------------------
# numba unboxes every array of a tuple argument at every call (about 0.1 us each: the ~47 arrays
# of DesignArrays and RealtimeState cost ~6 us per call, more than the law). The step therefore
# receives the frozen design as one float64 and one int64 buffer and its state as one float64
# and one int64 buffer; kernel.design_view / state_view rebuild the named tuples as views inside
# the compiled code (no copy, no allocation).
#
# Layout of the int64 buffer I: a header of 3 int64 per DesignArrays field, in field order
# (start, rows, cols), then the int arrays. A float array field lives at F[start:start + rows*cols]
# (cols = 0 for a 1-D field), an int array at I[start:...], a float scalar at F[start], an int or
# bool scalar at I[start].
FLAT_HEADER = 3


def flat_design(A: DesignArrays) -> tuple[np.ndarray, np.ndarray]:
    """``(F, I)``: the DesignArrays ``A`` in one float64 and one int64 buffer (layout above)."""
    nf = len(A._fields)
    fl: list = []
    il: list = []
    head = np.zeros(FLAT_HEADER * nf, np.int64)
    nF, nI = 0, FLAT_HEADER * nf
    for k, v in enumerate(A):
        if isinstance(v, np.ndarray):
            rows = v.shape[0]
            cols = v.shape[1] if v.ndim == 2 else 0
            if v.ndim > 2:
                raise TypeError(f"DesignArrays.{A._fields[k]}: arrays of more than 2 dimensions are not packed")
            if v.dtype == np.float64:
                head[FLAT_HEADER * k:FLAT_HEADER * k + 3] = (nF, rows, cols)
                fl.append(v.reshape(-1))
                nF += v.size
            elif v.dtype == np.int64:
                head[FLAT_HEADER * k:FLAT_HEADER * k + 3] = (nI, rows, cols)
                il.append(v.reshape(-1))
                nI += v.size
            else:
                raise TypeError(f"DesignArrays.{A._fields[k]}: dtype {v.dtype} is not packed")
        elif isinstance(v, (bool, np.bool_, int, np.integer)):
            head[FLAT_HEADER * k] = nI
            il.append(np.array([int(v)], np.int64))
            nI += 1
        else:
            head[FLAT_HEADER * k] = nF
            fl.append(np.array([float(v)]))
            nF += 1
    F = np.concatenate(fl) if fl else np.zeros(0)
    I = np.concatenate([head] + il)
    return np.ascontiguousarray(F, np.float64), np.ascontiguousarray(I, np.int64)


def flat_state(D) -> tuple[np.ndarray, np.ndarray, RealtimeState]:
    """``(S, C, R)``: the real-time state in one float64 buffer ``S`` (theta, t0, qd, dqd, ddqd, s,
    robust) and one int64 buffer ``C`` (count), and ``R``, the RealtimeState of views onto them
    (what kernel.state_view rebuilds inside the compiled code)."""
    from .kernel import control_work_size
    nc = D.joints.shape[0]
    N = _f(D.theta0).shape[0]
    nw = control_work_size(nc, N, len(D.order_phi), int(D.pmax))
    S = np.zeros(N + 1 + 5 * nc + N + nw)
    C = np.zeros(1, np.int64)
    S[:N] = _f(D.theta0)
    o = N + 1
    w = o + 5 * nc
    R = RealtimeState(theta=S[:N], count=C, t0=S[N:N + 1], qd=S[o:o + nc], dqd=S[o + nc:o + 2 * nc],
                      ddqd=S[o + 2 * nc:o + 3 * nc], s=S[o + 3 * nc:o + 4 * nc], robust=S[o + 4 * nc:o + 5 * nc],
                      theta_new=S[w:w + N], work=S[w + N:w + N + nw])
    return S, C, R
