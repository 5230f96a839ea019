"""The URDF chain's geometry, parameters, limits and energy against references of their own.

SciPy's ``Rotation`` for the URDF's roll-pitch-yaw and the joints' rotations (fixed-axis x-y-z, ``from_euler("xyz")``;
a turn about an axis, ``from_rotvec``); the parallel-axis theorem written out for a link's ten parameters; Pinocchio's
forward kinematics (``updateFramePlacements``) for every link's position and its ``computePotentialEnergy`` for the
potential energy (up to a constant: differences between states) on the Panda; a hand-written URDF for the limits and
the friction read; a matrix built with known dependent columns for the base-parameter reduction. Tolerances: 1e-12 on
rotations and parameters (a few operations on numbers of order 1), 1e-10 relative on the Panda's positions and
energies (recursions over 7 bodies, as tests/test_urdf_chain.py).
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tvadapt._errors import ScenarioError
from tvadapt.models._urdf_chain import (
    PANDA_FINGERS,
    PANDA_URDF,
    Inertial,
    Payload,
    _joint_motion,
    base_columns,
    chain_model,
    example_robot_path,
    link_parameters,
    panda,
    rpy_matrix,
)


def test_rpy_is_fixed_axis_roll_pitch_yaw(rng):
    for _ in range(50):
        rpy = rng.uniform(-math.pi, math.pi, 3)
        np.testing.assert_allclose(rpy_matrix(rpy), Rotation.from_euler("xyz", rpy).as_matrix(), rtol=0, atol=1e-12)


def test_a_joint_turns_about_its_axis_and_slides_along_it(rng):
    for _ in range(50):
        a = rng.normal(size=3)
        a /= np.linalg.norm(a)
        v = rng.uniform(-4, 4, 3)
        T = _joint_motion("revolute", a, v)
        for k in range(3):
            np.testing.assert_allclose(T[k, :3, :3], Rotation.from_rotvec(a * v[k]).as_matrix(), rtol=0, atol=1e-12)
            np.testing.assert_array_equal(T[k, :3, 3], 0.0)
            np.testing.assert_array_equal(T[k, 3], [0, 0, 0, 1])
        P = _joint_motion("prismatic", a, v[0])
        np.testing.assert_allclose(P[:3, 3], v[0] * a, rtol=1e-15)
        np.testing.assert_array_equal(P[:3, :3], np.eye(3))


def test_a_links_ten_parameters_by_the_parallel_axis_theorem(rng):
    """About the frame's origin: m, m c, and I_o = R Ic R^T + m (|c|^2 1 - c c^T), c = R com + p, in Pinocchio's order
    [m, mcx, mcy, mcz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]."""
    for _ in range(30):
        m = rng.uniform(0.1, 5)
        com = rng.normal(size=3)
        A = rng.normal(size=(3, 3))
        Ic = A @ A.T + np.eye(3)
        R = Rotation.random(random_state=int(rng.integers(1 << 30))).as_matrix()
        p = rng.normal(size=3)
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, p
        c = R @ com + p
        x, y, z = c
        J = R @ Ic @ R.T
        want = [m, m * x, m * y, m * z, J[0, 0] + m * (y * y + z * z), J[0, 1] - m * x * y, J[1, 1] + m * (x * x + z * z),
                J[0, 2] - m * x * z, J[1, 2] - m * y * z, J[2, 2] + m * (x * x + y * y)]
        np.testing.assert_allclose(link_parameters(Inertial(m, com, Ic), T), want, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(link_parameters(None, np.eye(4)), np.zeros(10))
    np.testing.assert_array_equal(link_parameters(Inertial(0.0, np.ones(3), np.zeros((3, 3))), np.eye(4)), np.zeros(10))
    # a massless link with an inertia still counts (a rotor): its inertia only
    got = link_parameters(Inertial(0.0, np.ones(3), np.diag([1.0, 2.0, 3.0])), np.eye(4))
    np.testing.assert_array_equal(got, [0, 0, 0, 0, 1.0, 0, 2.0, 0, 0, 3.0])


URDF = """<?xml version="1.0"?>
<robot name="hand">
  <link name="base"/>
  <link name="a"><inertial><mass value="2.0"/><origin xyz="0.1 0 0"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial></link>
  <link name="b"><inertial><mass value="1.0"/><origin xyz="0 0.2 0"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="c"><inertial><mass value="0.5"/><origin xyz="0 0 0.05"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/><origin xyz="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit effort="40" lower="-2.5" upper="2.0" velocity="3.0"/><dynamics damping="0.7" friction="1.5"/></joint>
  <joint name="j2" type="continuous"><parent link="a"/><child link="b"/><origin xyz="0.4 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/><limit effort="20" lower="-1" upper="1" velocity="5.0"/></joint>
  <joint name="j3" type="prismatic"><parent link="b"/><child link="c"/><origin xyz="0 0.3 0"/><axis xyz="0 2 0"/>
    <limit effort="100" lower="0" upper="0.2" velocity="0.5"/><dynamics damping="3.0"/></joint>
  <joint name="tipj" type="fixed"><parent link="c"/><child link="tip"/><origin xyz="0 0 0.1"/></joint>
