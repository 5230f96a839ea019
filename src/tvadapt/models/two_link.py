"""The two-link direct-drive arm of Section 6, eqs. (29)-(31), in a horizontal plane (no gravity).

    M(q) = [[p1 + 2 p3 c2, p2 + p3 c2], [p2 + p3 c2, p2]]                              (30)
    C(q, dq) = [[-p3 dq2 s2, -p3 (dq1 + dq2) s2], [p3 dq1 s2, 0]]                          (31)

(31) as printed lost its layout; the form above is the Christoffel one (NOTES 5), checked by the
skew-symmetry test. phi = [p1, p2, p3].
"""

from __future__ import annotations

import numpy as np

from .base import MechanicalModel


class TwoLink(MechanicalModel):
    name = "two-link"
    n = 2
    parameter_names = ("p1", "p2", "p3")

    def mass_matrix(self, q, phi):
        c2 = np.cos(q[1])
        p1, p2, p3 = phi[0], phi[1], phi[2]
        return np.array([[p1 + 2.0 * p3 * c2, p2 + p3 * c2], [p2 + p3 * c2, p2]])

    def coriolis_matrix(self, q, dq, phi):
        s2 = np.sin(q[1])
        p3 = phi[2]
        return np.array([[-p3 * dq[1] * s2, -p3 * (dq[0] + dq[1]) * s2], [p3 * dq[0] * s2, 0.0]])

    def gravity(self, q, phi):
        return np.zeros(2)

    def regressor(self, q, dq, dqr, ddqr):
        c2, s2 = np.cos(q[1]), np.sin(q[1])
        return np.array([
            [ddqr[0], ddqr[1],
             2.0 * c2 * ddqr[0] + c2 * ddqr[1] - s2 * dq[1] * dqr[0] - s2 * (dq[0] + dq[1]) * dqr[1]],
            [0.0, ddqr[0] + ddqr[1], c2 * ddqr[0] + s2 * dq[0] * dqr[0]],
        ])

    def inertia_regressor(self, q, x):
        c2 = np.cos(q[1])
        return np.array([[x[0], x[1], 2.0 * c2 * x[0] + c2 * x[1]], [0.0, x[0] + x[1], c2 * x[0]]])

    # -- the reduced model (33)-(36) seen from link 1 --------------------------------------
    @staticmethod
    def link1_inertia(q, phi):
        """I = p1 - p2 - p3^2 c2^2 / p2, eq. (34)."""
        p1, p2, p3 = phi[0], phi[1], phi[2]
        return p1 - p2 - p3 * p3 * np.cos(q[1]) ** 2 / p2

    @staticmethod
    def link1_disturbance(q, dq, u2, phi):
        """d of (35), so that ``I ddq1 = u1 + d`` holds exactly (u1 = tau1 - friction1)."""
        p2, p3 = phi[1], phi[2]
        c2, s2 = np.cos(q[1]), np.sin(q[1])
        return p3 * ((dq[0] + dq[1]) ** 2 + (p3 / p2) * c2 * dq[0] ** 2) * s2 - (1.0 + (p3 / p2) * c2) * u2

    @staticmethod
    def link1_inertia_rate(q, dq, phi):
        """dI/dt = 2 p3^2 c2 s2 dq2 / p2."""
        p2, p3 = phi[1], phi[2]
        return 2.0 * p3 * p3 * np.cos(q[1]) * np.sin(q[1]) * dq[1] / p2
