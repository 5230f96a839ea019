"""The scenario as data: frozen dataclasses, read from and written to plain dicts (TOML).

Every field is checked at the boundary; an unknown key is an error that names the nearest valid
one; nothing read is ever evaluated as code. Units: SI, angles in rad, frequencies in Hz.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import math
import typing
from dataclasses import dataclass, field

from .._errors import ScenarioError

PROBABILITY, PROBABILITY_BELOW_1 = "must be a probability per sample, 0 <= p <= 1", "must be a probability per sample, 0 <= p < 1"
BIG = 1e12  # the bound of a physical value without a narrower one (SI units): far beyond any arm, far below overflow


@dataclass(frozen=True)
class Limits:
    """The range of a numeric field (of each number in it, for lists and tables), checked as the file is read,
    before any arithmetic: a bound is inclusive unless ``lo_open``/``hi_open``. ``text`` replaces the
    message's "must be ..." part; ``why`` is added to it."""

    lo: float
    hi: float
    lo_open: bool = False
    hi_open: bool = False
    why: str = ""
    text: str = ""

    def check(self, v, where: str, integer: bool) -> None:
        low = v <= self.lo if self.lo_open else v < self.lo
        high = v >= self.hi if self.hi_open else v > self.hi
        if not (low or high):
            return
        if self.text:
            what = self.text
        else:
            op = (">" if self.lo_open else ">=") if low else ("<" if self.hi_open else "<=")
            what = f"must be {'an integer ' if integer else ''}{op} {_bound(self.lo if low else self.hi)}"
        why = f" ({self.why})" if self.why else ""
        raise ScenarioError(f"{where}: {what}{why}, got {_short(v)}")


def _bound(x) -> str:
    if x == 2**63 - 1:
        return "2**63 - 1"
    return f"{x:.3g}" if isinstance(x, int) and abs(x) >= 10**7 else f"{x:g}"


def limits(lo, hi, lo_open=False, hi_open=False, why="", text="") -> dict:
    """Field metadata: the range of a numeric field (see :class:`Limits`)."""
    return {"limits": Limits(lo, hi, lo_open, hi_open, why, text)}



@dataclass(frozen=True)
class Ramp:
    """A smooth step of ``change`` from ``start`` over ``duration`` s (quintic smootherstep); duration 0 is a jump."""

    start: float = field(default=0.0, metadata=limits(-1e9, 1e9))
    duration: float = field(default=0.0, metadata=limits(0.0, 1e9))
    change: float = field(default=0.0, metadata=limits(-BIG, BIG))


@dataclass(frozen=True)
class Signal:
    """``offset + sum_k amplitude_k sin(2 pi frequency_k t + phase_k) + sum_r ramps_r``; a bare number is a constant.

    Each ramp adds ``change * S((t - start) / duration)`` with ``S(x) = 10x^3 - 15x^4 + 6x^5`` on
    [0, 1] (0 before, 1 after): twice continuously differentiable, so a ramped parameter or
    trajectory keeps the derivatives law (10) uses. ``duration = 0`` is a jump (see scenarios/_signals.py).

    A bare string is an expression in t (:mod:`tvadapt.scenarios._expr`, e.g. ``"3 + 1.5*sin(4*pi*t)"``),
    parsed against an allow-list, never evaluated as code; ``expression`` adds one to the rest.
    """

    offset: float = field(default=0.0, metadata=limits(-BIG, BIG))
    amplitude: tuple[float, ...] = field(default=(), metadata=limits(-BIG, BIG))
    frequency: tuple[float, ...] = field(default=(), metadata=limits(0.0, 1e6))
    phase: tuple[float, ...] = field(default=(), metadata=limits(-1e6, 1e6))
    ramps: tuple[Ramp, ...] = ()
    expression: str = ""  # added to the sines; "" = none

    def check(self, where: str) -> None:
        if self.expression:
            from ._expr import parse
            parse(self.expression, f"{where}.expression")
        k = len(self.amplitude)
        if len(self.frequency) != k or len(self.phase) not in (0, k):
            raise ScenarioError(f"{where}: amplitude, frequency (and phase, if given) must have the same length")
        if any(f < 0 for f in self.frequency):
            raise ScenarioError(f"{where}.frequency: must be >= 0 Hz")
        for i, r in enumerate(self.ramps):
            if r.duration < 0:
                raise ScenarioError(f"{where}.ramps[{i}].duration: must be >= 0 s (0 is a jump), got {r.duration}")


