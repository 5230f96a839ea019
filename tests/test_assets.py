"""The shipped robot files describe the robots they claim to: the paper's two-link arm (30) and
the filling arm, the same in URDF (through Pinocchio) and MJCF (through MuJoCo).

Tolerance 1e-9: M, C dq and g are O(1..100) here, so this is ~1e-11 relative, far above the
round-off of either library (~1e-14) and far below any modelling error (a wrong length or mass
changes them at 1e-3 or more)."""

import numpy as np
import pytest

from tvadapt.models import TwoLink

mujoco = pytest.importorskip("mujoco")
from tvadapt.simulation._mujoco import dynamics_terms, load_mjcf  # noqa: E402

TOL = 1e-9
P = np.array([3.4, 0.4, 0.3])  # (30), Section 6.1


def states(n, k, seed):
    rng = np.random.default_rng(seed)
    for _ in range(k):
        yield rng.uniform(-np.pi, np.pi, n), rng.normal(0.0, 3.0, n)


def test_two_link_mjcf_mass_matrix_is_30_and_gravity_does_nothing():
    m = load_mjcf("two-link")
    d = mujoco.MjData(m)
    for q, dq in states(2, 300, 0):
        M, Cdq, g = dynamics_terms(m, d, q, dq)
        assert np.abs(M - TwoLink.mass_matrix(q, P)).max() < TOL
        assert np.abs(Cdq - TwoLink.coriolis_matrix(q, dq, P) @ dq).max() < TOL
        assert np.abs(g).max() < TOL  # horizontal plane: g(q) = 0 as in (29)


def set_payload(m, mass):
    b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "payload")
    m.body_mass[b] = mass
    m.body_inertia[b] = 0.001 * mass  # 0.001 kg m^2 per kg on every axis (docs/mujoco.md)
    mujoco.mj_setConst(m, mujoco.MjData(m))


def test_filling_arm_urdf_through_pinocchio_equals_mjcf_through_mujoco():
    """Two of the three descriptions of the filling arm (the symbolic builder is the third)."""
    pytest.importorskip("pinocchio")
    from tvadapt.models._urdf import load

    urdf = load("filling-arm", {"payload": "m_p"})
    m = load_mjcf("filling-arm")
    d = mujoco.MjData(m)
    rng = np.random.default_rng(1)
    worst = 0.0
    for k, (q, dq) in enumerate(states(3, 300, 2)):
        if k % 50 == 0:
            mp = rng.uniform(0.0, 3.0)
            set_payload(m, mp)
            phi = urdf.parameters_of([mp])
        M, Cdq, g = dynamics_terms(m, d, q, dq)
        Mp, Cp, gp = urdf.pinocchio_terms(q, dq, [mp])
        worst = max(worst, np.abs(M - Mp).max(), np.abs(Cdq - Cp @ dq).max(), np.abs(g - gp).max())
        # and the tvadapt model built on Pinocchio's regressor (base parameters)
        assert np.abs(urdf.mass_matrix(q, phi) - M).max() < TOL
        assert np.abs(urdf.coriolis_matrix(q, dq, phi) @ dq - Cdq).max() < TOL
        assert np.abs(urdf.gravity(q, phi) - g).max() < TOL
    assert worst < TOL
    assert np.abs(g).max() > 1.0  # gravity really acts (vertical plane)


def test_filling_arm_files_carry_the_shared_numbers():
    pytest.importorskip("pinocchio")
    from tvadapt.models._urdf import load

    m = load_mjcf("filling-arm")
    urdf = load("filling-arm")
    for fr in (np.concatenate([m.dof_damping, m.dof_frictionloss]), urdf.friction):
        assert np.allclose(fr, [0.5, 0.3, 0.05, 0.8, 0.5, 0.1])
    assert np.allclose(m.actuator_forcerange[:, 1], [150, 80, 20]) and np.allclose(urdf.torque_limit, [150, 80, 20])
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
