"""Jerk-limited motion through waypoints, generated online by Ruckig (extra ``planner``: ``pip install 'tvadapt[planner]'``).

:class:`Planner` is the motion a robot's planner sends: one ``Ruckig.update`` per control tick (``InputParameter``,
``OutputParameter``), the waypoints taken in turn, each reached at rest (velocity and acceleration 0), held for
``dwell`` s (a whole number of ticks; the first waypoint, where the motion starts, too) before the next; per joint a
maximum velocity, acceleration and jerk. Ruckig's community edition has no intermediate waypoints offline, so the
targets are sequenced here: one Ruckig target per waypoint, the next one given when the last update says Finished.
The tick that finishes a move is the waypoint itself (Ruckig's end state differs from it by rounding), so every move
starts exactly at rest on its waypoint.

:meth:`Planner.step` returns the rows q_d, dq_d, ddq_d (3, nc) that ``Controller.step(t, q, dq, desired=rows)`` takes:
those of the time the torque applies, ``lookahead`` ticks ahead (``design.lookahead``). An update advances one tick
(it returns the state ``Ts`` after its input), so the k-th call (from 0) returns tick k + lookahead.

:class:`MotionBank` is the same motion as a scenario's desired trajectory (``[control.motion]``): the bank interface of
:class:`tvadapt.scenarios._signals.SineBank` (``values``, ``value``, ``derivative``, ``derivative_bound``, ...). On the
control grid (t = k Ts, within 1e-9 Ts) its values are the rows a :class:`Planner` with the same settings gives at
tick k, bit for bit (it runs one, lazily, as far as it is asked); between ticks, the move's own Ruckig trajectory
(computed offline from the waypoint, ``Trajectory.at_time``), which the online rows follow to rounding. Its derivative
bounds are exact: the moves' profiles' extrema (``Trajectory.profiles``: per phase its duration, jerk and start
acceleration, velocity, position; ``position_extrema`` for the position), and never below a tabulated grid value.
The jerk is piecewise constant, so a bound of order 4 or more is inf (as for a ramp, docs/scenarios.md).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._errors import ScenarioError
from ._schema import Motion

INSTALL = "pip install 'tvadapt[planner]'"
GRID_TOLERANCE = 1e-9  # a time within this many periods (times the tick index) of tick k is tick k (k Ts + L Ts vs (k+L) Ts)


def _ruckig(where: str):
    try:
        import ruckig
    except ImportError:
        raise ScenarioError(f"{where}: needs Ruckig (online trajectories): {INSTALL}") from None
    return ruckig


def _vector(v, n: int | None, where: str, positive: bool) -> np.ndarray:
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise ScenarioError(f"{where}: must be a list of numbers, got {str(v)[:40]!r}") from None
    if a.ndim == 0:
        a = a.reshape(1)
    if a.ndim != 1 or (n is not None and a.shape[0] != n):
        raise ScenarioError(f"{where}: needs {n} number(s), one per controlled joint, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ScenarioError(f"{where}: must be finite, got {a.tolist()}")
    if positive and not np.all(a > 0):
        raise ScenarioError(f"{where}: every entry must be > 0, got {a.tolist()}")
    return a


@dataclass(frozen=True)
class MotionSettings:
    """A checked motion: waypoints (W, n), the per-joint limits, the dwell in ticks, the period."""

    waypoints: np.ndarray
    max_velocity: np.ndarray
    max_acceleration: np.ndarray
    max_jerk: np.ndarray
    dwell_ticks: int
    Ts: float

    @property
    def n(self) -> int:
        return int(self.waypoints.shape[1])


def motion_settings(waypoints, max_velocity, max_acceleration, max_jerk, Ts: float, dwell: float = 0.0,
                    n: int | None = None, where: str = "") -> MotionSettings:
    """The arguments checked, each bad one a one-line ScenarioError naming it (``where`` prefixes the names)."""
    at = f"{where}." if where else ""
    if not (isinstance(Ts, (int, float)) and not isinstance(Ts, bool) and math.isfinite(Ts) and Ts > 0):
        raise ScenarioError(f"{at}Ts: must be a number > 0 (the control period, s), got {Ts!r}")
    try:
        W = np.asarray(waypoints, dtype=float)
    except (TypeError, ValueError):
        raise ScenarioError(f"{at}waypoints: must be a list of waypoints, each a list of one number per controlled joint") from None
    if W.ndim == 1 and n == 1:
        W = W.reshape(-1, 1)
    if W.ndim != 2 or W.shape[0] == 0 or (n is not None and W.shape[1] != n):
        want = f"{n} number(s)" if n is not None else "the same number of joints"
        raise ScenarioError(f"{at}waypoints: must be a non-empty list of waypoints, each {want} (one per controlled joint), "
                            f"got shape {W.shape}")
    if not np.all(np.isfinite(W)):
        raise ScenarioError(f"{at}waypoints: must be finite")
    nj = W.shape[1]
    v = _vector(max_velocity, nj, f"{at}max_velocity", True)
    a = _vector(max_acceleration, nj, f"{at}max_acceleration", True)
    j = _vector(max_jerk, nj, f"{at}max_jerk", True)
    if isinstance(dwell, bool) or not isinstance(dwell, (int, float)) or not math.isfinite(dwell) or dwell < 0:
        raise ScenarioError(f"{at}dwell: must be a number >= 0 (s), got {dwell!r}")
    ticks = int(round(dwell / Ts))
    return MotionSettings(np.ascontiguousarray(W), v, a, j, ticks, float(Ts))


class Planner:
    """Online jerk-limited motion through ``waypoints`` (module docstring): ``step()`` once per control tick returns
    the rows (3, n) ``Controller.step(t, q, dq, desired=rows)`` takes for that tick (``lookahead`` ticks ahead).

    ``waypoints``: a list of waypoints, each one position per controlled joint (the first is where the motion starts);
    ``max_velocity``, ``max_acceleration``, ``max_jerk``: one limit > 0 per controlled joint; ``Ts``: the control period
    (s); ``dwell``: s held at each waypoint (rounded to whole ticks); ``lookahead``: the controller's
    ``design.lookahead``. :meth:`for_controller` reads them all from a controller whose scenario has a motion.
    """

    def __init__(self, waypoints, max_velocity, max_acceleration, max_jerk, Ts: float, dwell: float = 0.0,
                 lookahead: int = 0, *, where: str = ""):
        self.settings = motion_settings(waypoints, max_velocity, max_acceleration, max_jerk, Ts, dwell, where=where)
        if isinstance(lookahead, bool) or not isinstance(lookahead, (int, np.integer)) or lookahead < 0:
            raise ScenarioError(f"{f'{where}.' if where else ''}lookahead: must be an integer >= 0 (samples), got {lookahead!r}")
        self.lookahead = int(lookahead)
        self._where = where or "Planner"
        self.reset()

    @classmethod
    def for_controller(cls, controller: Any) -> Planner:
        """The planner of a controller (``tvadapt.make_controller``) whose scenario has a ``[control.motion]``: its
        waypoints, limits and dwell, the controller's period and lookahead."""
        bank = controller.design.desired
        if not isinstance(bank, MotionBank):
            raise ScenarioError("Planner.for_controller: the controller's scenario has no [control.motion] (its trajectory is control.desired)")
        s = bank.settings
        return cls(s.waypoints, s.max_velocity, s.max_acceleration, s.max_jerk, s.Ts, s.dwell_ticks * s.Ts,
                   int(controller.design.lookahead))

    def reset(self) -> None:
        """Back to tick 0: at rest on the first waypoint."""
        rk = _ruckig(self._where)
        s = self.settings
        n = s.n
        self._rk = rk
        self._otg = rk.Ruckig(n, s.Ts)
        self._inp = rk.InputParameter(n)
        self._out = rk.OutputParameter(n)
        self._inp.max_velocity = s.max_velocity.tolist()
        self._inp.max_acceleration = s.max_acceleration.tolist()
        self._inp.max_jerk = s.max_jerk.tolist()
        self._inp.target_velocity = [0.0] * n
        self._inp.target_acceleration = [0.0] * n
        self.rows = np.zeros((3, n))  # the state at tick self.tick_generated
        self.rows[0] = s.waypoints[0]
        self.tick_generated = 0
        self.target = 0  # the waypoint held (or, moving, the one moved to)
        self.moving = False
        self.hold_left = s.dwell_ticks
        self.move_starts: list[int] = []  # the tick each move leaves its waypoint (its first update's input)
        self._calls = 0

    @property
    def done(self) -> bool:
        """At rest on the last waypoint: the motion is over (it holds there)."""
        return not self.moving and self.target == self.settings.waypoints.shape[0] - 1

    def advance(self) -> np.ndarray:
        """One tick: the state Ts later (one Ruckig update while moving); returns the planner's rows array (not a copy)."""
        s = self.settings
        if not self.moving:
            if self.hold_left > 0 or self.done:
                self.hold_left = max(self.hold_left - 1, 0)
                self.tick_generated += 1
                return self.rows
            self.target += 1  # leave the waypoint held, at rest, for the next one
            inp = self._inp
            inp.current_position = self.rows[0].tolist()
            inp.current_velocity = [0.0] * s.n
            inp.current_acceleration = [0.0] * s.n
            inp.target_position = s.waypoints[self.target].tolist()
            self.moving = True
            self.move_starts.append(self.tick_generated)
        res = self._otg.update(self._inp, self._out)
        if res == self._rk.Result.Finished:  # this tick is the waypoint: at rest exactly
            self.rows[0] = s.waypoints[self.target]
            self.rows[1] = 0.0
            self.rows[2] = 0.0
            self.moving = False
            self.hold_left = s.dwell_ticks
        elif res == self._rk.Result.Working:
            out = self._out
            self.rows[0] = out.new_position
            self.rows[1] = out.new_velocity
            self.rows[2] = out.new_acceleration
            out.pass_to_input(self._inp)
        else:
            raise ScenarioError(f"{self._where}: Ruckig could not plan the move to waypoint {self.target} ({res})")
        self.tick_generated += 1
        return self.rows

    def step(self) -> np.ndarray:
        """The rows q_d, dq_d, ddq_d (3, n) for the next control tick: the k-th call (from 0) returns the state at
        (k + lookahead) Ts, the time that tick's torque applies. A new array each call."""
        want = self._calls + self.lookahead
        while self.tick_generated < want:
            self.advance()
        self._calls += 1
        return self.rows.copy()