@dataclass(frozen=True)
class ProjectionSet:
    """Per-coefficient centre rho and half-width sigma of the projection set (12); index = order i."""

    centre: tuple[float, ...] = field(default=(), metadata=limits(-1e15, 1e15))
    half_width: tuple[float, ...] = field(default=(), metadata=limits(0.0, 1e15, lo_open=True))

    def check(self, where: str) -> None:
        if len(self.centre) != len(self.half_width):
            raise ScenarioError(f"{where}: centre and half_width must have the same length")
        if any(not (h > 0) for h in self.half_width):
            raise ScenarioError(f"{where}.half_width: every entry must be > 0")


@dataclass(frozen=True)
class URDFPayload:
    """``[plant.payload]``: a grasped body on a URDF chain's link ``link``, its mass the physical quantity ``m_p``
    (``plant.physical.m_p``): centre of mass ``com`` (m, in the link's frame; default its origin) and inertia about it
    ``m_p * inertia_per_kg`` (3 diagonal entries or the 9 of a 3x3 matrix, m^2; default none)."""

    link: str = ""
    com: tuple[float, ...] = field(default=(), metadata=limits(-1e6, 1e6))
    inertia_per_kg: tuple[float, ...] = field(default=(), metadata=limits(-1e6, 1e6))


# a field left out of the file (and of to_dict) while it has its default: the URDF keys, which most scenarios lack
OMIT_DEFAULT = {"omit_default": True}


@dataclass(frozen=True)
class Plant:
    model: str = "single-link"
    # a URDF file (relative to the scenario file; docs/models.md): the model read from it instead of ``model``, with
    # ``locked`` joints held at their positions, a ``payload`` (its mass m_p a physical quantity) and ``gravity``
    urdf: str = field(default="", metadata=OMIT_DEFAULT)
    locked: dict[str, float] = field(default_factory=dict, metadata={**limits(-1e6, 1e6), **OMIT_DEFAULT})
    payload: URDFPayload = field(default_factory=URDFPayload, metadata=OMIT_DEFAULT)
    gravity: tuple[float, ...] = field(default=(), metadata={**limits(-1e6, 1e6), **OMIT_DEFAULT})  # m/s^2, () = (0, 0, -9.81)
    simulator: str = "builtin"  # or "mujoco": the plant integrated by MuJoCo (tvadapt.simulation._mujoco)
    mjcf: str = ""  # simulator = "mujoco": shipped asset name or MJCF path
    mujoco_bodies: dict[str, str] = field(default_factory=dict)  # MJCF body -> physical parameter (plant.physical) that is its mass
    parameters: dict[str, Signal] = field(default_factory=dict)
    disturbance: tuple[Signal, ...] = ()
    viscous: tuple[float, ...] = field(default=(), metadata=limits(0.0, BIG))
    coulomb: tuple[float, ...] = field(default=(), metadata=limits(0.0, BIG))
    q0: tuple[float, ...] = field(default=(), metadata=limits(-1e6, 1e6))
    dq0: tuple[float, ...] = field(default=(), metadata=limits(-1e6, 1e6))
    # physical time-varying quantities by name (e.g. a payload mass m_p), for a derived model that
    # declares them: its phi(t) = phi0 + B p(t) is affine in them (tvadapt.models.symbolic); then
    # ``parameters`` stays empty
    physical: dict[str, Signal] = field(default_factory=dict)


