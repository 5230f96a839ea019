"""The model contract at random states: regressors, skew-symmetry, energy, the reduced model (33)-(36).

Tolerances: identities that hold algebraically are checked to 1e-12 (relative to the terms'
size, a few ulps of the sums involved); finite-difference derivatives (central, step 1e-6) to 1e-6.
"""

import numpy as np
import pytest

from tvadapt.models import SingleLink, TwoLink, friction_regressor, friction_torque
from tvadapt.scenarios._plant import Plant
from tvadapt.scenarios._schema import Plant as PlantSpec
from tvadapt.scenarios._schema import Signal
from tvadapt.simulation._integrate import integrate_held

MODELS = [SingleLink(), TwoLink()]


def random_phi(model, rng):
    if model.name == "two-link":  # M positive definite needs p1 p2 - p2^2 - p3^2 > 0 (all q)
        return np.array([rng.uniform(3.0, 4.0), rng.uniform(0.3, 0.5), rng.uniform(0.1, 0.3)])
    return rng.uniform(1.0, 5.0, model.m)


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.name)
def test_regressor_reproduces_slotine_li_terms(model, rng):
    for _ in range(300):
        q, dq, dqr, ddqr, x = (rng.uniform(-3, 3, model.n) for _ in range(5))
        phi, dphi = random_phi(model, rng), rng.uniform(-5, 5, model.m)
        lhs = model.regressor(q, dq, dqr, ddqr) @ phi
        rhs = model.mass_matrix(q, phi) @ ddqr + model.coriolis_matrix(q, dq, phi) @ dqr + model.gravity(q, phi)
        np.testing.assert_allclose(lhs, rhs, rtol=1e-12, atol=1e-12 * (1 + np.abs(rhs).max()))
        np.testing.assert_allclose(model.inertia_regressor(q, x) @ dphi, model.mass_matrix(q, dphi) @ x,
                                   rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.name)
def test_mass_matrix_symmetric_positive_definite(model, rng):
    for _ in range(200):
        q = rng.uniform(-np.pi, np.pi, model.n)
        M = model.mass_matrix(q, random_phi(model, rng))
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0


def test_skew_symmetry_of_Mdot_minus_2C_minus_F(rng):
    """Property III with time-varying parameters: dM/dt - 2C - F is skew, F = M(q, dphi/dt)."""
    model = TwoLink()
    h = 1e-6
    for _ in range(200):
        q, dq = rng.uniform(-3, 3, 2), rng.uniform(-5, 5, 2)
        phi, dphi = random_phi(model, rng), rng.uniform(-1, 1, 3)
        Mdot = (model.mass_matrix(q + h * dq, phi + h * dphi) - model.mass_matrix(q - h * dq, phi - h * dphi)) / (2 * h)
        S = Mdot - 2 * model.coriolis_matrix(q, dq, phi) - model.F_matrix(q, dphi)
        np.testing.assert_allclose(S + S.T, 0.0, atol=1e-6)
    # without F (the time-invariant form of Property III) the check fails when dphi != 0
    S = Mdot - 2 * model.coriolis_matrix(q, dq, phi)
    assert np.abs(S + S.T).max() > 1e-3


def test_friction_regressor_matches_friction_torque(rng):
    for n in (1, 2, 3):
        dq, f = rng.normal(size=n), rng.uniform(0, 2, 2 * n)
        np.testing.assert_allclose(friction_regressor(dq, dq) @ f, friction_torque(dq, f), rtol=1e-14)


def _plant(model, params, friction=(0.0, 0.0), n=2, q0=None, dq0=None):
    spec = PlantSpec(model=model, parameters=params, viscous=tuple(friction[:n]), coulomb=tuple(friction[n:]) or (),
                     q0=tuple(q0 or [0.0] * n), dq0=tuple(dq0 or [0.0] * n))
    return Plant.from_spec(spec)


def test_energy_conserved_two_link_unforced():
    """No torque, no friction, constant parameters: kinetic energy is conserved.

    RK4 at h = 0.5 ms over 2 s of a fast motion; the observed drift is ~1e-11 relative, the bound
    1e-8 leaves room for the platform while still catching an O(h) error (which would be ~1e-3).
    """
    plant = _plant("two-link", {"p1": Signal(3.4), "p2": Signal(0.4), "p3": Signal(0.3)}, (0, 0, 0, 0))
    q, dq = np.array([0.3, -1.0]), np.array([2.0, 15.0])
    phi = plant.parameters(0.0)
    E0 = plant.model.kinetic_energy(q, dq, phi)
    q, dq = integrate_held(plant, 0.0, q, dq, np.zeros(2), 2.0, 4000)
    assert abs(plant.model.kinetic_energy(q, dq, phi) - E0) <= 1e-8 * E0


def test_single_link_time_varying_inertia_conserves_momentum():
    """(21) unforced and frictionless: d(I dq)/dt = 0, so dq(t) = I(0) dq(0) / I(t) (closed form)."""
    plant = _plant("single-link", {"I": Signal(3.0, (1.5,), (2.0,), (0.0,))}, (0.0, 0.0), n=1)
    q, dq = np.zeros(1), np.array([1.0])
    I0 = plant.parameters(0.0)[0]
    t = 0.0
    for _ in range(100):
        q, dq = integrate_held(plant, t, q, dq, np.zeros(1), 0.01, 20)
        t += 0.01
        assert dq[0] == pytest.approx(I0 / plant.parameters(t)[0], rel=1e-9)


def test_reduced_model_33_36_matches_full_dynamics(rng):
    """Link 1 of the arm: I ddq1 = u1 + d with I of (34) and d of (35) (derived from (32))."""
    model = TwoLink()
    for _ in range(300):
        q, dq, u = rng.uniform(-3, 3, 2), rng.uniform(-20, 20, 2), rng.uniform(-50, 50, 2)
        phi = random_phi(model, rng)
        ddq = np.linalg.solve(model.mass_matrix(q, phi), u - model.coriolis_matrix(q, dq, phi) @ dq)
        lhs = TwoLink.link1_inertia(q, phi) * ddq[0]
        rhs = u[0] + TwoLink.link1_disturbance(q, dq, u[1], phi)
        assert lhs == pytest.approx(rhs, rel=1e-10, abs=1e-10)


def test_reduced_inertia_rate_is_the_derivative_of_34(rng):
    h = 1e-6
    for _ in range(50):
        q, dq, phi = rng.uniform(-3, 3, 2), rng.uniform(-20, 20, 2), random_phi(TwoLink(), rng)
        fd = (TwoLink.link1_inertia(q + h * dq, phi) - TwoLink.link1_inertia(q - h * dq, phi)) / (2 * h)
        assert TwoLink.link1_inertia_rate(q, dq, phi) == pytest.approx(fd, rel=1e-6, abs=1e-8)
