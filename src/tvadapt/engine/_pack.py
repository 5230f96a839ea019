"""The Design, the plant and the loop flattened into arrays (named tuples numba passes as structs).

Everything the loop needs is here before the loop starts: the plant's signals phi(t), dphi/dt
and d(t) tabulated on the RK4 stage times with ``values(times, order)`` (so any signal kind that
implements it runs in the compiled loop), the desired trajectory on the control grid, the fault
draws. A constant table has one row and a row step of 0.
"""

from __future__ import annotations

import collections
import dataclasses
import math
import weakref
from collections.abc import Callable
from enum import StrEnum
from typing import Any, NamedTuple

import numpy as np

from .._errors import ScenarioError
from ..models._reduction import view_mode
from . import _layout
from ._faults import fault_tables
from ._layout import CONTROL_WORK, REALTIME_STATE, size_function
from ._sensing import lowpass_coefficient

# --------------------------------------------------------------------------------------------
# the design data: one field table
# --------------------------------------------------------------------------------------------
# Every field of the design as the kernel reads it: its name, its kind (how the flat buffers store it and
# kernel.design_view rebuilds it) and its value from a Design (controllers.design). DesignArrays (the named tuple
# numba passes as a struct), design_arrays (Design -> DesignArrays), flat_design (the flat buffers) and
# kernel.design_view (the buffers -> DesignArrays, compiled) are all derived from this table: a field is added here
# and nowhere else.
IVEC, FVEC, FMAT, FLOAT, INT, BOOL = "ivec", "fvec", "fmat", "float", "int", "bool"


class Field(NamedTuple):
    name: str
    kind: str  # IVEC (int64 vector), FVEC, FMAT (float64 vector, matrix), FLOAT, INT, BOOL (scalars)
    value: Callable[[Any], Any]  # the field's value from a Design


DESIGN_FIELDS: tuple[Field, ...] = (
    Field("joints", IVEC, lambda D: D.joints),
    Field("open_loop", FVEC, lambda D: D.open_loop),
    Field("Kv", FVEC, lambda D: D.Kv),
    Field("lam", FVEC, lambda D: D.lam),
    Field("Ts", FLOAT, lambda D: D.Ts),
    Field("interval_samples", INT, lambda D: D.interval_samples),
    Field("interval", FLOAT, lambda D: D.interval if D.interval_samples else 0.0),
    Field("reset", INT, lambda D: Reset.parse(D.reset, "Design.reset").code),
    Field("coef_param", IVEC, lambda D: D.coef_param),
    Field("coef_order", IVEC, lambda D: D.coef_order),
    Field("fric_col", IVEC, lambda D: D.fric_col),
    Field("friction_sign_dqr", BOOL, lambda D: D.friction_sign == "dqr"),
    Field("dist_joint", IVEC, lambda D: D.dist_joint),
    Field("dist_order", IVEC, lambda D: D.dist_order),
    Field("theta0", FVEC, lambda D: D.theta0),
    Field("gamma", FVEC, lambda D: D.gamma),
    Field("gamma_safe", FVEC, lambda D: D.gamma_safe),
    Field("centre", FVEC, lambda D: D.centre),
    Field("half_width", FVEC, lambda D: D.half_width),
    Field("group", IVEC, lambda D: D.group),
    Field("eps", FVEC, lambda D: D.eps),
    Field("q_exp", FVEC, lambda D: D.q_exp),
    Field("n_groups", INT, lambda D: len(D.group_names)),
    Field("dphi", FVEC, lambda D: D.dphi),
    Field("ddphi", FVEC, lambda D: D.ddphi),
    Field("dd", FVEC, lambda D: D.dd),
    Field("residue_elapsed", BOOL, lambda D: D.residue_elapsed),
    Field("order_phi", IVEC, lambda D: D.order_phi),
    Field("order_d", INT, lambda D: D.order_d),
    Field("boundary_layer", FLOAT, lambda D: D.boundary_layer),
    Field("feedforward", BOOL, lambda D: D.feedforward_desired),
    Field("c_phi", FVEC, lambda D: D.c_phi),
    Field("c_d", FVEC, lambda D: D.c_d),
    Field("pmax", INT, lambda D: D.pmax),
    Field("adapts", BOOL, lambda D: D.adapts),
    Field("des_offset", FVEC, lambda D: D.desired.offset),  # the desired trajectory's sines, for the real-time step
    Field("des_A", FMAT, lambda D: D.desired.A),
    Field("des_w", FMAT, lambda D: D.desired.w),
    Field("des_ph", FMAT, lambda D: D.desired.ph),
    Field("des_r_start", FMAT, lambda D: D.desired.r_start),  # and its ramps (a zero change: no ramp)
    Field("des_r_dur", FMAT, lambda D: D.desired.r_dur),
    Field("des_r_change", FMAT, lambda D: D.desired.r_change),
    Field("lookahead", INT, lambda D: D.lookahead),  # samples: the law computed for t + lookahead Ts ((L1)-(L3))
    Field("reexpand", BOOL, lambda D: D.reexpand),  # the disturbance re-expanded at every sample ((B1)-(B3))
    Field("prediction", INT, lambda D: Prediction.parse(D.prediction, "Design.prediction").code),  # (L1) or (L4)
)
_CONVERT: dict[str, Callable[[Any], Any]] = {IVEC: lambda v: _i(v), FVEC: lambda v: _f(v), FMAT: lambda v: _f(v),
                                             FLOAT: float, INT: int, BOOL: bool}
