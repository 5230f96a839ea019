"""The single-link robot of Section 5, eq. (21): ``I(t) ddq + dI/dt dq + fc sgn(dq) + fv dq = tau + d``.

phi = [I]; M = [[I]], C = 0, g = 0, so F = M(dphi) = dI/dt, Y1 = [ddqr], Y2(x) = [x].
It is also the reduced model (33) that the two-link experiment designs link 1's law on.
The structure is module-level plain functions (compilable by numba as they are); the class
exposes them under the model contract's names.
"""

from __future__ import annotations

import numpy as np

from ._base import MechanicalModel


def mass_matrix(q, phi):
    M = np.empty((1, 1))
    M[0, 0] = phi[0]
    return M


def coriolis_matrix(q, dq, phi):
    return np.zeros((1, 1))


def gravity(q, phi):
    return np.zeros(1)


def regressor(q, dq, dqr, ddqr):
    """Y1 with Y1 phi = I ddqr (eq. 2)."""
    Y = np.empty((1, 1))
    Y[0, 0] = ddqr[0]
    return Y


def inertia_regressor(q, x):
    """Y2 with Y2 dphi = dI/dt x (eq. 2)."""
    Y = np.empty((1, 1))
    Y[0, 0] = x[0]
    return Y


class SingleLink(MechanicalModel):
    name = "single-link"
    n = 1
    parameter_names = ("I",)
    mass_matrix = staticmethod(mass_matrix)
    coriolis_matrix = staticmethod(coriolis_matrix)
    gravity = staticmethod(gravity)
    regressor = staticmethod(regressor)
    inertia_regressor = staticmethod(inertia_regressor)
