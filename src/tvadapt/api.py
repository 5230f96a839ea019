"""A controller for your own loop: ``make_controller(scenario).step(t, q, dq) -> tau``."""

from __future__ import annotations

import numpy as np

from .controllers.factory import build_design
from .controllers.law import ControllerState, init_state, step
from .scenarios import scenario as load_scenario


class Controller:
    """Stateful wrapper around the pure ``step`` of :mod:`tvadapt.controllers.law`.

    Call :meth:`step` once per control period ``Ts`` (``self.Ts``) with the measured joint
    positions and velocities of *all* plant joints; it returns the torques of all joints
    (joints the controller does not close get the scenario's open-loop torque). The adaptive
    estimates are in :attr:`state`; :meth:`reset` starts again from the initial estimates.

    With numba (``engine = "auto"``), :meth:`step` runs the compiled
    :func:`tvadapt.engine.kernel.realtime_step` on preallocated state and work arrays (the
    desired trajectory evaluated from its sines inside), bitwise equal to ``law.step``; a
    trajectory with other signal kinds (ramps, expressions) or ``engine = "python"`` runs
    ``law.step`` itself.
    """

    def __init__(self, design, engine: str = "auto"):
        self.design = design
        self._state = init_state(design)
        self._K = None
        if engine != "python":
            from .engine.build import NotCompilable, kernel_namespace, numba_available
            from .engine.pack import design_arrays, pure_sines, realtime_state
            if numba_available() and pure_sines(design.desired):
                try:
                    self._K = kernel_namespace(None, design.model, compiled=True)
                except NotCompilable:
                    self._K = None
            if self._K is not None:
                self._A = design_arrays(design)
                self._R = realtime_state(design)
                self._n = design.open_loop.shape[0]

    @property
    def Ts(self) -> float:
        return self.design.Ts

    @property
    def name(self) -> str:
        return self.design.name

    @property
    def compiled(self) -> bool:
        return self._K is not None

    @property
    def state(self) -> ControllerState:
        if self._K is None:
            return self._state
        R = self._R
        return ControllerState(R.theta.copy(), int(R.count[0]), float(R.t0[0]))

    @state.setter
    def state(self, value: ControllerState) -> None:
        self._state = value
        if self._K is not None:
            self._R.theta[:] = value.theta
            self._R.count[0] = value.count
            self._R.t0[0] = value.t0

    def reset(self, t0: float = 0.0) -> None:
        self.state = init_state(self.design, t0)

    def step(self, t: float, q, dq) -> np.ndarray:
        """Torques for all plant joints at time ``t`` from measured ``q``, ``dq`` (law (10))."""
        n = self.design.open_loop.shape[0]
        q = np.ascontiguousarray(q, dtype=float)
        dq = np.ascontiguousarray(dq, dtype=float)
        if q.shape != (n,) or dq.shape != (n,):
            raise ValueError(f"q and dq must each have {n} entries (one per plant joint), got shapes {q.shape} and {dq.shape}")
        if self._K is not None:
            tau = np.empty(n)
            if self._K.realtime_step(self._A, self._R, float(t), q, dq, tau):
                return tau
        if not (np.isfinite(t) and np.all(np.isfinite(q)) and np.all(np.isfinite(dq))):
            raise ValueError(f"t, q and dq must be finite, got t = {t}, q = {q}, dq = {dq}")
        tau, self._state, _ = step(self.design, self._state, float(t), q, dq)
        return tau

    @property
    def estimates(self) -> dict[str, float]:
        return dict(zip(self.design.theta_names, self.state.theta.tolist(), strict=True))


def make_controller(scenario, controller: str | None = None, engine: str = "auto") -> Controller:
    """The scenario's controller (or ``controller``, one of ``tvadapt.CONTROLLER_NAMES``)."""
    sc = load_scenario(scenario)
    return Controller(build_design(sc, controller, sc.plant), engine)