</robot>
"""


@pytest.fixture(scope="module")
def hand(tmp_path_factory):
    path = tmp_path_factory.mktemp("urdf") / "hand.urdf"
    path.write_text(URDF)
    return chain_model(path)


def test_the_limits_and_friction_are_the_urdfs(hand):
    np.testing.assert_array_equal(hand.torque_limit, [40.0, 20.0, 100.0])
    np.testing.assert_array_equal(hand.velocity_limit, [3.0, 5.0, 0.5])
    np.testing.assert_array_equal(hand.position_limits, [[-2.5, 2.0], [-np.inf, np.inf], [0.0, 0.2]])  # continuous: none
    np.testing.assert_array_equal(hand.friction, [0.7, 0.0, 3.0, 1.5, 0.0, 0.0])  # [damping..., friction...]
    assert hand.joint_names == ("j1", "j2", "j3") and hand.name == "urdf:hand"
    assert hand.link_names == ["a", "b", "c", "tip"]


def _fk(q):
    """The hand-written URDF's link origins by hand: Rz(q1) at 0.3 up; then 0.4 along a's x, Rx(pi/2), Rz(q2); then
    0.3 along b's y, sliding q3 along b's y; the tip 0.1 along c's z."""
    def Rz(a):
        return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    Rx = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]])
    pa, Ra = np.array([0, 0, 0.3]), Rz(q[0])
    pb, Rb = pa + Ra @ [0.4, 0, 0], Ra @ Rx @ Rz(q[1])
    pc = pb + Rb @ [0, 0.3 + q[2], 0]
    return {"a": pa, "b": pb, "c": pc, "tip": pc + Rb @ [0, 0, 0.1]}


def test_link_positions_by_hand(hand, rng):
    Q = np.column_stack([rng.uniform(-2, 2, 20), rng.uniform(-3, 3, 20), rng.uniform(0, 0.2, 20)])
    for link in ("a", "b", "c", "tip"):
        got = hand.link_position(Q, link)
        assert got.shape == (20, 3)
        for k in range(20):
            np.testing.assert_allclose(got[k], _fk(Q[k])[link], rtol=0, atol=1e-12)
        np.testing.assert_allclose(hand.link_position(Q[3], link), _fk(Q[3])[link], rtol=0, atol=1e-12)  # one state: (3,)
    with pytest.raises(ScenarioError, match="link 'base' is not a link the chain moves; allowed: a, b, c, tip"):
        hand.link_position(Q[0], "base")


def test_the_body_transforms_by_hand(hand, rng):
    q = np.array([0.3, -1.1, 0.05])
    T = hand.body_transforms(q)
    assert len(T) == 3
    fk = _fk(q)
    for i, link in enumerate("abc"):
        np.testing.assert_allclose(T[i][:3, 3], fk[link], rtol=0, atol=1e-12)


