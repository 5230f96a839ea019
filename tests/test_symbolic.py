"""tvadapt.models.symbolic: models derived from a Lagrangian against independent references.

Tolerances. Algebraic identities between two evaluations of the same quantity by different
arithmetic (the generated module against the hand-written two-link model; Y1 phi against
M ddqr + C dqr + g) hold to a few ulps of the largest term: 1e-12 relative with the terms of
order 1-100 here. dM/dt by a central difference of step h = 1e-6 has truncation error
h^2/6 |d^3M/dt^3| ~ 1e-11 and round-off ~ eps |M| / h ~ 1e-9, so skew-symmetry is checked
to 1e-7. Energy of the free arm under SciPy's DOP853 at rtol 1e-12 over 2 s: relative drift
below 1e-9 (an error in M, C or g would change the energy by O(1)).
"""

import numpy as np
import pytest

sp = pytest.importorskip("sympy")

from tvadapt.models import TwoLink, get_model  # noqa: E402
from tvadapt.models.symbolic import Link, Payload, SymbolicError, lagrangian_model, planar_chain  # noqa: E402
from tvadapt.models.symbolic._robots import FILLING_ARM_LINKS, FILLING_ARM_PAYLOAD  # noqa: E402


@pytest.fixture(scope="module")
def arm():
    return get_model("filling-arm")


def two_link_from_lagrangian(name="two-link-symbolic"):
    """The paper's arm (30) from its Lagrangian in the parameters p1, p2, p3, with q_i(t) as functions of time."""
    t = sp.Symbol("t")
    q1, q2 = sp.Function("q1")(t), sp.Function("q2")(t)
    p1, p2, p3 = sp.symbols("p1 p2 p3")
    d1, d2 = q1.diff(t), q2.diff(t)
    T = (p1 - p2) * d1**2 / 2 + p2 * (d1 + d2) ** 2 / 2 + p3 * sp.cos(q2) * d1 * (d1 + d2)
    return lagrangian_model(name, q=[q1, q2], T=T, V=0, parameters=[p1, p2, p3])


def random_arm_phi(model, rng):
    return model.phi_of_physical([rng.uniform(0.0, 4.0)])


def test_two_link_from_its_lagrangian_equals_the_hand_written_model(rng):
    sym, ref = two_link_from_lagrangian(), TwoLink()
    assert sym.parameter_names == ("p1", "p2", "p3")
    for _ in range(300):
        q, dq, dqr, ddqr, x = (rng.uniform(-3, 3, 2) for _ in range(5))
        phi = np.array([rng.uniform(3.0, 4.0), rng.uniform(0.3, 0.5), rng.uniform(0.1, 0.3)])
        for f, args in (("mass_matrix", (q, phi)), ("coriolis_matrix", (q, dq, phi)), ("gravity", (q, phi)),
                        ("regressor", (q, dq, dqr, ddqr)), ("inertia_regressor", (q, x))):
            a, b = getattr(sym, f)(*args), getattr(ref, f)(*args)
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * (1 + np.abs(b).max()), err_msg=f)


def test_chain_of_two_links_gives_the_papers_p1_p2_p3(rng):
    """Physical links in a horizontal plane: M is (30) with p1 = J1 + J2 + m2 l1^2, p2 = J2, p3 = m2 c2 l1."""
    links = (Link(0.6, 5.0, 0.3, 0.2), Link(0.4, 1.5, 0.15, 0.05))
    m = planar_chain("two-link-chain-test", links, gravity=(0.0, 0.0), register=False)
    J1, J2 = 0.2 + 5.0 * 0.09, 0.05 + 1.5 * 0.15**2
    p = np.array([J1 + J2 + 1.5 * 0.36, J2, 1.5 * 0.15 * 0.6])
    phi = m.phi0
    for _ in range(100):
        q, dq = rng.uniform(-3, 3, 2), rng.uniform(-3, 3, 2)
        np.testing.assert_allclose(m.mass_matrix(q, phi), TwoLink.mass_matrix(q, p), rtol=1e-12)
        np.testing.assert_allclose(m.coriolis_matrix(q, dq, phi), TwoLink.coriolis_matrix(q, dq, p), rtol=1e-12, atol=1e-14)
        np.testing.assert_array_equal(m.gravity(q, phi), 0.0)


