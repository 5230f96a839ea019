"""The single-link robot of Section 5, eq. (21): ``I(t) ddq + dI/dt dq + fc sgn(dq) + fv dq = tau + d``.

phi = [I]; M = [[I]], C = 0, g = 0, so F = M(dphi) = dI/dt, Y1 = [ddqr], Y2(x) = [x].
It is also the reduced model (33) that the two-link experiment designs link 1's law on.
"""

from __future__ import annotations

import numpy as np

from .base import MechanicalModel


class SingleLink(MechanicalModel):
    name = "single-link"
    n = 1
    parameter_names = ("I",)

    def mass_matrix(self, q, phi):
        return np.array([[phi[0]]], dtype=float)

    def coriolis_matrix(self, q, dq, phi):
        return np.zeros((1, 1))

    def gravity(self, q, phi):
        return np.zeros(1)

    def regressor(self, q, dq, dqr, ddqr):
        return np.array([[ddqr[0]]], dtype=float)

    def inertia_regressor(self, q, x):
        return np.array([[x[0]]], dtype=float)