def test_the_potential_energy_of_the_hand_written_arm(hand, rng):
    """V = -g . sum m_i c_i with g = (0, 0, -9.81): 9.81 times the sum of each link's mass times its centre's height
    (the centres by hand from _fk), up to a constant; and g(q) = dV/dq (central differences, 1e-6)."""
    phi = hand.parameters_of()

    def V_hand(q):
        fk = _fk(q)
        h = 0.0
        for link, m, com in (("a", 2.0, [0.1, 0, 0]), ("b", 1.0, [0, 0.2, 0]), ("c", 0.5, [0, 0, 0.05])):
            R = _R(q, link)  # the centre: the link's origin plus its frame's rotation applied to com
            h += m * (fk[link] + R @ com)[2]
        return 9.81 * h

    q0 = np.zeros(3)
    for _ in range(10):
        q = np.array([rng.uniform(-2, 2), rng.uniform(-3, 3), rng.uniform(0, 0.2)])
        assert hand.potential_energy(q, phi) - hand.potential_energy(q0, phi) == pytest.approx(V_hand(q) - V_hand(q0), abs=1e-12)
        d = np.array([(hand.potential_energy(q + e, phi) - hand.potential_energy(q - e, phi)) / 2e-6 for e in np.eye(3) * 1e-6])
        np.testing.assert_allclose(d, hand.gravity(q, phi), rtol=1e-6, atol=1e-6)


def _R(q, link):
    def Rz(a):
        return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    Rx = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]])
    return Rz(q[0]) if link == "a" else Rz(q[0]) @ Rx @ Rz(q[1])


def test_base_columns_of_a_matrix_with_known_dependencies(rng):
    """Columns 0, 1, 3 independent; 2 = 2 c0 - c1; 4 = 0; 5 = 0.5 c3 + c0: kept [0, 1, 3], dropped [2, 4, 5] with K
    their coefficients, and the zero column said so."""
    A = rng.normal(size=(40, 3))
    W = np.column_stack([A[:, 0], A[:, 1], 2 * A[:, 0] - A[:, 1], A[:, 2], np.zeros(40), 0.5 * A[:, 2] + A[:, 0]])
    kept, dropped, K, zero = base_columns(W)
    assert list(kept) == [0, 1, 3] and list(dropped) == [2, 4, 5] and zero == [4]
    np.testing.assert_allclose(K, [[2, 0, 1], [-1, 0, 0], [0, 0, 0.5]], rtol=0, atol=1e-12)
    # the default tolerance is 1e-9 of the column's size: a column off the span by 1e-7 of it is kept, by 1e-11 dropped
    W2 = np.column_stack([A[:, 0], A[:, 0] + 1e-7 * A[:, 1]])
    W4 = np.column_stack([A[:, 0], A[:, 0] + 1e-11 * A[:, 1]])
    assert list(base_columns(W2)[0]) == [0, 1] and list(base_columns(W4)[0]) == [0]
    # nothing acts: every column dropped as zero, none kept
    kept, dropped, K, zero = base_columns(np.zeros((5, 3)))
    assert kept.size == 0 and list(dropped) == [0, 1, 2] and zero == [0, 1, 2] and K.shape == (0, 3)
    # an entry of K below 1e-10 of the largest is exactly zero
    W3 = np.column_stack([A[:, 0], A[:, 1], 3 * A[:, 0] + 1e-13 * A[:, 1]])
    _, _, K3, _ = base_columns(W3)
    assert K3[1, 0] == 0.0 and K3[0, 0] == pytest.approx(3.0, rel=1e-12)