@dataclass(frozen=True)
class Loop:
    """The sampled-data loop (docs/method.md): ``Ts`` control period, RK4 ``substep``."""

    duration: float = field(default=10.0, metadata=limits(0.0, 1e12, lo_open=True))
    Ts: float = field(default=0.002, metadata=limits(0.0, 1e3, lo_open=True))
    substep: float = field(default=0.0001, metadata=limits(0.0, 1e3, lo_open=True))
    mode: str = "sampled"  # or "continuous": controller at every substep, ideal sensing
    delay: int = field(default=0, metadata=limits(0, 10**6))  # samples of computation delay (0 or more)
    torque_limit: tuple[float, ...] = field(default=(), metadata=limits(0.0, 1e300, lo_open=True))  # per plant joint, empty = none
    counts_per_rev: int = field(default=0, metadata=limits(0, 2**48))  # position quantisation, 0 = ideal
    velocity: str = "measured"  # or "difference": backward difference of the measured position
    velocity_cutoff: float = field(default=0.0, metadata=limits(0.0, 1e9))  # Hz, first-order low-pass on the differenced velocity, 0 = none
    settle_time: float = field(default=1.0, metadata=limits(0.0, 1e12))  # metrics "after settling" start here
    # faults (docs/scenarios.md), all off by default; random ones drawn from the scenario's seed
    position_noise: float = field(default=0.0, metadata=limits(0.0, 1e6))  # rad, std of white Gaussian noise on each measured position
    spike_probability: float = field(default=0.0, metadata=limits(0.0, 1.0, text=PROBABILITY))  # per sample and joint: +-spike_size
    spike_size: float = field(default=0.0, metadata=limits(0.0, 1e6))  # rad
    dropout_probability: float = field(default=0.0, metadata=limits(0.0, 1.0, hi_open=True, text=PROBABILITY_BELOW_1))  # command lost
    rate_limit: tuple[float, ...] = field(default=(), metadata=limits(0.0, 1e300, lo_open=True))  # N m/s per joint, slew limit on the applied torque
    position_limit: tuple[float, ...] = field(default=(), metadata=limits(0.0, 1e300, lo_open=True))  # rad per joint: leaving it stops the run
    velocity_limit: tuple[float, ...] = field(default=(), metadata=limits(0.0, 1e300, lo_open=True))  # rad/s per joint: leaving it stops the run
    # N m/s per joint: a commanded torque changing faster ends the run with status "reflex", as a robot's torque-rate
    # reflex stops it (a Franka: about 1000 N m/s)
    torque_rate_limit: tuple[float, ...] = field(default=(), metadata=limits(0.0, 1e300, lo_open=True))