_NDIM = {IVEC: 1, FVEC: 1, FMAT: 2}

# the named tuple of the table's fields (a struct to numba)
DesignArrays = collections.namedtuple("DesignArrays", [f.name for f in DESIGN_FIELDS])  # type: ignore[misc]


def design_view_source() -> str:
    """The source of ``kernel.design_view(F, I)``: the table's fields as views of the flat buffers, in its order."""
    # each field read in place, its header's offset h = FLAT_HEADER k a literal: no call for numba to inline (IR level)
    get = {IVEC: "vector_view(I, I[{h}], I[{h1}])", FVEC: "vector_view(F, I[{h}], I[{h1}])",
           FMAT: "matrix_view(vector_view(F, I[{h}], I[{h1}] * I[{h2}]), I[{h1}], I[{h2}])", FLOAT: "F[I[{h}]]",
           INT: "I[I[{h}]]", BOOL: "I[I[{h}]] != 0"}
    args = "".join(f"        {get[f.kind].format(h=FLAT_HEADER * k, h1=FLAT_HEADER * k + 1, h2=FLAT_HEADER * k + 2)},  # {f.name}\n"
                   for k, f in enumerate(DESIGN_FIELDS))
    return ('def design_view(F, I):\n'
            '    """The DesignArrays of ``engine.pack.flat_design`` rebuilt from its two buffers: views, no copy\n'
            '    (generated from engine.pack.DESIGN_FIELDS)."""\n'
            f'    return DesignArrays(\n{args}    )\n')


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
    torque_rate_limit: np.ndarray  # per plant joint, N m/s, empty = none: the robot's reflex (kernel.torque_rate_reflex)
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
    """The real-time state: the rows of engine.layout.REALTIME_STATE, in its order, and the interval count."""
    theta: np.ndarray
    count: np.ndarray  # type: ignore[assignment]  # (1,) int64; the name shadows tuple.count (the kernel reads it by name)
    t0: np.ndarray  # (1,) float
    qd: np.ndarray
    dqd: np.ndarray
    ddqd: np.ndarray
    s: np.ndarray
    robust: np.ndarray
    sent: np.ndarray  # the commands in flight (MAX_SENT nc; the first lookahead nc used): the model prediction's state (L4)
    theta_new: np.ndarray  # control_step_into's result, copied into theta
    work: np.ndarray  # control_step_into's work space (control_work_size)



class _CodedChoice(StrEnum):
    """A choice a scenario writes by name and the kernel compares by an integer: :attr:`code` is the member's place
    in its class (the kernel's constants and law.c's ``TVA_<NAME>`` are these codes)."""

    @property
    def code(self) -> int:
        return list(type(self)).index(self)

    @classmethod
    def parse(cls, name, where: str = "choice"):
        """The member named ``name``; any other value is a one-line ScenarioError naming ``where`` and the choices."""
        try:
            return cls(name)
        except ValueError:
            raise ScenarioError(f"{where}: must be one of {', '.join(cls)}, got {name!r}") from None


