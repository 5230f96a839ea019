"""Fixed-step RK4 for the plant between control samples.

The Coulomb term ``fc sgn(dq)`` is discontinuous. It is frozen over each RK4 substep at the sign
of the velocity at the substep's start, so RK4 integrates a smooth ODE inside every substep (4th
order wherever the velocity keeps its sign); at a velocity reversal the error of that one substep
is O(h fc / I), i.e. first order locally. ``tests/test_integrate.py`` measures both orders.
"""

from __future__ import annotations

__all__ = ["rk4_substep", "integrate_held"]  # the plant's RK4 (docs/export.md closes a python-control loop with it)


def rk4_substep(plant, t: float, q, dq, tau, h: float):
    """Advance (q, dq) by h under constant motor torque ``tau``; returns (q, dq)."""
    sg = dq.copy()
    a1 = plant.acceleration(t, q, dq, tau, sg)
    v2 = dq + 0.5 * h * a1
    a2 = plant.acceleration(t + 0.5 * h, q + 0.5 * h * dq, v2, tau, sg)
    v3 = dq + 0.5 * h * a2
    a3 = plant.acceleration(t + 0.5 * h, q + 0.5 * h * v2, v3, tau, sg)
    v4 = dq + h * a3
    a4 = plant.acceleration(t + h, q + h * v3, v4, tau, sg)
    q_new = q + (h / 6.0) * (dq + 2.0 * v2 + 2.0 * v3 + v4)
    dq_new = dq + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return q_new, dq_new


def integrate_held(plant, t: float, q, dq, tau, duration: float, nsub: int):
    """Integrate over ``duration`` in ``nsub`` RK4 substeps with ``tau`` held (zero-order hold)."""
    h = duration / nsub
    for i in range(nsub):
        q, dq = rk4_substep(plant, t + i * h, q, dq, tau, h)
    return q, dq
