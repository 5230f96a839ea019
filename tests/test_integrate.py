"""Observed order of accuracy of the plant integrator (RK4 substeps, Coulomb sign frozen per substep).

Reference: SciPy's DOP853 at rtol = atol = 1e-13 (another library). The error at the end of the
horizon for h and h/2 gives the observed order log2(err(h)/err(h/2)).
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tvadapt.integrate import integrate_held
from tvadapt.plant import Plant
from tvadapt.scenarios.schema import Plant as PlantSpec
from tvadapt.scenarios.schema import Signal


def arm(coulomb):
    return Plant.from_spec(PlantSpec(model="two-link", parameters={"p1": Signal(3.4, (0.3,), (1.0,), (0.0,)),
                                                                   "p2": Signal(0.4), "p3": Signal(0.3)},
                                     viscous=(0.3, 0.18), coulomb=coulomb, q0=(0.0, 0.0), dq0=(1.0, 0.5)))


def reference(plant, tau, t_end, x0):
    def f(t, x):
        return np.concatenate([x[2:], plant.acceleration(t, x[:2], x[2:], tau, x[2:])])
    return solve_ivp(f, (0, t_end), x0, method="DOP853", rtol=1e-13, atol=1e-13).y[:, -1]


def end_error(plant, tau, t_end, nsub, ref):
    q, dq = integrate_held(plant, 0.0, plant.q0, plant.dq0, tau, t_end, nsub)
    return np.abs(np.concatenate([q, dq]) - ref).max()


def test_rk4_is_fourth_order_on_smooth_dynamics():
    """No velocity reversal (velocities keep their sign): expect order 4; accept 3.7..4.3."""
    plant = arm((1.2, 0.4))
    tau = np.array([2.0, 1.0])
    t_end = 0.5
    ref = reference(plant, tau, t_end, np.array([0.0, 0.0, 1.0, 0.5]))
    errs = [end_error(plant, tau, t_end, n, ref) for n in (50, 100, 200)]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all((orders > 3.7) & (orders < 4.3)), (errs, orders)


def test_order_drops_to_one_at_a_coulomb_reversal():
    """A torque that reverses link 1: the frozen sign costs O(h) at the reversal; expect ~1 (0.7..1.5)."""
    plant = arm((3.0, 0.0))
    tau = np.array([-8.0, 0.0])
    t_end = 0.5
    # reference: integrate through the reversal with events would need the sticking logic; instead
    # use a 16x finer tvadapt run as the reference for the first-order regime
    q, dq = integrate_held(plant, 0.0, plant.q0, plant.dq0, tau, t_end, 64000)
    ref = np.concatenate([q, dq])
    errs = [end_error(plant, tau, t_end, n, ref) for n in (500, 1000, 2000)]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all((orders > 0.7) & (orders < 1.5)), (errs, orders)
    assert errs[0] < 1e-3  # still small in absolute terms at the scenario's substep scale
