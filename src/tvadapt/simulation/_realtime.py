"""A controller for your own loop: ``make_controller(scenario).step(t, q, dq) -> tau``."""

from __future__ import annotations

from typing import TYPE_CHECKING

from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from .._types import ScenarioLike
    from ..controllers._design import Design

import math
import numbers

import numpy as np

from .._errors import ScenarioError
from ..controllers._build import build_design
from ..controllers._design import ControllerState, init_state
from ..scenarios import scenario as load_scenario
from ._step import desired_at, refused_message, step

_NDARRAY = np.ndarray
NO_DESIRED = np.empty((0, 0))  # the step evaluates the desired trajectory from its sines


def _real(t) -> bool:
    return isinstance(t, numbers.Real)


class Controller:
    """Stateful wrapper around the pure ``step`` of :mod:`tvadapt.controllers._design`.

    Call :meth:`step` once per control period ``Ts`` (``self.Ts``) with the measured joint
    positions and velocities of *all* plant joints; it returns the torques of all joints
    (joints the controller does not close get the scenario's open-loop torque). The adaptive
    estimates are in :attr:`state`; :meth:`reset` starts again from the initial estimates.

    With numba (``engine = "auto"``), :meth:`step` runs the compiled
    :func:`tvadapt.engine._kernel.realtime_step_flat` on preallocated flat buffers, bitwise equal to
    :func:`tvadapt.simulation._step.step` run by Python (``engine = "python"``), for every model and every
    trajectory: a planner's (``step(t, q, dq, desired=rows)``), or the scenario's own, evaluated from its
    sines inside the compiled step, or for other signal kinds (ramps, expressions) by
    :func:`tvadapt.simulation._step.desired_at` and passed to it.
    """

    def __init__(self, design: Design, engine: str = "auto"):
        if engine not in ENGINES:
            raise ScenarioError(f"engine: must be one of {', '.join(map(repr, ENGINES))}, got {str(engine)[:40]!r}")
        self.design = design
        self._state = init_state(design)  # the Python step's state; the compiled step keeps its own (self._R) instead
        self._K = None
        self._n = design.open_loop.shape[0]
        self._nc = design.joints.shape[0]
        from ..engine._pack import compiled_trajectory
        self._sines = compiled_trajectory(design.desired)  # the compiled step evaluates the trajectory itself
        if engine != "python":
            from ..engine._build import NotCompilable, engine_for, numba_available
            from ..engine._pack import design_arrays, flat_design, flat_state
            if numba_available():
                try:
                    self._K = engine_for(None, design.model, compiled=True)
                    self._K.check(design_arrays(design))
                except NotCompilable:
                    self._K = None
            if self._K is not None:
                # the frozen design and the state as four flat buffers (engine.pack.flat_design, flat_state):
                # unboxing them costs a fraction of the ~47 arrays of the named tuples
                self._F, self._I = flat_design(design_arrays(design))
                self._S, self._C, self._R = flat_state(design)
                self._warm_up()
                self._state = None  # type: ignore[assignment]  # one copy of the state: self._R

    def _warm_up(self) -> None:
        """Compile (or load from numba's cache) the step for float64 vectors on copies of the state, then
        forbid further compiles: an argument of another type (a strided view, an int time) then raises
        TypeError in the dispatcher, and :meth:`step` converts it instead of compiling a new version.

        The step is the generic kernel's entry (one compiled function for every model); the model's
        functions and the law are the int64 array of C addresses ``self._fns`` passed with each call."""
        K = self._K
        assert K is not None  # called only with the compiled step
        n = self._n
        K.realtime_step_flat(self._F, self._I, self._S.copy(), self._C.copy(), 0.0, np.zeros(n), np.zeros(n), np.empty(n))
        self._step = K.kernel.realtime_step_flat
        self._fns = K.fns
        self._step.disable_compile()

    @property
    def Ts(self) -> float:
        """The control period in seconds: call :meth:`step` once per ``Ts``."""
        return self.design.Ts

    @property
    def name(self) -> str:
        """The controller's name (one of ``tvadapt.CONTROLLER_NAMES``)."""
        return self.design.name

    @property
    def compiled(self) -> bool:
        """Whether :meth:`step` runs the compiled step (numba and a trajectory of sines) rather than ``law.step``."""
        return self._K is not None

    @property
    def state(self) -> ControllerState:
        """The law's state (a copy): the estimates ``theta``, the sample count and ``t0`` of the current interval, the
        commands in flight; assigning a :class:`~tvadapt.controllers.ControllerState` sets it (as saved from another
        controller of the same design)."""
        if self._K is None:
            return self._state
        R = self._R
        from ..controllers._design import sent_length
        return ControllerState(R.theta.copy(), int(R.count[0]), float(R.t0[0]), R.sent[:sent_length(self.design)].copy())

    @state.setter
    def state(self, value: ControllerState) -> None:
        if self._K is None:
            self._state = value
        else:  # one copy of the state: the compiled step's buffers (engine.layout.REALTIME_STATE)
            self._R.theta[:] = value.theta
            self._R.count[0] = value.count
            self._R.t0[0] = value.t0
            from ..controllers._design import sent_length
            k = sent_length(self.design)
            self._R.sent[:] = 0.0
            self._R.sent[:k] = 0.0 if value.sent is None else value.sent

    def reset(self, t0: float = 0.0) -> None:
        """Start again from the initial estimates, the first interval beginning at ``t0``."""
        self.state = init_state(self.design, t0)

    def step(self, t: float, q: ArrayLike, dq: ArrayLike, desired: ArrayLike | None = None) -> np.ndarray:
        """Torques for all plant joints at time ``t`` from measured ``q``, ``dq`` (law (10)).

        ``desired``: a planner's trajectory, the rows q_d, dq_d, ddq_d (shape (3, nc)) of the controlled joints
        (``self.design.joints``, in that order) at ``t + lookahead Ts``, the time the torque applies (the same
        as at ``t`` without lookahead); None: the scenario's own trajectory.

        Fast path: ``q``, ``dq`` (and ``desired``) float64 NumPy arrays (what a loop reading sensors into arrays
        passes) go straight to the compiled step, which checks their shapes and finiteness itself; anything
        else is converted first, with the same one-line errors. A finite measurement whose torque would not be finite
        or exceed ``tvadapt.engine._kernel.TORQUE_BOUND`` (1e150), or whose new estimates would not be finite, is
        refused with a one-line ValueError, the state unchanged (docs/reliability.md).
        """
        K = self._K
        if desired is None:
            rows = NO_DESIRED if self._sines else desired_at(self.design, float(t) if _real(t) else math.nan)
        else:
            rows = desired if type(desired) is _NDARRAY and desired.dtype == np.float64 else self._rows(desired)
        if K is not None and type(q) is _NDARRAY and type(dq) is _NDARRAY:
            tau = np.empty(self._n)
            try:
                done = self._step(self._F, self._I, self._S, self._C, t, q, dq, tau, self._fns, rows)
            except TypeError:  # not float64 vectors, or t not a float: converted below
                done = 0
            if done == 1:
                return tau
            if done == 3:  # kernel.REFUSED_STEP: the result refused, the state unchanged
                raise ValueError(refused_message(t, q, dq))
        n = self._n
        q = np.ascontiguousarray(q, dtype=float)
        dq = np.ascontiguousarray(dq, dtype=float)
        if q.shape != (n,) or dq.shape != (n,):
            raise ValueError(f"q and dq must each have {n} entries (one per plant joint), got shapes {q.shape} and {dq.shape}")
        if not (_real(t) and np.isfinite(t) and np.all(np.isfinite(q)) and np.all(np.isfinite(dq))):
            raise ValueError(f"t, q and dq must be finite, got t = {t}, q = {q}, dq = {dq}")
        if rows is not NO_DESIRED:
            rows = self._rows(rows)
        if K is not None:
            tau = np.empty(n)
            code = self._step(self._F, self._I, self._S, self._C, float(t), q, dq, tau, self._fns, rows)
            if code == 3:
                raise ValueError(refused_message(t, q, dq))
            if code != 1:  # the inputs were checked above: the state's buffers themselves are wrong
                raise RuntimeError(f"the compiled step refused checked inputs (code {code}): its state buffers do not "
                                   "match the design (engine.layout.REALTIME_STATE)")
            return tau
        tau, self._state, _ = step(self.design, self._state, float(t), q, dq, None if rows is NO_DESIRED else rows)
        return tau

    def _rows(self, desired) -> np.ndarray:
        """``desired`` as the step takes it: a C-contiguous float64 (3, nc) array of finite numbers, or a one-line
        ValueError naming what is wrong."""
        nc = self._nc
        try:
            rows = np.ascontiguousarray(desired, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"desired: must be numbers, shape (3, {nc}) (rows q_d, dq_d, ddq_d of the controlled joints), "
                             f"got {type(desired).__name__}") from None
        if rows.shape != (3, nc):
            raise ValueError(f"desired: must have shape (3, {nc}) (rows q_d, dq_d, ddq_d of the controlled joints "
                             f"{self.design.joints.tolist()}), got shape {rows.shape}")
        if not np.all(np.isfinite(rows)):
            r, a = (int(i) for i in np.argwhere(~np.isfinite(rows))[0])
            raise ValueError(f"desired: must be finite, got {rows[r, a]} in row {('q_d', 'dq_d', 'ddq_d')[r]} of controlled "
                             f"joint {int(self.design.joints[a])}")
        return rows

    def to_iosys(self, name: str = "ctrl"):
        """This controller as a discrete-time ``control.NonlinearIOSystem`` (python-control; ``dt = Ts``): inputs the
        measured q and dq of every plant joint, outputs the torques, state the estimates, count and t0
        (:mod:`tvadapt.simulation._iosys`; its initial state is ``tvadapt.simulation._iosys.initial_state(self.design)``)."""
        from ._iosys import controller_iosys
        return controller_iosys(self.design, name)

    @property
    def estimates(self) -> dict[str, float]:
        """The current estimates by name (``{"k0[I]": ..., "l1[d1]": ...}``, docs/conventions.md)."""
        return dict(zip(self.design.theta_names, self.state.theta.tolist(), strict=True))


ENGINES = ("auto", "compiled", "python")  # the first two: compiled when numba is there (every model, every trajectory)


def make_controller(scenario: ScenarioLike, controller: str | None = None, engine: str = "auto") -> Controller:
    """The scenario's controller (or ``controller``, one of ``tvadapt.CONTROLLER_NAMES``); ``engine`` one of
    ``"auto"``, ``"compiled"``, ``"python"`` (checked before the scenario is read)."""
    if engine not in ENGINES:
        raise ScenarioError(f"engine: must be one of {', '.join(map(repr, ENGINES))}, got {str(engine)[:40]!r}")
    sc = load_scenario(scenario)
    return Controller(build_design(sc, controller, sc.plant), engine)