def test_the_notes_name_what_does_not_act(tmp_path):
    """j1 turns about the vertical (gravity along it, its origin fixed): of body 1's ten parameters only Izz1 acts on
    the dynamics, so the nine others are noted as not appearing, and Izz1 is a base parameter. (The model is built
    here, not by the module's fixture: a mutation tool credits a fixture's work to the first test that uses it.)"""
    path = tmp_path / "hand.urdf"
    path.write_text(URDF)
    hand = chain_model(path)
    for p in ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz"):
        assert f"{p}1 ({p}[j1]) does not appear in the dynamics" in hand.notes
    assert not any(n.startswith("Izz1 ") for n in hand.notes)
    assert hand.parameter_names[0].startswith("Izz1")
    assert set(hand.combinations) == set(hand.parameter_names)
    # j2 sits 0.4 m out along body 1's x: body 2's mass adds 0.4^2 = 0.16 of it to Izz1 (the parallel-axis theorem);
    # j3 slides along body 2's y without turning, so body 3's products of inertia add to body 2's with coefficient 1
    assert hand.combinations["Izz1R"].startswith("Izz[j1] + 0.16*m[j2]")
    assert hand.combinations["mcx2"] == "mcx[j2]"  # a kept column's own coefficient is exactly 1: no "1*"
    # the folded coefficient is 1 to round-off (least squares): printed "1*" when it is not exactly 1 (baseline CPU)
    assert re.fullmatch(r"Ixy\[j2\] \+ (1\*)?Ixy\[j3\]", hand.combinations["Ixy2R"]), hand.combinations["Ixy2R"]


@pytest.fixture(scope="module")
def panda_arm():
    pin = pytest.importorskip("pinocchio")
    try:
        arm = panda(payload=Payload("panda_hand_tcp", com=(0.03, -0.02, 0.04), inertia_per_kg=(2e-3, 3e-3, 1e-3)))
    except ScenarioError as exc:
        pytest.skip(str(exc))
    pm = pin.buildModelFromUrdf(str(example_robot_path(PANDA_URDF)))
    pm = pin.buildReducedModel(pm, [pm.getJointId(j) for j in PANDA_FINGERS], pin.neutral(pm))
    pm.gravity.linear[:] = [0.0, 0.0, -9.81]
    return arm, pm, pin


def test_the_pandas_link_positions_are_pinocchios(panda_arm, rng):
    arm, pm, pin = panda_arm
    data = pm.createData()
    Q = rng.uniform(-2.5, 2.5, (40, 7))
    for link in ("panda_link1", "panda_link4", "panda_link7", "panda_hand", "panda_hand_tcp", "panda_leftfinger"):
        got = arm.link_position(Q, link)
        fid = pm.getFrameId(link)
        for k in range(40):
            pin.framesForwardKinematics(pm, data, Q[k])
            ref = data.oMf[fid].translation
            np.testing.assert_allclose(got[k], ref, rtol=0, atol=1e-10 * max(1.0, np.abs(ref).max()), err_msg=link)


def test_the_pandas_potential_energy_is_pinocchios(panda_arm, rng):
    """Pinocchio's computePotentialEnergy (its gravity (0, 0, -9.81), the payload added to the hand's body), V(q) -
    V(q0): the constant dropped with the base parameters cancels."""
    arm, pm, pin = panda_arm
    q0 = np.zeros(7)
    for mp in (0.0, 1.7):
        m = pm.copy()
        frame = m.frames[m.getFrameId("panda_hand_tcp")]
        m.inertias[frame.parentJoint] = m.inertias[frame.parentJoint] + frame.placement.act(
            pin.Inertia(mp, np.array([0.03, -0.02, 0.04]), mp * np.diag([2e-3, 3e-3, 1e-3])))
        data = m.createData()
        phi = arm.parameters_of([mp])
        for _ in range(20):
            q = rng.uniform(-2.5, 2.5, 7)
            ref = pin.computePotentialEnergy(m, data, q) - pin.computePotentialEnergy(m, data, q0)
            got = arm.potential_energy(q, phi) - arm.potential_energy(q0, phi)
            assert got == pytest.approx(ref, rel=1e-10, abs=1e-10)