@dataclass(frozen=True)
class Gains:
    """Controller settings; ``[control]`` holds the shared ones, ``[controllers.NAME]`` overrides.

    Keys of ``order``, ``derivative_bound``, ``gamma``, ``sets``, ``initial``, ``nominal``,
    ``parameter_error`` and ``parameter_rate`` are the design model's parameter names, plus
    (for ``gamma``, ``sets``, ``initial``) the friction names ``fv1.., fc1..`` and the
    disturbance names ``d1..`` (one per controlled joint).
    """

    Kv: tuple[float, ...] = field(default=(), metadata=limits(0.0, 1e15, lo_open=True, why="a positive definite diagonal gain"))
    Lambda: tuple[float, ...] = field(default=(), metadata=limits(0.0, 1e15, lo_open=True, why="a positive definite diagonal gain"))
    interval: float = field(default=0.002, metadata=limits(0.0, 1e6, lo_open=True))  # T, a whole number of samples
    order: dict[str, int] = field(default_factory=dict, metadata=limits(1, 20))  # p per parameter (1 = constant)
    disturbance_order: int = field(default=2, metadata=limits(0, 20))  # r
    reset: str = "recentre"  # or "hold", "restart", "smooth" (docs/method.md (S1)-(S4))
    robust: str = "bounds"  # or "given", "off"
    residue_window: str = "interval"  # or "elapsed": bound with (t - t0) instead of T
    derivative_bound: dict[str, float] = field(default_factory=dict, metadata=limits(0.0, 1e30))  # c_p per parameter
    disturbance_derivative_bound: tuple[float, ...] = field(default=(), metadata=limits(0.0, 1e30))  # c_r per controlled joint
    residue: dict[str, tuple[float, ...]] = field(default_factory=dict, metadata=limits(0.0, 1e30))  # robust = "given"
    boundary_layer: float = field(default=0.0, metadata=limits(0.0, BIG))  # 0 = sgn
    friction: str = "estimate"  # or "known", "none"
    friction_sign: str = "dqr"  # controller's Coulomb column sgn(dqr) (paper) or sgn(dq)
    gamma: dict[str, tuple[float, ...]] = field(default_factory=dict, metadata=limits(0.0, 1e30))
    sets: dict[str, ProjectionSet] = field(default_factory=dict)
    initial: dict[str, tuple[float, ...]] = field(default_factory=dict, metadata=limits(-1e15, 1e15))
    eps: float = field(default=0.1, metadata=limits(0.0, 1.0, lo_open=True, hi_open=True, text="must satisfy 0 < eps < 1"))
    q_exponent: float = field(default=8.0, metadata=limits(2.0, 64.0))
    nominal: dict[str, float] = field(default_factory=dict, metadata=limits(-BIG, BIG))  # robust, pd-ff
    parameter_error: dict[str, float] = field(default_factory=dict, metadata=limits(0.0, BIG))  # robust: sup|phi_hat - phi|
    parameter_rate: dict[str, float] = field(default_factory=dict, metadata=limits(0.0, BIG))  # robust: sup|dphi/dt|
    disturbance_bound: tuple[float, ...] = field(default=(), metadata=limits(0.0, BIG))  # robust: sup|d| per controlled joint
    lookahead: int = field(default=0, metadata=limits(0, 10**6))  # samples: the law for t + lookahead Ts (= loop.delay)
    prediction: str = "desired"  # the state over the lookahead: "desired" (L1) or "model" (the commands in flight, (L4))


@dataclass(frozen=True)
class GainsOverride:
    """``[controllers.NAME]``: the keys of ``[control.gains]`` that one controller sets for itself.

    ``gains`` holds them typed and checked exactly as the shared table's keys are (its other fields are Gains'
    defaults and are not used); ``keys`` names the keys given, so that only they replace the shared values, a table
    such as ``gamma`` entry by entry (:meth:`table` is what the file holds)."""

    gains: Gains = field(default_factory=Gains)
    keys: tuple[str, ...] = ()

    @classmethod
    def parse(cls, table: object, where: str) -> GainsOverride:
        if not isinstance(table, dict):
            raise ScenarioError(f"{where}: must be a table, got {type(table).__name__}")
        return cls(from_dict(Gains, table, where), tuple(str(k) for k in table))

    def table(self) -> dict:
        """The keys given, as plain values (lists, dicts): the table as the file holds it."""
        return {k: _plain(getattr(self.gains, k)) for k in self.keys}

    def __contains__(self, key: str) -> bool:
        return key in self.keys


@dataclass(frozen=True)
class Motion:
    """``[control.motion]``: jerk-limited motion through ``waypoints`` (each one position per controlled joint, the first
    where it starts), generated online by Ruckig at every tick (scenarios/_motion.py; extra ``planner``): each waypoint
    reached at rest and held ``dwell`` s, within per-joint ``max_velocity``, ``max_acceleration``, ``max_jerk``."""

    waypoints: tuple[tuple[float, ...], ...] = field(default=(), metadata=limits(-1e6, 1e6))
    max_velocity: tuple[float, ...] = field(default=(), metadata=limits(0.0, 1e12, lo_open=True))
    max_acceleration: tuple[float, ...] = field(default=(), metadata=limits(0.0, 1e12, lo_open=True))
    max_jerk: tuple[float, ...] = field(default=(), metadata=limits(0.0, 1e15, lo_open=True))
    dwell: float = field(default=0.0, metadata=limits(0.0, 1e9))

    def __bool__(self) -> bool:  # given: any key set (a table without waypoints is then refused by name)
        return self != Motion()


