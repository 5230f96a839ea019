"""A controller for your own loop: ``make_controller(scenario).step(t, q, dq) -> tau``."""

from __future__ import annotations

import numpy as np

from .controllers.factory import build_design
from .controllers.law import init_state, step
from .scenarios import scenario as load_scenario


class Controller:
    """Stateful wrapper around the pure ``step`` of :mod:`tvadapt.controllers.law`.

    Call :meth:`step` once per control period ``Ts`` (``self.Ts``) with the measured joint
    positions and velocities of *all* plant joints; it returns the torques of all joints
    (joints the controller does not close get the scenario's open-loop torque). The adaptive
    estimates are in :attr:`state`; :meth:`reset` starts again from the initial estimates.
    """

    def __init__(self, design):
        self.design = design
        self.state = init_state(design)

    @property
    def Ts(self) -> float:
        return self.design.Ts

    @property
    def name(self) -> str:
        return self.design.name

    def reset(self, t0: float = 0.0) -> None:
        self.state = init_state(self.design, t0)

    def step(self, t: float, q, dq) -> np.ndarray:
        """Torques for all plant joints at time ``t`` from measured ``q``, ``dq`` (law (10))."""
        n = self.design.open_loop.shape[0]
        q = np.asarray(q, dtype=float)
        dq = np.asarray(dq, dtype=float)
        if q.shape != (n,) or dq.shape != (n,):
            raise ValueError(f"q and dq must each have {n} entries (one per plant joint), got shapes {q.shape} and {dq.shape}")
        if not (np.isfinite(t) and np.all(np.isfinite(q)) and np.all(np.isfinite(dq))):
            raise ValueError(f"t, q and dq must be finite, got t = {t}, q = {q}, dq = {dq}")
        tau, self.state, _ = step(self.design, self.state, float(t), q, dq)
        return tau

    @property
    def estimates(self) -> dict[str, float]:
        return dict(zip(self.design.theta_names, self.state.theta.tolist(), strict=True))


def make_controller(scenario, controller: str | None = None) -> Controller:
    """The scenario's controller (or ``controller``, one of ``tvadapt.CONTROLLER_NAMES``)."""
    sc = load_scenario(scenario)
    return Controller(build_design(sc, controller, sc.plant))
