"""Observed order of accuracy of the plant integrator (RK4 substeps, Coulomb sign frozen per substep).

Reference: SciPy's DOP853 at rtol = atol = 1e-13 (another library). The error at the end of the
horizon for h and h/2 gives the observed order log2(err(h)/err(h/2)).
"""

import numpy as np
from scipy.integrate import solve_ivp

from tvadapt.scenarios._plant import Plant
from tvadapt.scenarios._schema import Plant as PlantSpec
from tvadapt.scenarios._schema import Signal
from tvadapt.simulation._integrate import integrate_held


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
    """Single link, constant I, Coulomb friction, a constant torque that reverses the motion.

    Closed form: the acceleration is (tau - fc)/I until dq = 0 at t* = I v0 / (fc - tau), then
    (tau + fc)/I. RK4 is exact for each constant-acceleration piece, so the whole error is the
    frozen sign over the one substep containing t*: O(h). The worst case over 40 random initial
    velocities (random position of t* inside its substep) halves with h: expect order 1 (0.8..1.2).
    """
    I, fc, tau = 3.0, 3.0, -8.0
    plant = Plant.from_spec(PlantSpec(model="single-link", parameters={"I": Signal(I)}, viscous=(0.0,),
                                      coulomb=(fc,), q0=(0.0,), dq0=(1.0,)))

    def exact(v0, t):
        ts = I * v0 / (fc - tau)
        if t < ts:
            return v0 * t + 0.5 * (tau - fc) / I * t * t, v0 + (tau - fc) / I * t
        q1 = v0 * ts + 0.5 * (tau - fc) / I * ts * ts
        return q1 + 0.5 * (tau + fc) / I * (t - ts) ** 2, (tau + fc) / I * (t - ts)

    v0s = np.random.default_rng(0).uniform(0.5, 1.5, 40)
    worst = []
    for n in (100, 200, 400, 800):
        errs = []
        for v0 in v0s:
            q, dq = integrate_held(plant, 0.0, np.zeros(1), np.array([v0]), np.array([tau]), 1.0, n)
            qe, dqe = exact(v0, 1.0)
            errs.append(max(abs(q[0] - qe), abs(dq[0] - dqe)))
        worst.append(max(errs))
    orders = np.log2(np.array(worst[:-1]) / np.array(worst[1:]))
    assert np.all((orders > 0.8) & (orders < 1.2)), (worst, orders)