class Reset(_CodedChoice):
    """The rule for the estimates at an interval boundary (docs/method.md (S1)-(S4)): the one list of them.

    A member is its scenario name (``control.gains.reset``, a string); :attr:`code` is the integer the kernel
    compares ``DesignArrays.reset`` with (``engine.kernel.RECENTRE``, ... are these codes)."""

    RECENTRE = "recentre"
    HOLD = "hold"
    RESTART = "restart"
    SMOOTH = "smooth"


class Prediction(_CodedChoice):
    """The state the law predicts over the delay (``control.gains.prediction``, docs/method.md): from the desired
    trajectory's acceleration (L1) or through the design model under the commands in flight (L4). :attr:`code` is the
    integer ``DesignArrays.prediction`` holds (``engine.kernel.DESIRED``, ``MODEL``)."""

    DESIRED = "desired"
    MODEL = "model"


_DESIGN_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _f(x) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=np.float64)


def _i(x) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=np.int64)


def design_arrays(D) -> Any:
    """The Design as DesignArrays (cached per Design object): each field of :data:`DESIGN_FIELDS` from the Design, as
    its kind says (int64 or float64 contiguous arrays of its dimension, Python scalars)."""
    got = _DESIGN_CACHE.get(D)
    if got is not None:
        return got
    values = {}
    for f in DESIGN_FIELDS:
        v = _CONVERT[f.kind](f.value(D))
        if f.kind in _NDIM and v.ndim != _NDIM[f.kind]:
            raise ValueError(f"Design field {f.name}: a {f.kind} needs {_NDIM[f.kind]} dimension(s), got shape {v.shape}")
        values[f.name] = v
    A = DesignArrays(**values)
    _DESIGN_CACHE[D] = A
    return A


def compiled_trajectory(bank) -> bool:
    """True if every component of ``bank`` is only its sines and ramps (no expression or other kind), so that the
    compiled real-time step (and the exported C's ``<prefix>_step``) can evaluate it from its design fields."""
    core = {"offset", "amplitude", "frequency", "phase", "ramps"}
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
        position_limit=faults.position_limit, velocity_limit=faults.velocity_limit, torque_rate_limit=faults.torque_rate_limit,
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


# the lengths of the control step's work buffer and of the real-time state for nc controlled joints, N estimates, m
# model parameters and basis length p: generated from their tables (engine.layout), compiled into the kernel too
control_work_size = size_function("control_work_size", CONTROL_WORK, __name__)
realtime_state_size = size_function("realtime_state_size", REALTIME_STATE, __name__)
MAX_SENT, PREDICT_WORK_ROWS = _layout.MAX_SENT, _layout.PREDICT_WORK_ROWS  # the tables' constants (engine.layout)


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


def flat_design(A: Any) -> tuple[np.ndarray, np.ndarray]:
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
    """``(S, C, R)``: the real-time state in one float64 buffer ``S`` (the rows of engine.layout.REALTIME_STATE: theta,
    t0, qd, dqd, ddqd, s, robust, sent, theta_new, work) and one int64 buffer ``C`` (count), and ``R``, the
    RealtimeState of views onto them (what kernel.state_view rebuilds inside the compiled code)."""
    nc = D.joints.shape[0]
    N = _f(D.theta0).shape[0]
    sizes = (nc, N, len(D.order_phi), int(D.pmax))
    S = np.zeros(realtime_state_size(*sizes))  # zeros: no command sent yet
    C = np.zeros(1, np.int64)
    views, o = {}, 0
    env = dict(zip(("nc", "N", "m", "p"), sizes, strict=True))
    for r in REALTIME_STATE:
        k = _layout._value(r.length, env)
        views[r.name] = S[o:o + k]
        o += k
    S[:N] = _f(D.theta0)
    return S, C, RealtimeState(count=C, **views)