def test_the_payloads_full_parameters(panda_arm):
    """Pi(m_p) = Pi + m_p u, u the payload's ten parameters per kg on the hand's body (the last, body 7) and zero on
    the others; phi(m_p) = phi0 + m_p e_last."""
    arm, _, _ = panda_arm
    u = arm.payload_parameters(arm.payload)
    assert not np.any(u[:60]) and u[60] == 1.0
    np.testing.assert_array_equal(arm.full_parameters_of([2.0]), arm.Pi + 2.0 * u)
    np.testing.assert_array_equal(arm.full_parameters_of(), arm.Pi)
    np.testing.assert_array_equal(arm.parameters_of([2.0]) - arm.parameters_of(), np.eye(44)[-1] * 2.0)
    assert arm.physical_minimum == {"m_p": 0.0}


def test_the_panda_model_carries_the_documented_box():
    """``panda`` with payload: a 0.10 x 0.08 x 0.06 m box at the hand's tool centre point, its centre of mass at
    (0.03, -0.02, 0.04), a uniform box's inertia per kg ((b^2 + c^2)/12, (a^2 + c^2)/12, (a^2 + b^2)/12)."""
    from tvadapt.models._urdf_chain import PANDA_PAYLOAD, panda_with_payload
    a, b, c = 0.10, 0.08, 0.06
    assert PANDA_PAYLOAD.link == "panda_hand_tcp" and PANDA_PAYLOAD.com == (0.03, -0.02, 0.04)
    np.testing.assert_allclose(PANDA_PAYLOAD.inertia_per_kg, [(b * b + c * c) / 12, (a * a + c * c) / 12, (a * a + b * b) / 12],
                               rtol=1e-15)
    try:
        arm = panda_with_payload()
    except ScenarioError as exc:
        pytest.skip(str(exc))
    assert arm.payload == PANDA_PAYLOAD and arm.m == 44 and arm.parameter_names[-1] == "m_p" and arm.name == "panda"


def test_a_payload_on_the_hand_written_arm(tmp_path):
    """A payload on link tip (fixed 0.1 m along body 3's z): its ten parameters per kg are a unit mass at com + (0, 0,
    0.1) in body 3's frame with the given inertia (the parallel-axis theorem by hand), kept as the last parameter m_p
    with phi = phi0 + m_p e_last and a minimum of 0; the notes keep the columns that do not act and add the payload's."""
    path = tmp_path / "hand.urdf"
    path.write_text(URDF)
    plain = chain_model(path)
    arm = chain_model(path, payload=Payload("tip", com=(0.01, 0.02, 0.03), inertia_per_kg=(1e-3, 2e-3, 3e-3)))
    u = arm.payload_parameters(arm.payload)
    x, y, z = 0.01, 0.02, 0.13
    np.testing.assert_allclose(u[20:30], [1.0, x, y, z, 1e-3 + y * y + z * z, -x * y, 2e-3 + x * x + z * z, -x * z, -y * z,
                                          3e-3 + x * x + y * y], rtol=1e-12, atol=1e-15)
    assert not np.any(u[:20])
    assert arm.m == plain.m + 1 and arm.parameter_names == plain.parameter_names + ("m_p",)
    assert arm.physical_names == ("m_p",) and arm.physical_minimum == {"m_p": 0.0}
    np.testing.assert_array_equal(arm.phi_B[:, 0], np.eye(arm.m)[-1])
    np.testing.assert_array_equal(arm.parameters_of([1.5]), np.append(plain.parameters_of(), 1.5))
    assert arm.notes[:-1] == plain.notes and "the column of m_p lies in the span" in arm.notes[-1]
    assert "m_p" in arm.combinations and "'tip'" in arm.combinations["m_p"]
    q, dq, ddq = np.array([0.3, -0.7, 0.1]), np.array([0.5, 1.0, -0.2]), np.array([1.0, -2.0, 0.3])
    # the payload's torque is the regressor's column u (Y1 u m_p): the plant with 1.5 kg more at tip
    np.testing.assert_allclose(arm.regressor(q, dq, dq, ddq) @ arm.parameters_of([1.5]),
                               plain.regressor(q, dq, dq, ddq) @ plain.parameters_of()
                               + 1.5 * arm.regressor(q, dq, dq, ddq)[:, -1], rtol=1e-12, atol=1e-12)
    with pytest.raises(ScenarioError, match=r"payload\.link: 'base' is not a link the chain moves; its links are \['a', 'b', 'c', 'tip'\]"):
        chain_model(path, payload=Payload("base"))
    with pytest.raises(ScenarioError, match="payload.inertia_per_kg: three diagonal entries or a 3x3 matrix"):
        chain_model(path, payload=Payload("tip", inertia_per_kg=(1.0, 2.0)))
    plain_m = chain_model(path, payload=None)
    assert plain_m.physical_names == () and plain_m.physical_minimum == {} and plain_m.phi_B.shape == (plain.m, 0)