def _phase_sup(P, order: int) -> float:
    """sup |d^order p / dt^order| over one DOF's profile (its brake phases and its seven phases), orders 1..3: each
    phase has a constant jerk, so the acceleration is linear, the velocity quadratic (an extremum where a = 0)."""
    best = 0.0
    for ph in (P.brake, P):
        t, j, a, v = ph.t, ph.j, ph.a, ph.v
        for k in range(len(t)):
            if not t[k] > 0.0:
                continue
            if order == 3:
                best = max(best, abs(j[k]))
            elif order == 2:
                best = max(best, abs(a[k]), abs(a[k] + j[k] * t[k]))
            else:
                tk, ak, vk, jk = t[k], a[k], v[k], j[k]
                best = max(best, abs(vk), abs(vk + ak * tk + 0.5 * jk * tk * tk))
                if jk != 0.0 and 0.0 < -ak / jk < tk:
                    best = max(best, abs(vk - 0.5 * ak * ak / jk))
    return best


def _jerk_at(P, tau: float) -> float:
    """The jerk of one DOF's profile at local time ``tau`` (brake phases first, then the seven)."""
    for ph in (P.brake, P):
        for k in range(len(ph.t)):
            if tau < ph.t[k]:
                return float(ph.j[k])
            tau -= ph.t[k]
    return 0.0