@dataclass(frozen=True)
class Control:
    """Which joints the controller closes, on which design model, and with what trajectory."""

    design_model: str = ""  # default: the plant's model
    # a URDF file (relative to the scenario file) as the design model, with the plant's locked, payload and gravity
    design_urdf: str = field(default="", metadata=OMIT_DEFAULT)
    joints: tuple[int, ...] = field(default=(), metadata=limits(0, 1000))  # controlled plant joints (0-based), default all
    open_loop_torque: tuple[float, ...] = field(default=(), metadata=limits(-BIG, BIG))  # torque on the joints not controlled
    desired: tuple[Signal, ...] = ()  # q_d per controlled joint
    motion: Motion = field(default_factory=Motion, metadata=OMIT_DEFAULT)  # or a planner's motion (exclusive with desired)
    gains: Gains = field(default_factory=Gains)


# ---------------------------------------------------------------------------------------
# dict <-> dataclass, strict
# ---------------------------------------------------------------------------------------

def _suggest(key: str, allowed) -> str:
    """`` (did you mean 'X'?)`` with X the nearest allowed key, or "" when none is near."""
    near = nearest(key, allowed)
    return f" (did you mean {near!r}?)" if near else ""


def nearest(key: str, allowed) -> str | None:
    """The allowed key nearest ``key``: the same but for case; else the longest allowed key ``key`` starts with
    (``fc1_typo`` -> ``fc1``); else difflib's closest; else another index of the same
    name (``d2`` -> ``d1``); else the shortest one that starts with ``key``; else None."""
    allowed = [str(a) for a in allowed]
    key = str(key)
    same = [a for a in allowed if a.casefold() == key.casefold()]
    if same:
        return same[0]
    # a valid key with something appended (one letter only when a separator follows: I_typo, not Ix)
    longer = [a for a in allowed if key.startswith(a) and len(key) > len(a) and (len(a) >= 2 or not key[len(a)].isalnum())]
    if longer:
        return max(longer, key=len)
    near = difflib.get_close_matches(key, allowed, n=1)
    if near:
        return near[0]
    stem = key.rstrip("0123456789")  # another index of the same name: d2 -> d1 (one controlled joint)
    same_stem = [a for a in allowed if stem and stem != key and a.rstrip("0123456789") == stem]
    if same_stem:
        return same_stem[0]
    shorter = [a for a in allowed if len(key) >= 2 and a.startswith(key)]  # a valid key cut short
    return min(shorter, key=len) if shorter else None


def _short(value) -> str:
    """repr of a bad value, cut to keep the message one short line."""
    r = repr(value)
    return r if len(r) <= 60 else r[:57] + "..."


def _key(where: str, key) -> str:
    return f"{where}.{key}" if where else str(key)


