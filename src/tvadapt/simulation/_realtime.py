"""A controller for your own loop: ``make_controller(scenario).step(t, q, dq) -> tau``."""

from __future__ import annotations

from typing import TYPE_CHECKING

from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from .._types import ScenarioLike
    from ..controllers._design import Design

import numpy as np

from .._errors import ScenarioError
from ..controllers._build import build_design
from ..controllers._design import ControllerState, init_state
from ..scenarios import scenario as load_scenario
from ._step import step

_NDARRAY = np.ndarray
NO_DESIRED = np.empty((0, 0))  # the step evaluates the desired trajectory from its sines


class Controller:
    """Stateful wrapper around the pure ``step`` of :mod:`tvadapt.controllers._design`.

    Call :meth:`step` once per control period ``Ts`` (``self.Ts``) with the measured joint
    positions and velocities of *all* plant joints; it returns the torques of all joints
    (joints the controller does not close get the scenario's open-loop torque). The adaptive
    estimates are in :attr:`state`; :meth:`reset` starts again from the initial estimates.

    With numba (``engine = "auto"``), :meth:`step` runs the compiled
    :func:`tvadapt.engine._kernel.realtime_step_flat` on preallocated flat buffers (the
    desired trajectory evaluated from its sines inside), bitwise equal to ``law.step``; a
    trajectory with other signal kinds (ramps, expressions) or ``engine = "python"`` runs
    ``law.step`` itself.
    """

    def __init__(self, design: Design, engine: str = "auto"):
        if engine not in ENGINES:
            raise ScenarioError(f"engine: must be one of {', '.join(map(repr, ENGINES))}, got {str(engine)[:40]!r}")
        self.design = design
        self._state = init_state(design)
        self._K = None
        self._n = design.open_loop.shape[0]
        if engine != "python":
            from ..engine._build import NotCompilable, engine_for, numba_available
            from ..engine._pack import design_arrays, flat_design, flat_state, pure_sines
            if numba_available() and pure_sines(design.desired):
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

    def _sent_slice(self) -> tuple[int, int]:
        """Where the commands in flight (ControllerState.sent) live in the compiled step's work buffer, and how many."""
        from ..controllers._design import sent_length
        from ..engine._pack import sent_offset
        D = self.design
        return sent_offset(D.joints.shape[0], D.n_theta, len(D.order_phi), int(D.pmax)), sent_length(D)

    @property
    def state(self) -> ControllerState:
        """The law's state (a copy): the estimates ``theta``, the sample count and ``t0`` of the current interval, the
        commands in flight; assigning a :class:`~tvadapt.controllers.ControllerState` sets it (as saved from another
        controller of the same design)."""
        if self._K is None:
            return self._state
        R = self._R
        o, k = self._sent_slice()
        return ControllerState(R.theta.copy(), int(R.count[0]), float(R.t0[0]), R.work[o:o + k].copy())

    @state.setter
    def state(self, value: ControllerState) -> None:
        self._state = value
        if self._K is not None:
            self._R.theta[:] = value.theta
            self._R.count[0] = value.count
            self._R.t0[0] = value.t0
            o, k = self._sent_slice()
            self._R.work[o:o + k] = 0.0 if value.sent is None else value.sent

    def reset(self, t0: float = 0.0) -> None:
        """Start again from the initial estimates, the first interval beginning at ``t0``."""
        self.state = init_state(self.design, t0)

    def step(self, t: float, q: ArrayLike, dq: ArrayLike) -> np.ndarray:
        """Torques for all plant joints at time ``t`` from measured ``q``, ``dq`` (law (10)).

        Fast path: ``q`` and ``dq`` float64 NumPy vectors (what a loop reading sensors into arrays
        passes) go straight to the compiled step, which checks their length and finiteness
        itself; anything else is converted first, with the same one-line errors.
        """
        K = self._K
        if K is not None and type(q) is _NDARRAY and type(dq) is _NDARRAY:
            tau = np.empty(self._n)
            try:
                done = self._step(self._F, self._I, self._S, self._C, t, q, dq, tau, self._fns, NO_DESIRED)
            except TypeError:  # not float64 vectors, or t not a float: converted below
                done = 0
            if done == 1:
                return tau
        n = self._n
        q = np.ascontiguousarray(q, dtype=float)
        dq = np.ascontiguousarray(dq, dtype=float)
        if q.shape != (n,) or dq.shape != (n,):
            raise ValueError(f"q and dq must each have {n} entries (one per plant joint), got shapes {q.shape} and {dq.shape}")
        if not (np.isfinite(t) and np.all(np.isfinite(q)) and np.all(np.isfinite(dq))):
            raise ValueError(f"t, q and dq must be finite, got t = {t}, q = {q}, dq = {dq}")
        if K is not None:
            tau = np.empty(n)
            if self._step(self._F, self._I, self._S, self._C, float(t), q, dq, tau, self._fns, NO_DESIRED) == 1:
                return tau
        tau, self._state, _ = step(self.design, self._state, float(t), q, dq)
        return tau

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


ENGINES = ("auto", "compiled", "python")  # the first two: compiled when numba is there and the trajectory is pure sines


def make_controller(scenario: ScenarioLike, controller: str | None = None, engine: str = "auto") -> Controller:
    """The scenario's controller (or ``controller``, one of ``tvadapt.CONTROLLER_NAMES``); ``engine`` one of
    ``"auto"``, ``"compiled"``, ``"python"`` (checked before the scenario is read)."""
    if engine not in ENGINES:
        raise ScenarioError(f"engine: must be one of {', '.join(map(repr, ENGINES))}, got {str(engine)[:40]!r}")
    sc = load_scenario(scenario)
    return Controller(build_design(sc, controller, sc.plant), engine)
