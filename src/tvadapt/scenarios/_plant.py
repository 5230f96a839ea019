"""The simulated plant: a model (1) with its true, possibly time-varying, numbers."""

from __future__ import annotations

import numpy as np

from ..engine import _kernel as kernel
from ..models import MechanicalModel, friction_torque
from ._schema import Plant as PlantSpec
from ._schema import Signal
from ._signals import AffineBank, SineBank


class Plant:
    """True plant: ``model`` plus phi(t), d(t), friction ``[fv.., fc..]`` and the initial state."""

    def __init__(self, model: MechanicalModel, phi: SineBank | AffineBank, disturbance: SineBank,
                 friction: np.ndarray, q0: np.ndarray, dq0: np.ndarray):
        self.model = model
        self.n = model.n
        self.phi = phi
        self.dist = disturbance
        self.friction = np.asarray(friction, float)
        self.q0 = np.asarray(q0, float)
        self.dq0 = np.asarray(dq0, float)

    @classmethod
    def from_spec(cls, spec: PlantSpec) -> Plant:
        from ._robot import plant_model
        model = plant_model(spec)  # a registered model, or the URDF's
        n = model.n
        phi: SineBank | AffineBank
        if spec.physical:  # a derived model's phi(t) = phi0 + B p(t) from its physical quantities p
            phi = AffineBank(model.phi0, model.phi_B, SineBank([spec.physical[k] for k in model.physical_names]))  # type: ignore[attr-defined]  # a derived model's
        else:  # a URDF robot's parameters not given are the URDF's values
            own = dict(zip(model.parameter_names, model.parameters_of(), strict=True)) if spec.urdf else {}  # type: ignore[attr-defined]  # a ChainModel's
            phi = SineBank([spec.parameters[name] if name in spec.parameters else Signal(offset=float(own[name]))
                            for name in model.parameter_names])
        dist = SineBank(spec.disturbance) if spec.disturbance else SineBank([Signal()] * n)
        fv = np.asarray(spec.viscous or [0.0] * n, float)
        fc = np.asarray(spec.coulomb or [0.0] * n, float)
        return cls(model, phi, dist, np.concatenate([fv, fc]),
                   np.asarray(spec.q0 or [0.0] * n), np.asarray(spec.dq0 or [0.0] * n))

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return self.model.parameter_names

    # the model's structure, so that a plant is "one of the models"
    def mass_matrix(self, q, phi):
        return self.model.mass_matrix(q, phi)

    def coriolis_matrix(self, q, dq, phi):
        return self.model.coriolis_matrix(q, dq, phi)

    def gravity(self, q, phi):
        return self.model.gravity(q, phi)

    def regressor(self, q, dq, dqr, ddqr):
        return self.model.regressor(q, dq, dqr, ddqr)

    def inertia_regressor(self, q, x):
        return self.model.inertia_regressor(q, x)

    def parameters(self, t: float) -> np.ndarray:
        """The true phi(t)."""
        return self.phi.value(t)

    def parameter_rates(self, t: float) -> np.ndarray:
        return self.phi.derivative(t, 1)

    def disturbance(self, t: float) -> np.ndarray:
        return self.dist.value(t)

    def acceleration(self, t: float, q, dq, tau, fric_sign) -> np.ndarray:
        """ddq of (1) under motor torque ``tau``; Coulomb friction uses ``sgn(fric_sign)``."""
        m = self.model
        phi = self.phi.value(t)
        dphi = self.phi.derivative(t, 1)
        M = m.mass_matrix(q, phi)
        n = self.n
        fr = self.friction[:n] * dq + self.friction[n:] * np.sign(fric_sign)
        rhs = (tau + self.dist.value(t) - m.coriolis_matrix(q, dq, phi) @ dq
               - m.mass_matrix(q, dphi) @ dq - m.gravity(q, phi) - fr)
        return solve_small(M, rhs)

    def friction_torque(self, dq) -> np.ndarray:
        return friction_torque(np.asarray(dq, float), self.friction)


def solve_small(M, b):
    """M^-1 b: the engine's closed form for n <= 3 (Cholesky above), so both paths solve alike."""
    n = b.shape[0]
    out = np.empty(n)
    kernel.solve_small(M, np.asarray(b, float), out, np.zeros((n, n)))
    return out