def _convert(value, tp, where: str, lim: Limits | None = None):
    """``value`` as type ``tp``; every number in it checked against ``lim`` (the field's range) on the way."""
    origin = typing.get_origin(tp)
    if tp is dict:  # a raw table, validated where it is used (per-controller overrides)
        if not isinstance(value, dict):
            raise ScenarioError(f"{where}: must be a table, got {type(value).__name__}")
        return _plain(value)
    if tp is GainsOverride:
        return GainsOverride.parse(value, where)
    if dataclasses.is_dataclass(tp):
        if tp is Signal and isinstance(value, (int, float)) and not isinstance(value, bool):
            v = _number(value, where)
            _field_limits(Signal, "offset").check(v, where, False)
            return Signal(offset=v)
        if tp is Signal and isinstance(value, str):
            from ._expr import parse
            parse(value, where)  # refused here, with the key, if it is not an allowed expression
            return Signal(expression=value)
        if not isinstance(value, dict):
            raise ScenarioError(f"{where}: must be a table, got {type(value).__name__}")
        return from_dict(tp, value, where)
    if origin is dict:
        ktp, vtp = typing.get_args(tp)
        if not isinstance(value, dict):
            raise ScenarioError(f"{where}: must be a table, got {type(value).__name__}")
        return {str(k): _convert(v, vtp, _key(where, k), lim) for k, v in value.items()}
    if origin is tuple:
        (etp, _) = typing.get_args(tp)
        if isinstance(value, (int, float)) and not isinstance(value, bool) and etp in (float, int):
            value = [value]
        if not isinstance(value, (list, tuple)):
            raise ScenarioError(f"{where}: must be a list, got {type(value).__name__}")
        return tuple(_convert(v, etp, f"{where}[{i}]", lim) for i, v in enumerate(value))
    if tp is float:
        v = _number(value, where)
        if lim is not None:
            lim.check(v, where, False)
        return v
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            if not (isinstance(value, float) and value.is_integer()):
                raise ScenarioError(f"{where}: must be an integer, got {_short(value)}")
            value = int(value)
        if lim is not None:
            lim.check(value, where, True)
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ScenarioError(f"{where}: must be a string, got {_short(value)}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ScenarioError(f"{where}: must be true or false, got {_short(value)}")
        return value
    raise TypeError(f"unsupported field type {tp!r}")  # pragma: no cover - schema bug


def _number(value, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{where}: must be a number, got {_short(value)}")
    v = float(value)
    if not math.isfinite(v):
        raise ScenarioError(f"{where}: must be finite, got {_short(value)}")
    return v


@functools.cache
def _field_limits(cls, name: str) -> Limits:
    return next(f.metadata["limits"] for f in dataclasses.fields(cls) if f.name == name)


@functools.cache
def _type_hints(cls) -> dict:
    """``typing.get_type_hints`` once per class: it compiles every string annotation on each call."""
    return typing.get_type_hints(cls)


def from_dict(cls, data: dict, where: str = ""):
    """Build dataclass ``cls`` from ``data``; unknown keys and wrong types are ScenarioErrors.

    ``where`` is the dotted key path of ``data`` ("" at the top); messages start with it.
    """
    hints = _type_hints(cls)
    fields = {f.metadata.get("key", f.name): f for f in dataclasses.fields(cls)}
    keys = {k: f.name for k, f in fields.items()}
    kwargs = {}
    for key, value in data.items():
        if key not in keys:
            at = f"{where}: " if where else ""
            raise ScenarioError(f"{at}unknown key {key!r}{_suggest(key, keys)}; allowed: {', '.join(sorted(keys))}")
        f = fields[key]
        kwargs[f.name] = _convert(value, hints[f.name], _key(where, key), f.metadata.get("limits"))
    return cls(**kwargs)


def to_dict(obj) -> dict:
    """Plain dict of a dataclass (tuples as lists), for TOML and for storing inside result files."""
    out = {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if f.metadata.get("omit_default") and v == _default(f):
            continue
        out[f.metadata.get("key", f.name)] = _plain(v)
    return out


def _default(f):
    return f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default


def _plain(v):
    if isinstance(v, GainsOverride):
        return v.table()
    if dataclasses.is_dataclass(v):
        return to_dict(v)
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, tuple):
        return [_plain(x) for x in v]
    return v


def merge(base: dict, override: dict) -> dict:
    """Recursive merge of plain dicts (override wins)."""
    out = dict(base)
    for k, v in override.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = merge(out[k], v)
        else:
            out[k] = v
    return out

