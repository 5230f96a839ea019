"""The model contract: a rigid mechanical system (1) that is linear in its parameters.

A model is the plant's structure without its numbers. For parameters ``phi`` (length m):

    M(q, phi) ddq + C(q, dq, phi) dq + F dq + g(q, phi) = tau + d(t)        (1)

with ``F = M(q, dphi/dt)`` (the part of dM/dt due to the parameters changing; it is what makes
Property III, skew-symmetry of ``dM/dt - 2C - F``, hold) and

    regressor(q, dq, dqr, ddqr) @ phi   == M(q, phi) ddqr + C(q, dq, phi) dqr + g(q, phi)   (Y1, eq. 2)
    inertia_regressor(q, x) @ dphi       == M(q, dphi) x                                      (Y2, eq. 2)

Friction is not part of phi: it has a term of its own (``friction_regressor``), with per-joint
viscous and Coulomb coefficients ``[fv_1..fv_n, fc_1..fc_n]``. All numeric methods are plain
functions of floats and arrays (no Python objects inside), so a later compilation step can use
them unchanged.
"""

from __future__ import annotations

import numpy as np


class MechanicalModel:
    """Base class: subclasses set ``name``, ``n``, ``parameter_names`` and the five matrices."""

    name: str = "abstract"
    n: int = 0
    parameter_names: tuple[str, ...] = ()

    @property
    def m(self) -> int:
        """The number of parameters (the length of ``phi``)."""
        return len(self.parameter_names)

    @property
    def friction_names(self) -> tuple[str, ...]:
        """The friction coefficients' names, ``fv1..fvn`` (viscous) then ``fc1..fcn`` (Coulomb)."""
        return tuple(f"fv{j + 1}" for j in range(self.n)) + tuple(f"fc{j + 1}" for j in range(self.n))

    # -- the structure --------------------------------------------------------------------
    def mass_matrix(self, q, phi):  # pragma: no cover - abstract
        """M(q, phi) of (1), (n, n), symmetric positive definite; linear in ``phi``."""
        raise NotImplementedError

    def coriolis_matrix(self, q, dq, phi):  # pragma: no cover - abstract
        """C(q, dq, phi) of (1), (n, n), from the Christoffel symbols (so that dM/dt - 2C is skew-symmetric)."""
        raise NotImplementedError

    def gravity(self, q, phi):  # pragma: no cover - abstract
        """g(q, phi) of (1), (n,): the gradient of the potential energy."""
        raise NotImplementedError

    def regressor(self, q, dq, dqr, ddqr):  # pragma: no cover - abstract
        """Y1 of (2), (n, m): ``Y1 @ phi == M(q, phi) ddqr + C(q, dq, phi) dqr + g(q, phi)``."""
        raise NotImplementedError

    def inertia_regressor(self, q, x):  # pragma: no cover - abstract
        """Y2 of (2), (n, m): ``Y2 @ dphi == M(q, dphi) x``."""
        raise NotImplementedError

    # -- derived quantities ---------------------------------------------------------------
    def F_matrix(self, q, dphi):
        """F = M(q, dphi): the parameter-rate part of dM/dt (Property II/III)."""
        return self.mass_matrix(q, dphi)

    def friction_regressor(self, dq, dsign):
        """Columns for [fv_1..fv_n, fc_1..fc_n]: ``diag(dq)`` and ``diag(sgn(dsign))``."""
        return friction_regressor(np.asarray(dq, float), np.asarray(dsign, float))

    def forward_dynamics(self, q, dq, tau, phi, dphi, friction):
        """ddq from (1): M^-1 (tau - C dq - F dq - g - friction), ``tau`` already including d(t)."""
        M = self.mass_matrix(q, phi)
        rhs = (tau - self.coriolis_matrix(q, dq, phi) @ dq - self.F_matrix(q, dphi) @ dq
               - self.gravity(q, phi) - friction_torque(dq, friction))
        return np.linalg.solve(M, rhs)

    def kinetic_energy(self, q, dq, phi):
        """Kinetic energy ``dq^T M(q, phi) dq / 2``."""
        return 0.5 * dq @ self.mass_matrix(q, phi) @ dq

    def potential_energy(self, q, phi):
        """Potential energy with g = dV/dq; zero for the built-in horizontal models."""
        return 0.0


def friction_regressor(dq, dsign):
    """The friction regressor (n, 2n) for ``[fv_1..fv_n, fc_1..fc_n]``: ``[diag(dq), diag(sgn(dsign))]``."""
    n = dq.shape[0]
    return friction_regressor_into(dq, dsign, np.zeros((n, 2 * n)))


def friction_regressor_into(dq, dsign, Yf):
    """:func:`friction_regressor` into ``Yf`` (n, 2n)."""
    n = dq.shape[0]
    for i in range(n):  # zeros, element by element (numba's fill of a matrix is a general loop)
        for j in range(2 * n):
            Yf[i, j] = 0.0
    for j in range(n):
        Yf[j, j] = dq[j]
        Yf[j, n + j] = np.sign(dsign[j])
    return Yf


def friction_torque(dq, friction):
    """Viscous plus Coulomb friction, ``fv*dq + fc*sgn(dq)`` per joint; friction = [fv..., fc...]."""
    n = dq.shape[0]
    return friction[:n] * dq + friction[n:] * np.sign(dq)