def test_regressors_reproduce_the_model(arm, rng):
    for _ in range(300):
        q, dq, dqr, ddqr, x = (rng.uniform(-3, 3, 3) for _ in range(5))
        phi, dphi = random_arm_phi(arm, rng), rng.uniform(-5, 5, arm.m)
        rhs = arm.mass_matrix(q, phi) @ ddqr + arm.coriolis_matrix(q, dq, phi) @ dqr + arm.gravity(q, phi)
        np.testing.assert_allclose(arm.regressor(q, dq, dqr, ddqr) @ phi, rhs, rtol=1e-12, atol=1e-12 * (1 + np.abs(rhs).max()))
        np.testing.assert_allclose(arm.inertia_regressor(q, x) @ dphi, arm.mass_matrix(q, dphi) @ x, rtol=1e-12, atol=1e-12)


def test_mass_matrix_symmetric_positive_definite_and_gravity_is_dV_dq(arm, rng):
    h = 1e-6
    for _ in range(200):
        q, phi = rng.uniform(-np.pi, np.pi, 3), random_arm_phi(arm, rng)
        M = arm.mass_matrix(q, phi)
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0
        dV = [(arm.potential_energy(q + h * e, phi) - arm.potential_energy(q - h * e, phi)) / (2 * h) for e in np.eye(3)]
        np.testing.assert_allclose(arm.gravity(q, phi), dV, rtol=1e-7, atol=1e-7)


def test_skew_symmetry_of_Mdot_minus_2C_minus_F(arm, rng):
    h = 1e-6
    for _ in range(300):
        q, dq = rng.uniform(-3, 3, 3), rng.uniform(-3, 3, 3)
        phi, dphi = random_arm_phi(arm, rng), rng.uniform(-2, 2, arm.m)
        Mdot = (arm.mass_matrix(q + h * dq, phi + h * dphi) - arm.mass_matrix(q - h * dq, phi - h * dphi)) / (2 * h)
        S = Mdot - 2 * arm.coriolis_matrix(q, dq, phi) - arm.F_matrix(q, dphi)
        np.testing.assert_allclose(S + S.T, 0.0, atol=1e-7)
    assert np.abs(Mdot - 2 * arm.coriolis_matrix(q, dq, phi) + (Mdot - 2 * arm.coriolis_matrix(q, dq, phi)).T).max() > 1e-3


def test_free_arm_conserves_energy_under_scipy():
    """No torque, no friction, a constant payload of 2 kg: T + V is constant along SciPy's DOP853 solution."""
    from scipy.integrate import solve_ivp
    arm = get_model("filling-arm")
    phi = arm.phi_of_physical([2.0])

    def f(t, y):
        q, dq = y[:3], y[3:]
        rhs = -arm.coriolis_matrix(q, dq, phi) @ dq - arm.gravity(q, phi)
        return np.concatenate([dq, np.linalg.solve(arm.mass_matrix(q, phi), rhs)])

    def energy(y):
        return arm.kinetic_energy(y[:3], y[3:], phi) + arm.potential_energy(y[:3], phi)

    y0 = np.array([0.3, -0.5, 1.0, 2.0, -1.0, 3.0])
    sol = solve_ivp(f, (0.0, 2.0), y0, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=False)
    E = np.array([energy(y) for y in sol.y.T])
    scale = np.abs(E).max()
    assert np.abs(E - E[0]).max() < 1e-9 * scale
    assert np.ptp(sol.y[3]) > 1.0  # the motion is not trivial


def test_pendulum_closed_form_small_oscillation_period():
    """A pendulum from its Lagrangian: linearised, M g'(0) gives omega^2 = m g c / J (closed form)."""
    q, dq, J, mc = sp.symbols("q dq J mc")
    m = lagrangian_model("pendulum-test", q=[q], dq=[dq], T=J * dq**2 / 2, V=-mc * 9.81 * sp.cos(q),
                         parameters=[J, mc], register=False)
    phi = np.array([0.5, 0.8])
    h = 1e-6
    k = (m.gravity(np.array([h]), phi)[0] - m.gravity(np.array([-h]), phi)[0]) / (2 * h)
    assert k / m.mass_matrix(np.array([0.0]), phi)[0, 0] == pytest.approx(0.8 * 9.81 / 0.5, rel=1e-9)