def test_without_example_robot_data_the_error_says_what_to_install(monkeypatch):
    import importlib.metadata as md

    def missing(name):
        raise md.PackageNotFoundError(name)

    monkeypatch.setattr(md, "distribution", missing)
    with pytest.raises(ScenarioError) as info:
        example_robot_path(PANDA_URDF)
    assert str(info.value) == ("the robot's URDF comes from the example-robot-data package: pip install 'tvadapt[urdf]' "
                               "(or pip install example-robot-data)")


def test_the_urdfs_defaults(tmp_path):
    """URDF's defaults: a joint without <axis> turns about x, an <inertial> without <origin> has its centre of mass
    at the link's origin, unrotated; a joint without <limit> or <dynamics> is unlimited and frictionless."""
    from tvadapt.models._urdf_chain import read_chain
    path = tmp_path / "defaults.urdf"
    path.write_text("""<?xml version="1.0"?>
<robot name="defaults">
  <link name="base"/>
  <link name="a"><inertial><mass value="2.0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial></link>
  <joint name="j" type="continuous"><parent link="base"/><child link="a"/></joint>
</robot>
""")
    chain = read_chain(path)
    np.testing.assert_array_equal(chain.axis, [[1.0, 0.0, 0.0]])
    np.testing.assert_array_equal(chain.Pi, [2.0, 0, 0, 0, 0.01, 0, 0.02, 0, 0, 0.03])
    np.testing.assert_array_equal(chain.p, [[0.0, 0.0, 0.0]]) and np.testing.assert_array_equal(chain.R, [np.eye(3)])
    j = chain.joints[0]
    assert (j.effort, j.velocity, j.lower, j.upper, j.damping, j.friction) == (np.inf, np.inf, -np.inf, np.inf, 0.0, 0.0)


def test_a_mimic_joint_must_be_locked(tmp_path):
    path = tmp_path / "mimic.urdf"
    path.write_text(URDF.replace('<axis xyz="0 0 1"/><limit effort="20"', '<axis xyz="0 0 1"/><mimic joint="j1"/><limit effort="20"'))
    with pytest.raises(ScenarioError, match=r"joint 'j2' is a mimic joint; lock it \(locked = \{'j2': 0.0\}\)"):
        chain_model(path)
    assert chain_model(path, locked={"j2": 0.0}).joint_names == ("j1", "j3")


def test_a_robot_without_a_name_is_named_after_its_file_and_integer_states_are_states(tmp_path, hand):
    path = tmp_path / "noname.urdf"
    path.write_text(URDF.replace('<robot name="hand">', "<robot>"))
    assert chain_model(path).name == "urdf:noname"
    phi = hand.parameters_of()
    q = [0, 1, 0]  # a state written with integers is the same state
    for f, args in ((hand.gravity, (q, phi)), (hand.mass_matrix, (q, phi)), (hand.coriolis_matrix, (q, [1, 0, 2], phi)),
                    (hand.regressor, (q, [1, 0, 2], [0, 1, 0], [2, 0, 1]))):
        floats = [np.asarray(a, float) for a in args]
        np.testing.assert_array_equal(f(*args), f(*floats))
    np.testing.assert_array_equal(hand.link_position(q, "tip"), hand.link_position(np.asarray(q, float), "tip"))
