"""tvadapt.models._urdf: the Slotine-Li regressors from Pinocchio's joint-torque regressor.

References are Pinocchio's own algorithms (CRBA for M, computeCoriolisMatrix, generalised
gravity) at the same physical parameters, and the hand-written two-link model (30)-(31). Tolerance
1e-9 as in test_assets.py (quantities O(1..100), round-off ~1e-14)."""

import numpy as np
import pytest

from tvadapt._errors import ScenarioError
from tvadapt.models import TwoLink

pytest.importorskip("pinocchio")
from tvadapt.models._urdf import load  # noqa: E402

TOL = 1e-9


@pytest.fixture(scope="module")
def arm():
    return load("filling-arm", {"payload": "m_p"})


def random_states(n, k, seed):
    rng = np.random.default_rng(seed)
    for _ in range(k):
        yield tuple(rng.normal(0.0, 2.0, n) for _ in range(4)) + (rng.uniform(0.0, 3.0),)


def test_Y1_phi_is_M_ddqr_plus_C_dqr_plus_g(arm):
    for q, dq, dqr, ddqr, mp in random_states(3, 200, 0):
        M, C, g = arm.pinocchio_terms(q, dq, [mp])
        phi = arm.parameters_of([mp])
        assert np.abs(arm.regressor(q, dq, dqr, ddqr) @ phi - (M @ ddqr + C @ dqr + g)).max() < TOL
        # the polarisation form is the Christoffel C, which is what Pinocchio's C is
        assert np.abs(arm.coriolis_matrix(q, dq, phi) - C).max() < TOL


def test_Y2_dphi_is_M_of_dphi_times_x(arm):
    for q, _dq, x, _a, mp in random_states(3, 200, 1):
        rate = 0.7  # kg/s; phi is affine in m_p, so M(q, dphi) = M(m_p + rate) - M(m_p) from CRBA
        M1, _, _ = arm.pinocchio_terms(q, np.zeros(3), [mp + rate])
        M0, _, _ = arm.pinocchio_terms(q, np.zeros(3), [mp])
        dphi = arm.parameter_rates_of([rate])
        assert np.abs(arm.inertia_regressor(q, x) @ dphi - (M1 - M0) @ x).max() < TOL


def test_Mdot_minus_2C_minus_F_is_skew(arm):
    """Property III with F = M(q, dphi); dM/dt by central differences in q (error ~1e-9, so 1e-6)."""
    h = 1e-5
    for q, dq, _x, _a, mp in random_states(3, 50, 2):
        phi = arm.parameters_of([mp])
        dphi = arm.parameter_rates_of([1.3])
        Mdot = (arm.mass_matrix(q + h * dq, phi) - arm.mass_matrix(q - h * dq, phi)) / (2 * h) + arm.mass_matrix(q, dphi)
        S = Mdot - 2.0 * arm.coriolis_matrix(q, dq, phi) - arm.F_matrix(q, dphi)
        assert np.abs(S + S.T).max() < 1e-6
        assert np.abs(S).max() > 1e-3  # not trivially zero


def test_two_link_urdf_equals_the_builtin_model():
    tl = load("two-link")
    P = np.array([3.4, 0.4, 0.3])
    phi = tl.parameters_of()
    for q, dq, dqr, ddqr, _ in random_states(2, 300, 3):
        M, C, g = tl.pinocchio_terms(q, dq)
        assert np.abs(M - TwoLink.mass_matrix(q, P)).max() < TOL
        assert np.abs(C @ dq - TwoLink.coriolis_matrix(q, dq, P) @ dq).max() < TOL
        assert np.abs(g).max() < TOL
        y = TwoLink.regressor(q, dq, dqr, ddqr) @ P
        assert np.abs(tl.regressor(q, dq, dqr, ddqr) @ phi - y).max() < TOL


def test_base_parameters_are_the_papers_p1_p2_p3_combinations():
    """Four base parameters: Izz1 + l1^2 m2, m2 c2x, m2 c2y, Izz2, i.e. p1 = b1 + b4, p2 = b4, p3 = l1 b2."""
    tl = load("two-link")
    assert tl.combinations == {"b1": "Izz[joint1] + 0.16 m[joint2]", "b2": "mcx[joint2]", "b3": "mcy[joint2]", "b4": "Izz[joint2]"}
    b = tl.parameters_of()
    assert np.allclose([b[0] + b[3], b[3], 0.4 * b[1], b[2]], [3.4, 0.4, 0.3, 0.0], atol=1e-12)


def test_base_regressor_reproduces_the_full_one_off_sample(arm):
    """The reduction was decided on its own samples; check Y Pi = Y_b phi at fresh states and payloads."""
    for q, dq, _x, a, mp in random_states(3, 100, 4):
        full = arm._Y(q, dq, a) @ arm.dynamic_parameters_of([mp])
        assert np.abs(arm._Yb(q, dq, a) @ arm.parameters_of([mp]) - full).max() < TOL


def test_which_base_parameters_vary_with_the_payload(arm):
    # the payload sits on link 3 at 0.15 m: it changes the link-3 first moment and inertia and,
    # through the lumping of joint masses into the parent links, link 1's and link 2's
    assert arm.varying == ("b1", "b3", "b4", "b6", "b7", "b9")
    assert arm.phi_B[arm.parameter_names.index("b7"), 0] == pytest.approx(0.15)  # d(mcx3)/dm_p
    assert arm.phi_B[arm.parameter_names.index("b9"), 0] == pytest.approx(0.001 + 0.15**2)  # d(Iyy3)/dm_p


def test_bad_inputs_are_one_line_errors():
    with pytest.raises(ScenarioError, match="bodies.nolink"):
        load("filling-arm", {"nolink": "m"})
    with pytest.raises(ScenarioError, match="shipped"):
        load("no-such-robot")


def test_a_registered_urdf_model_is_a_plant_like_the_symbolic_one():
    """register_model + [plant] physical: the URDF model's phi0/phi_B are the map a plant uses."""
    pytest.importorskip("sympy")
    from tvadapt.models import register_model
    from tvadapt.scenarios._plant import Plant as SimPlant
    from tvadapt.scenarios._schema import Plant, Signal

    register_model("filling-arm-urdf-test", load("filling-arm", {"payload": "m_p"}))
    m_p = Signal(offset=1.2, amplitude=(0.8,), frequency=(0.5,))
    a = SimPlant.from_spec(Plant(model="filling-arm-urdf-test", physical={"m_p": m_p}, viscous=(0.5, 0.3, 0.05)))
    b = SimPlant.from_spec(Plant(model="filling-arm", physical={"m_p": m_p}, viscous=(0.5, 0.3, 0.05)))
    rng = np.random.default_rng(5)
    for t in rng.uniform(0, 2, 20):
        q, dq, tau = rng.normal(size=3), rng.normal(size=3), rng.normal(0, 10, 3)
        assert np.abs(a.acceleration(t, q, dq, tau, dq) - b.acceleration(t, q, dq, tau, dq)).max() < 1e-9
