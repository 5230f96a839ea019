"""The two-link direct-drive arm of Section 6, eqs. (29)-(31), in a horizontal plane (no gravity).

    M(q) = [[p1 + 2 p3 c2, p2 + p3 c2], [p2 + p3 c2, p2]]                              (30)
    C(q, dq) = [[-p3 dq2 s2, -p3 (dq1 + dq2) s2], [p3 dq1 s2, 0]]                          (31)

(31) as printed lost its layout; the form above is the Christoffel one (docs/corrections.md), checked by the
skew-symmetry test. phi = [p1, p2, p3]. Module-level plain functions, exposed by the class.
"""

from __future__ import annotations

import numpy as np

from ._base import MechanicalModel


def mass_matrix(q, phi):
    c2 = np.cos(q[1])
    p1, p2, p3 = phi[0], phi[1], phi[2]
    M = np.empty((2, 2))
    M[0, 0] = p1 + 2.0 * p3 * c2
    M[0, 1] = M[1, 0] = p2 + p3 * c2
    M[1, 1] = p2
    return M


def coriolis_matrix(q, dq, phi):
    s2 = np.sin(q[1])
    p3 = phi[2]
    C = np.empty((2, 2))
    C[0, 0] = -p3 * dq[1] * s2
    C[0, 1] = -p3 * (dq[0] + dq[1]) * s2
    C[1, 0] = p3 * dq[0] * s2
    C[1, 1] = 0.0
    return C


def gravity(q, phi):
    return np.zeros(2)


def regressor(q, dq, dqr, ddqr):
    """Y1 with Y1 phi = M ddqr + C dqr (eq. 2)."""
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    Y = np.empty((2, 3))
    Y[0, 0] = ddqr[0]
    Y[0, 1] = ddqr[1]
    Y[0, 2] = 2.0 * c2 * ddqr[0] + c2 * ddqr[1] - s2 * dq[1] * dqr[0] - s2 * (dq[0] + dq[1]) * dqr[1]
    Y[1, 0] = 0.0
    Y[1, 1] = ddqr[0] + ddqr[1]
    Y[1, 2] = c2 * ddqr[0] + s2 * dq[0] * dqr[0]
    return Y


def inertia_regressor(q, x):
    """Y2 with Y2 dphi = M(q, dphi) x (eq. 2)."""
    c2 = np.cos(q[1])
    Y = np.empty((2, 3))
    Y[0, 0] = x[0]
    Y[0, 1] = x[1]
    Y[0, 2] = 2.0 * c2 * x[0] + c2 * x[1]
    Y[1, 0] = 0.0
    Y[1, 1] = x[0] + x[1]
    Y[1, 2] = c2 * x[0]
    return Y


# -- the reduced model (33)-(36) seen from link 1 ------------------------------------------
def link1_inertia(q, phi):
    """I = p1 - p2 - p3^2 c2^2 / p2, eq. (34)."""
    p1, p2, p3 = phi[0], phi[1], phi[2]
    c2 = np.cos(q[1])
    return p1 - p2 - p3 * p3 * (c2 * c2) / p2


def link1_disturbance(q, dq, u2, phi):
    """d of (35), so that ``I ddq1 = u1 + d`` holds exactly (u1 = tau1 - friction1)."""
    p2, p3 = phi[1], phi[2]
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    w = dq[0] + dq[1]  # products, not ** 2: numba and Python then agree to the bit
    return p3 * (w * w + (p3 / p2) * c2 * (dq[0] * dq[0])) * s2 - (1.0 + (p3 / p2) * c2) * u2


def link1_inertia_rate(q, dq, phi):
    """dI/dt = 2 p3^2 c2 s2 dq2 / p2."""
    p2, p3 = phi[1], phi[2]
    return 2.0 * p3 * p3 * np.cos(q[1]) * np.sin(q[1]) * dq[1] / p2


class TwoLink(MechanicalModel):
    name = "two-link"
    n = 2
    parameter_names = ("p1", "p2", "p3")
    mass_matrix = staticmethod(mass_matrix)
    coriolis_matrix = staticmethod(coriolis_matrix)
    gravity = staticmethod(gravity)
    regressor = staticmethod(regressor)
    inertia_regressor = staticmethod(inertia_regressor)
    link1_inertia = staticmethod(link1_inertia)
    link1_disturbance = staticmethod(link1_disturbance)
    link1_inertia_rate = staticmethod(link1_inertia_rate)