def test_known_numbers_are_substituted_into_a_parameter_known_of_value_one(rng):
    q, dq, J, m, l = sp.symbols("q dq J m l")
    T = (J + m * l**2) * dq**2 / 2
    V = -m * 9.81 * l * sp.cos(q)
    model = lagrangian_model("pendulum-known-test", q=[q], dq=[dq], T=T, V=V, parameters=[m], known={J: 0.1, l: 0.4},
                             register=False)
    assert model.parameter_names == ("m", "known")
    for _ in range(50):
        qq, mm = rng.uniform(-3, 3, 1), rng.uniform(0.5, 2.0)
        phi = np.array([mm, 1.0])
        assert model.mass_matrix(qq, phi)[0, 0] == pytest.approx(0.1 + mm * 0.16, rel=1e-14)
        assert model.gravity(qq, phi)[0] == pytest.approx(mm * 9.81 * 0.4 * np.sin(qq[0]), rel=1e-12)


@pytest.mark.parametrize("T, term", [("m*l**2*dq**2/2", "l**2*m"), ("sin(m)*dq**2", "sin(m)"), ("m*dq**2*exp(m)", "m")])
def test_a_term_not_linear_in_the_parameters_is_named(T, term):
    q, dq, m, l = sp.symbols("q dq m l")
    with pytest.raises(SymbolicError, match="not linear") as exc:
        lagrangian_model("bad-test", q=[q], dq=[dq], T=sp.sympify(T, locals={"m": m, "l": l, "dq": dq}),
                         parameters=[m, l], register=False)
    assert term in str(exc.value) and "\n" not in str(exc.value)


def test_a_symbol_neither_parameter_nor_known_is_an_error():
    q, dq, m, l = sp.symbols("q dq m l")
    with pytest.raises(SymbolicError, match="neither coordinates, parameters nor known: l"):
        lagrangian_model("bad-test-2", q=[q], dq=[dq], T=m * l * dq**2, parameters=[m], register=False)


def test_base_parameters_of_the_filling_arm(arm):
    assert arm.parameter_names == ("J1R", "mc1R", "J2R", "mc2R", "J3", "mc3", "m_p")
    assert arm.base_parameters["J1R"] == "J1 + 0.25*m2 + 0.25*m3"
    assert arm.base_parameters["mc2R"] == "mc2 + 0.4*m3"
    assert any("m1 does not appear" in note for note in arm.notes)
    # phi0 from the links' numbers by hand: J_i = I_i + m_i c_i^2, mc_i = m_i c_i, folded as stated
    L1, L2, L3 = FILLING_ARM_LINKS
    J = [lk.inertia + lk.mass * lk.com**2 for lk in (L1, L2, L3)]
    mc = [lk.mass * lk.com for lk in (L1, L2, L3)]
    expect = [J[0] + 0.25 * (L2.mass + L3.mass), mc[0] + 0.5 * (L2.mass + L3.mass), J[1] + 0.16 * L3.mass,
              mc[1] + 0.4 * L3.mass, J[2], mc[2], 0.0]
    np.testing.assert_allclose(arm.phi0, expect, rtol=1e-12)
    np.testing.assert_array_equal(arm.phi_B[:, 0], [0, 0, 0, 0, 0, 0, 1])