@dataclass(frozen=True)
class MotionJoint:
    """One component of a :class:`MotionBank`: a controlled joint's part of the motion (not sines: the compiled step
    and the export's ``<prefix>_step`` do not evaluate it, ``engine.pack.compiled_trajectory``)."""

    joint: int
    motion: Motion


class MotionBank:
    """The desired trajectory of a ``[control.motion]`` (module docstring): the SineBank interface."""

    def __init__(self, motion: Motion, n: int, Ts: float, horizon: float | None = None, where: str = "control.motion"):
        self.motion = motion
        self.settings = motion_settings(motion.waypoints, motion.max_velocity, motion.max_acceleration, motion.max_jerk,
                                        Ts, motion.dwell, n=n, where=where)
        self.horizon = horizon
        self._where = where
        self.signals = tuple(MotionJoint(a, motion) for a in range(n))
        W = self.settings.waypoints
        self.constant = bool(np.all(W == W[0]))
        # no sines and no ramps: the design fields of the compiled trajectory (engine.pack.DESIGN_FIELDS) are empty
        self.offset = np.zeros(n)
        self.A = np.zeros((n, 1))
        self.w = np.zeros((n, 1))
        self.ph = np.zeros((n, 1))
        self.r_start = self.r_dur = self.r_change = np.zeros((n, 0))
        self.has_ramps = False
        self.exprs = [None] * n
        self._planner = Planner(W, self.settings.max_velocity, self.settings.max_acceleration, self.settings.max_jerk,
                                self.settings.Ts, self.settings.dwell_ticks * self.settings.Ts, where=where)
        self._table = [self._planner.rows.copy()]  # the rows at tick 0, 1, ...
        self._moves: list[Any] = []  # per move, its offline Ruckig trajectory (computed when first needed)

    def __len__(self) -> int:
        return self.settings.n

    # --- the rows on the grid: the online planner's, run lazily --------------------------------------------------
    def _ensure(self, k: int) -> None:
        """Tabulate up to tick ``k`` (or to the end of the motion, after which it holds)."""
        P, T = self._planner, self._table
        while len(T) <= k and not (P.done and P.hold_left == 0):
            T.append(P.advance().copy())

    def _row(self, k: int) -> np.ndarray:
        if k <= 0:
            return self._table[0]
        self._ensure(k)
        return self._table[min(k, len(self._table) - 1)]

    def _tick(self, t: float) -> int | None:
        """The tick index of ``t`` if ``t`` is on the grid, else None."""
        Ts = self.settings.Ts
        k = round(t / Ts)
        return int(k) if abs(t - k * Ts) <= GRID_TOLERANCE * Ts * max(1, abs(k)) else None

    # --- between ticks: the move's offline trajectory ------------------------------------------------------------
    def _move(self, i: int):
        while len(self._moves) <= i:
            m = len(self._moves)
            rk = _ruckig(self._where)
            s, n = self.settings, self.settings.n
            inp = rk.InputParameter(n)
            inp.current_position = s.waypoints[m].tolist()
            inp.current_velocity = inp.current_acceleration = [0.0] * n
            inp.target_position = s.waypoints[m + 1].tolist()
            inp.target_velocity = inp.target_acceleration = [0.0] * n
            inp.max_velocity, inp.max_acceleration, inp.max_jerk = (x.tolist() for x in (s.max_velocity, s.max_acceleration, s.max_jerk))
            traj = rk.Trajectory(n)
            res = rk.Ruckig(n).calculate(inp, traj)
            if res not in (rk.Result.Working, rk.Result.Finished):
                raise ScenarioError(f"{self._where}: Ruckig could not plan the move to waypoint {m + 1} ({res})")
            self._moves.append(traj)
        return self._moves[i]

    def _between(self, t: float, order: int) -> np.ndarray:
        """The state (order 0-3) at a time off the grid: the move under way at ``t`` (its offline trajectory), or the
        waypoint held."""
        s = self.settings
        P = self._planner
        self._ensure(int(math.floor(t / s.Ts)) + 1)
        starts = [k * s.Ts for k in P.move_starts]
        i = bisect.bisect_right(starts, t) - 1
        if i < 0:
            return s.waypoints[0].copy() if order == 0 else np.zeros(s.n)
        traj = self._move(i)
        tau = t - starts[i]
        if tau >= traj.duration:
            return s.waypoints[i + 1].copy() if order == 0 else np.zeros(s.n)
        if order >= 3:
            if order > 3:
                return np.zeros(s.n)
            return np.array([_jerk_at(traj.profiles[0][a], tau) for a in range(s.n)])
        return np.array(traj.at_time(tau)[order], dtype=float)

    # --- the SineBank interface ----------------------------------------------------------------------------------
    def derivative(self, t: float, order: int) -> np.ndarray:
        if not math.isfinite(t):  # as a sum of sines gives it: NaN, which the step refuses ("t ... must be finite")
            return np.full(self.settings.n, math.nan)
        k = self._tick(float(t))
        if k is not None and order <= 2:
            return self._row(k)[order].copy()
        return self._between(float(t), order)

    def value(self, t: float) -> np.ndarray:
        return self.derivative(t, 0)

    def values(self, t, order: int = 0) -> np.ndarray:
        """All components at many times: shape (len(t), n) (the grid's rows gathered, the times between evaluated)."""
        t = np.asarray(t, float).reshape(-1)
        Ts = self.settings.Ts
        finite = np.isfinite(t)
        k = np.clip(np.rint(np.where(finite, t, 0.0) / Ts), -1.0, 2.0**53)  # past 2^53 ticks: the motion's end, held
        grid = finite & (np.abs(np.where(finite, t, 0.0) - k * Ts) <= GRID_TOLERANCE * Ts * np.maximum(1.0, np.abs(k)))
        out = np.empty((t.shape[0], self.settings.n))
        if order <= 2 and grid.any():
            top = int(k[grid].max())
            self._ensure(top)
            rows = np.array(self._table)
            out[grid] = rows[np.clip(k[grid].astype(np.int64), 0, rows.shape[0] - 1), order]
        else:
            grid[:] = False
        for i in np.flatnonzero(~grid):
            out[i] = self._between(float(t[i]), order) if math.isfinite(t[i]) else math.nan
        return out

    def derivative_bound(self, order: int, horizon: float | None = None) -> np.ndarray:
        """sup |q_d^(order)| per component: the moves' exact extrema (their Ruckig profiles, ``position_extrema`` for
        order 0), and at least every grid value up to the horizon (default the bank's; else the whole motion)."""
        s = self.settings
        if order >= 4:
            return np.full(s.n, 0.0 if self.constant else math.inf)
        out = np.abs(s.waypoints).max(axis=0) if order == 0 else np.zeros(s.n)
        for i in range(s.waypoints.shape[0] - 1):
            traj = self._move(i)
            for a in range(s.n):
                if order == 0:
                    e = traj.position_extrema[a]
                    out[a] = max(out[a], abs(e.min), abs(e.max))
                else:
                    out[a] = max(out[a], _phase_sup(traj.profiles[0][a], order))
        if order <= 2:
            h = horizon if horizon is not None else self.horizon
            last = int(math.ceil(h / s.Ts)) + 1 if h is not None else None
            if last is None:
                self._ensure(1 << 62)
            else:
                self._ensure(last)
            rows = np.array(self._table[: None if last is None else last + 1])
            out = np.maximum(out, np.abs(rows[:, order, :]).max(axis=0))
        return out