def test_base_model_equals_the_full_model(arm, rng):
    """The chain over its full (J_i, mc_i, m_i, m_p) set and over the base set give the same dynamics."""
    full = planar_chain("filling-arm-full-test", FILLING_ARM_LINKS, payloads=(FILLING_ARM_PAYLOAD,), base=False, register=False)
    assert full.m == 10 and arm.m == 7
    for _ in range(100):
        q, dq, dqr, ddqr = (rng.uniform(-3, 3, 3) for _ in range(4))
        mp = [rng.uniform(0, 4)]
        a, b = full.phi_of_physical(mp), arm.phi_of_physical(mp)
        np.testing.assert_allclose(full.mass_matrix(q, a), arm.mass_matrix(q, b), rtol=1e-12)
        np.testing.assert_allclose(full.regressor(q, dq, dqr, ddqr) @ a, arm.regressor(q, dq, dqr, ddqr) @ b, rtol=1e-11, atol=1e-11)
        assert full.potential_energy(q, a) == pytest.approx(arm.potential_energy(q, b), rel=1e-12, abs=1e-12)


def test_payload_adds_a_point_mass_at_the_wrist(arm, rng):
    """Gravity torque of the payload alone: m_p g times the horizontal distance of its centre from each joint."""
    for _ in range(50):
        q = rng.uniform(-np.pi, np.pi, 3)
        mp = rng.uniform(0.5, 4.0)
        dg = arm.gravity(q, arm.phi_of_physical([mp])) - arm.gravity(q, arm.phi_of_physical([0.0]))
        th = np.cumsum(q)
        x = np.array([0.5 * np.cos(th[0]), 0.4 * np.cos(th[1]), 0.15 * np.cos(th[2])])
        np.testing.assert_allclose(dg, mp * 9.81 * np.array([x.sum(), x[1:].sum(), x[2]]), rtol=1e-12, atol=1e-12)


def test_second_build_loads_the_cache_without_deriving(tmp_path, monkeypatch):
    import tvadapt.models.symbolic._lagrangian as S
    monkeypatch.setenv("TVADAPT_CACHE_DIR", str(tmp_path))
    links = (Link(0.3, 1.0, 0.15, 0.01),)
    before = S.DERIVATIONS
    m1 = planar_chain("cache-test", links, payloads=(Payload("m_c", 1, 0.3, 0.0),), register=False)
    assert S.DERIVATIONS == before + 1
    files = list((tmp_path / "models").glob("cache_test__*.py"))
    assert len(files) == 1
    m2 = planar_chain("cache-test", links, payloads=(Payload("m_c", 1, 0.3, 0.0),))
    assert S.DERIVATIONS == before + 1  # no derivation the second time
    assert get_model("cache-test") is m2 and m2.parameter_names == m1.parameter_names
    planar_chain("cache-test", (Link(0.3, 1.0, 0.15, 0.02),), register=False)  # other numbers: another key
    assert S.DERIVATIONS == before + 2 and len(list((tmp_path / "models").glob("cache_test__*.py"))) == 2


def test_generated_functions_compile_under_numba_unchanged(arm, rng):
    numba = pytest.importorskip("numba")
    import importlib
    mod = importlib.import_module(type(arm).__module__)
    q, dq, dqr, ddqr, x = (rng.uniform(-3, 3, 3) for _ in range(5))
    phi = arm.phi_of_physical([1.5])
    for fname, args in (("mass_matrix", (q, phi)), ("coriolis_matrix", (q, dq, phi)), ("gravity", (q, phi)),
                        ("regressor", (q, dq, dqr, ddqr)), ("inertia_regressor", (q, x)), ("potential", (q, phi))):
        py = getattr(mod, fname)
        jit = numba.njit(py)
        np.testing.assert_allclose(jit(*args), py(*args), rtol=1e-13, atol=1e-14, err_msg=fname)


def test_a_derived_model_unpickles_in_a_process_that_never_loaded_it(arm):
    """Results travel between worker processes (tvadapt reproduce): the model pickles as its module file."""
    import pickle
    import subprocess
    import sys
    blob = pickle.dumps(arm)
    code = ("import pickle, sys; m = pickle.loads(sys.stdin.buffer.read()); "
            "print(m.name, m.parameter_names[-1], m.mass_matrix([0.1, 0.2, 0.3], m.phi0)[2, 2])")
    out = subprocess.run([sys.executable, "-c", code], input=blob, capture_output=True, check=True).stdout.decode().split()
    assert out[:2] == ["filling-arm", "m_p"]
    assert float(out[2]) == arm.mass_matrix(np.array([0.1, 0.2, 0.3]), arm.phi0)[2, 2]
