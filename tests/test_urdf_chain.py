"""Robots from their URDF through tvadapt's own recursive regressor, against Pinocchio (the independent reference).

The arms are example-robot-data's Franka Emika Panda (fingers locked), UR5 and xArm7. Pinocchio reads the same URDF
with its own parser and computes with its own algorithms (``computeJointTorqueRegressor``, ``rnea``, ``crba``,
``computeGeneralizedGravity``, and ``computeRNEADerivatives`` for dM/dq, from which the Christoffel symbols follow).

Tolerance: 1e-10 relative to the largest entry of the reference. Both sides are double-precision recursions over
7 bodies of a few dozen operations each; their round-off is ~1e-15 relative (measured: below 1e-14), so 1e-10
leaves four orders for the different operation orders and still fails on any wrong term (a wrong sign, frame or
factor 1/2 is an O(1) relative error).
"""

import numpy as np
import pytest

from tvadapt._errors import ScenarioError
from tvadapt.models import _recursive as recursive
from tvadapt.models._urdf_chain import PANDA_FINGERS, PANDA_URDF, Payload, chain_model, example_robot_path, panda

pin = pytest.importorskip("pinocchio")

ROBOTS = {"panda": (PANDA_URDF, PANDA_FINGERS), "ur5": ("ur_description/urdf/ur5_robot.urdf", {}),
          "xarm7": ("xarm_description/urdf/xarm7.urdf", {})}
REL = 1e-10


def _compiled() -> bool:
    from tvadapt.engine._build import numba_available
    return numba_available()


def _full_regressor():
    """The recursion's regressor on a context of the full 10 n parameters: compiled when numba is available."""
    if _compiled():
        from tvadapt.engine._context import compiled_module
        return compiled_module("tvadapt.models._recursive").py_regressor
    return recursive.regressor_into


STATES = 500 if _compiled() else 30  # the Python path is ~1000x slower; the compiled one is the same code (tested below)


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def robot(request):
    try:
        path = example_robot_path(ROBOTS[request.param][0])
    except ScenarioError as exc:
        pytest.skip(str(exc))
    locked = ROBOTS[request.param][1]
    arm = chain_model(path, locked=locked)
    pm = pin.buildModelFromUrdf(str(path))
    if locked:
        pm = pin.buildReducedModel(pm, [pm.getJointId(j) for j in locked], pin.neutral(pm))
    pm.gravity.linear[:] = [0.0, 0.0, -9.81]
    full = arm._context([(k, k, 1.0) for k in range(10 * arm.n)], 10 * arm.n)
    return request.param, arm, pm, pm.createData(), full


def _close(got, want, what):
    scale = max(np.abs(want).max(), 1e-300)
    err = np.abs(np.asarray(got) - want).max() / scale
    assert err < REL, f"{what}: relative error {err:.3g}"


def _states(arm, rng, k):
    n = arm.n
    for _ in range(k):
        yield (rng.uniform(-np.pi, np.pi, n), rng.normal(0, 2, n), rng.normal(0, 2, n), rng.normal(0, 5, n))


def test_the_reader_gives_pinocchios_bodies_and_limits(robot):
    name, arm, pm, _, _ = robot
    assert arm.joint_names == tuple(pm.names[1:])
    Pi = np.concatenate([pm.inertias[j].toDynamicParameters() for j in range(1, pm.njoints)])
    _close(arm.Pi, Pi, f"{name}: the bodies' ten parameters")
    np.testing.assert_array_equal(arm.torque_limit, pm.effortLimit)
    np.testing.assert_array_equal(arm.position_limits[:, 0], pm.lowerPositionLimit)
    np.testing.assert_array_equal(arm.position_limits[:, 1], pm.upperPositionLimit)


def test_the_full_regressor_is_pinocchios_joint_torque_regressor(robot, rng):
    name, arm, pm, data, full = robot
    n = arm.n
    Y = np.empty((n, 10 * n))
    reg = _full_regressor()
    for q, v, _, a in _states(arm, rng, STATES):
        reg(full, q, v, v, a, Y)
        _close(Y, pin.computeJointTorqueRegressor(pm, data, q, v, a), f"{name}: Y(q, v, v, a)")


def test_model_terms_equal_pinocchios_rnea_crba_and_christoffel(robot, rng):
    """Y1 phi = M ddqr + C dqr + g with Pinocchio's M, g and the Christoffel C from Pinocchio's dM/dq; Y2 phi' =
    M(q, phi') x; C(q, dq) dq = rnea(q, dq, 0) - g; Mdot - 2C - F skew-symmetric."""
    name, arm, pm, data, _ = robot
    n = arm.n
    phi = arm.parameters_of()
    rate = rng.normal(size=arm.m)  # any phi': M is linear in phi
    eye = np.eye(n)
    for k, (q, dq, dqr, ddqr) in enumerate(_states(arm, rng, STATES)):
        M = np.array(pin.crba(pm, data, q))
        M = np.triu(M) + np.triu(M, 1).T
        g = np.array(pin.computeGeneralizedGravity(pm, data, q))
        _close(arm.mass_matrix(q, phi), M, f"{name}: M")
        _close(arm.gravity(q, phi), g, f"{name}: g")
        C = arm.coriolis_matrix(q, dq, phi)
        _close(C @ dq, np.array(pin.rnea(pm, data, q, dq, 0 * dq)) - g, f"{name}: C(q, dq) dq")
        x = dqr
        _close(arm.inertia_regressor(q, x) @ rate, arm.mass_matrix(q, rate) @ x, f"{name}: Y2 phi' = M(q, phi') x")
        if k % 5 == 0:  # the Christoffel symbols from Pinocchio's analytical dM/dq (n + 1 derivative calls per state)
            D = np.empty((n, n, n))  # D[i, j, k] = dM_ij / dq_k
            z = np.zeros(n)
            base = np.array(pin.computeRNEADerivatives(pm, data, q, z, z)[0])
            for j in range(n):
                D[:, j, :] = np.array(pin.computeRNEADerivatives(pm, data, q, z, eye[j])[0]) - base
            Cc = 0.5 * (np.einsum("ijk,k->ij", D, dq) + np.einsum("ikj,k->ij", D, dq) - np.einsum("jki,k->ij", D, dq))
            _close(C, Cc, f"{name}: C against the Christoffel symbols")
            want = M @ ddqr + Cc @ dqr + g
            _close(arm.regressor(q, dq, dqr, ddqr) @ phi, want, f"{name}: Y1 phi")
            Mdot = np.einsum("ijk,k->ij", D, dq) + arm.mass_matrix(q, rate)  # dM/dt with phi' = rate
            N = Mdot - 2 * C - arm.mass_matrix(q, rate)
            assert np.abs(N + N.T).max() < REL * np.abs(Mdot).max(), f"{name}: Mdot - 2C - F is not skew-symmetric"
        else:
            want = M @ ddqr + C @ dqr + g
            _close(arm.regressor(q, dq, dqr, ddqr) @ phi, want, f"{name}: Y1 phi")


def test_base_parameters_keep_the_dynamics_and_are_independent(robot, rng):
    name, arm, pm, data, full = robot
    n = arm.n
    Yf = np.empty((n, 10 * n))
    rows = []
    reg = _full_regressor()
    for q, dq, dqr, ddqr in _states(arm, rng, 30):
        reg(full, q, dq, dqr, ddqr, Yf)
        Yb = arm.regressor(q, dq, dqr, ddqr)
        _close(Yb @ arm.parameters_of(), Yf @ arm.Pi, f"{name}: Y_base phi = Y_full Pi")
        _close(Yb, Yf[:, arm.base_columns], f"{name}: the base columns")
        rows.append(Yb)
    W = np.vstack(rows)
    s = np.linalg.svd(W / np.sqrt((W * W).sum(axis=0)), compute_uv=False)
    assert s[-1] > 1e-6 * s[0], f"{name}: the base parameters' columns are not independent"
    assert set(arm.combinations) == set(arm.parameter_names)
    assert all(isinstance(v, str) and v for v in arm.combinations.values())


def test_the_panda_has_43_base_parameters_and_its_payload_is_one_more():
    """43 is the count identified for the Panda without friction (Gaz, Cognetti, Oliva, Robuffo Giordano, De Luca,
    IEEE RA-L 2019); the payload's mass is kept apart as the 44th, phi = phi0 + B m_p."""
    try:
        arm = panda()
    except ScenarioError as exc:
        pytest.skip(str(exc))
    assert arm.m == 43
    load = panda(payload=Payload("panda_hand_tcp", com=(0.02, 0.01, 0.03), inertia_per_kg=(2e-3, 2e-3, 1e-3)))
    assert load.m == 44 and load.parameter_names[-1] == "m_p" and load.physical_names == ("m_p",)
    rng = np.random.default_rng(5)
    q, dq, dqr, ddqr = next(_states(load, rng, 1))
    for mp in (0.0, 2.5):
        phi = load.parameters_of([mp])
        # the payload as a body of the reference: Pinocchio with the payload's inertia added at its link's frame
        pm = pin.buildModelFromUrdf(str(example_robot_path(PANDA_URDF)))
        pm = pin.buildReducedModel(pm, [pm.getJointId(j) for j in PANDA_FINGERS], pin.neutral(pm))
        pm.gravity.linear[:] = [0.0, 0.0, -9.81]
        frame = pm.frames[pm.getFrameId("panda_hand_tcp")]
        I = pin.Inertia(mp, np.array([0.02, 0.01, 0.03]), mp * np.diag([2e-3, 2e-3, 1e-3]))
        pm.inertias[frame.parentJoint] = pm.inertias[frame.parentJoint] + frame.placement.act(I)
        data = pm.createData()
        _close(load.regressor(q, dq, dq, ddqr) @ phi, pin.rnea(pm, data, q, dq, ddqr), f"payload {mp} kg: Y1 phi")


def _bitwise_equal(a, b, name):
    """Equal bit for bit: the float64 arrays compared as their int64 bit patterns, so -0.0 and 0.0 differ (and a NaN
    equals only the same NaN), which assert_array_equal on the floats does not see."""
    np.testing.assert_array_equal(np.ascontiguousarray(a).view(np.int64), np.ascontiguousarray(b).view(np.int64), err_msg=name)


def test_bitwise_equal_sees_the_sign_of_a_zero():
    _bitwise_equal(np.array([0.0, 1.0]), np.array([0.0, 1.0]), "same")
    with pytest.raises(AssertionError):
        _bitwise_equal(np.array([0.0, 1.0]), np.array([-0.0, 1.0]), "signed zero")


def test_compiled_and_python_functions_are_bitwise_equal(rng):
    if not _compiled():
        pytest.skip("numba not available")
    from tvadapt.engine import _context as context
    arm = panda(payload=Payload("panda_hand_tcp", com=(0.02, 0.01, 0.03)))
    c, p = context.model_into(arm, True), context.model_into(arm, False)
    n, m = arm.n, arm.m
    for q, dq, dqr, ddqr in _states(arm, rng, 3):
        phi = arm.parameters_of([1.7])
        for name, args, shape in (("mass_matrix", (q, phi), (n, n)), ("coriolis_matrix", (q, dq, phi), (n, n)),
                                  ("gravity", (q, phi), (n,)), ("regressor", (q, dq, dqr, ddqr), (n, m)),
                                  ("inertia_regressor", (q, dqr), (n, m))):
            a, b = np.full(shape, np.nan), np.full(shape, np.nan)
            c[name](*args, a)
            p[name](*args, b)
            _bitwise_equal(a, b, name)


def test_the_caches_never_change_a_result(rng):
    """ctx keeps the kinematics of the last q, Pi of the last phi and I_i psi_{k,i} of both: a long random sequence of
    calls at repeated, nearby (one ulp, -0.0 for 0.0) and new points, phi = 0 among them, gives bit for bit what each
    call gives on a fresh copy of ctx with nothing cached (and M(q, 0) = 0 exactly, M at a non-finite q non-finite)."""
    try:
        arm = panda(payload=Payload("panda_hand_tcp", com=(0.02, 0.01, 0.03)))
    except ScenarioError as exc:
        pytest.skip(str(exc))
    if _compiled():
        from tvadapt.engine._context import compiled_module
        mod = compiled_module("tvadapt.models._recursive")
        f = {name: getattr(mod, f"py_{name}") for name in recursive.FUNCTIONS}
    else:
        f = {name: getattr(recursive, f"{name}_into") for name in recursive.FUNCTIONS}
    n, m = arm.n, arm.m
    pristine = arm.context.copy()
    flags = int(pristine[recursive.H_FLAGS])
    pristine[flags: flags + 3] = 0.0
    live = pristine.copy()
    q0 = rng.uniform(-2, 2, n)
    q0[3] = 0.0
    qs = [q0, np.nextafter(q0, 9.0), np.where(q0 == 0.0, -0.0, q0), rng.uniform(-2, 2, n)]
    phis = [arm.parameters_of([2.5]), arm.parameters_of([0.0]), np.zeros(m), rng.normal(size=m)]
    shapes = {"mass_matrix": (n, n), "coriolis_matrix": (n, n), "gravity": (n,), "regressor": (n, m),
              "inertia_regressor": (n, m)}
    q, phi = qs[0], phis[0]
    for _ in range(200 if _compiled() else 60):  # as the kernel calls them: q and phi often kept from the last call
        name = rng.choice(sorted(shapes))
        q = q if rng.random() < 0.6 else qs[rng.integers(4)]
        phi = phi if rng.random() < 0.6 else phis[rng.integers(4)]
        v = [rng.normal(size=n) for _ in range(3)]
        args = {"mass_matrix": (q, phi), "coriolis_matrix": (q, v[0], phi), "gravity": (q, phi),
                "regressor": (q, v[0], v[1], v[2]), "inertia_regressor": (q, v[0])}[name]
        a, b = np.full(shapes[name], np.nan), np.full(shapes[name], np.nan)
        f[name](live, *args, a)
        f[name](pristine.copy(), *args, b)
        _bitwise_equal(a, b, name)
        if name == "mass_matrix" and not np.any(phi):
            assert np.all(a == 0.0)
    M = np.empty((n, n))
    f["mass_matrix"](live, np.where(np.arange(n) == 2, np.nan, q0), np.zeros(m), M)
    assert np.isnan(M).any()  # the pass ran (M(q, 0) = 0 holds only at a finite q)


PRISMATIC_URDF = """<robot name="cart-arm">
  <link name="base"/>
  <link name="cart"><inertial><origin xyz="0.1 0.02 -0.03" rpy="0.1 0.2 0.3"/><mass value="3.0"/>
    <inertia ixx="0.05" ixy="0.001" ixz="0.002" iyy="0.04" iyz="0.003" izz="0.03"/></inertial></link>
  <link name="tool"><inertial><origin xyz="0 0 0.05"/><mass value="0.2"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.0005"/></inertial></link>
  <link name="arm"><inertial><origin xyz="0.2 0 0.01"/><mass value="1.5"/>
    <inertia ixx="0.01" ixy="0" ixz="0.001" iyy="0.02" iyz="0" izz="0.02"/></inertial></link>
  <link name="lift"><inertial><origin xyz="0 0.03 0.1"/><mass value="0.8"/>
    <inertia ixx="0.004" ixy="0.0002" ixz="0" iyy="0.003" iyz="0" izz="0.002"/></inertial></link>
  <joint name="slide" type="prismatic"><parent link="base"/><child link="cart"/>
    <origin xyz="0 0 0.3" rpy="0.3 0 0.2"/><axis xyz="1 1 0"/><limit effort="100" lower="-1" upper="1" velocity="1"/></joint>
  <joint name="tool_mount" type="fixed"><parent link="cart"/><child link="tool"/><origin xyz="0 0.1 0" rpy="0 0.5 0"/></joint>
  <joint name="shoulder" type="revolute"><parent link="cart"/><child link="arm"/>
    <origin xyz="0.05 0 0.1" rpy="0 -0.4 1.0"/><axis xyz="0 1 0.2"/><limit effort="50" lower="-3" upper="3" velocity="2"/>
    <dynamics damping="0.4" friction="0.2"/></joint>
  <joint name="lift" type="prismatic"><parent link="arm"/><child link="lift"/>
    <origin xyz="0.4 0 0" rpy="0.7 0 0"/><axis xyz="0 0 1"/><limit effort="30" lower="0" upper="0.3" velocity="1"/></joint>
</robot>
"""


def test_prismatic_joints_fixed_joints_and_oblique_axes_against_pinocchio(tmp_path, rng):
    path = tmp_path / "cart-arm.urdf"
    path.write_text(PRISMATIC_URDF)
    arm = chain_model(path)
    pm = pin.buildModelFromUrdf(str(path))
    pm.gravity.linear[:] = [0.0, 0.0, -9.81]
    data = pm.createData()
    assert arm.n == 3 and arm.joint_names == ("slide", "shoulder", "lift")
    np.testing.assert_array_equal(arm.friction, [0.0, 0.4, 0.0, 0.0, 0.2, 0.0])
    full = arm._context([(k, k, 1.0) for k in range(30)], 30)
    Y = np.empty((3, 30))
    phi = arm.parameters_of()
    for q, dq, _dqr, ddqr in _states(arm, rng, 20):
        recursive.regressor_into(full, q, dq, dq, ddqr, Y)
        _close(Y, pin.computeJointTorqueRegressor(pm, data, q, dq, ddqr), "Y")
        M = np.array(pin.crba(pm, data, q))
        _close(arm.mass_matrix(q, phi), np.triu(M) + np.triu(M, 1).T, "M")
        _close(arm.coriolis_matrix(q, dq, phi), pin.computeCoriolisMatrix(pm, data, q, dq), "C")
        _close(arm.regressor(q, dq, dq, ddqr) @ phi, pin.rnea(pm, data, q, dq, ddqr), "Y1 phi")


@pytest.mark.parametrize("edit, message", [
    (lambda s: s.replace('type="fixed"', 'type="floating"'), "has type 'floating'"),
    (lambda s: s.replace('<parent link="arm"/>', '<parent link="cart"/>'), "is not a serial chain"),
    (lambda s: s.replace('<mass value="1.5"/>', '<mass value="heavy"/>'), "'heavy' is not a number"),
    (lambda s: s.replace('<child link="lift"/>', '<child link="nowhere"/>'), "'nowhere', which the URDF does not define"),
    (lambda s: s.replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0"/>'), "is not three numbers"),
])
def test_bad_urdfs_are_one_line_errors_naming_the_element(tmp_path, edit, message):
    path = tmp_path / "bad.urdf"
    path.write_text(edit(PRISMATIC_URDF))
    with pytest.raises(ScenarioError, match=message) as info:
        chain_model(path)
    assert "\n" not in str(info.value)


def test_a_branching_robot_needs_its_branches_locked():
    try:
        path = example_robot_path(PANDA_URDF)
    except ScenarioError as exc:
        pytest.skip(str(exc))
    with pytest.raises(ScenarioError, match="panda_finger_joint1.*panda_finger_joint2.*lock"):
        chain_model(path)
    with pytest.raises(ScenarioError, match="locked joint 'nope' is not a joint"):
        chain_model(path, locked={"nope": 0.0})


# a tool frame on the hand rotated about all three axes (and offset), and a payload whose inertia has three different
# principal moments and off-diagonal terms: a payload inertia transposed (R^T J R for R J R^T), rotated twice, or taken
# about the wrong point differs from Pinocchio's by O(1) here, where a z-rotation of a z-symmetric inertia hides it
TILTED_TOOL = ('<link name="tool_tilted"/><joint name="tool_tilted_joint" type="fixed"><parent link="panda_hand"/>'
               '<child link="tool_tilted"/><origin xyz="0.02 -0.03 0.11" rpy="0.5 -0.8 1.2"/></joint>')
ASYMMETRIC = ((4.0e-3, 0.6e-3, -0.4e-3), (0.6e-3, 3.2e-3, 0.3e-3), (-0.4e-3, 0.3e-3, 2.6e-3))  # m^2 per kg, positive definite,
# its principal moments (2.25, 3.20, 4.35e-3) satisfying the triangle inequality (a body has them: the URDF check refuses others)


def test_an_asymmetric_payload_on_a_tilted_tool_frame_matches_pinocchio(tmp_path):
    """The Panda's URDF (read from example-robot-data at test time, not copied) with one more fixed link on the hand,
    rotated by rpy (0.5, -0.8, 1.2); a payload of 1.7 kg there with its centre of mass off every axis and the inertia
    ASYMMETRIC. tvadapt's regressor and mass matrix against Pinocchio's rnea and crba with the payload's inertia added
    at that frame, at 40 states from a seeded generator (REL as above). Each of these in payload_parameters (applied,
    seen to fail here while the z-symmetric payload test above passed, reverted): J rotated by the frame before
    link_parameters rotates it again, J rotated by its transpose, x and y of J swapped."""
    try:
        src = example_robot_path(PANDA_URDF)
    except ScenarioError as exc:
        pytest.skip(str(exc))
    text = src.read_text()
    path = tmp_path / "panda_tilted_tool.urdf"
    path.write_text(text.replace("</robot>", TILTED_TOOL + "\n</robot>", 1))
    com = np.array([0.03, -0.02, 0.05])
    J = np.array(ASYMMETRIC)
    assert np.all(np.linalg.eigvalsh(J) > 0)
    mp = 1.7
    arm = chain_model(path, locked=PANDA_FINGERS, payload=Payload("tool_tilted", com=tuple(com), inertia_per_kg=ASYMMETRIC))
    phi = arm.parameters_of([mp])
    pm = pin.buildModelFromUrdf(str(path))
    pm = pin.buildReducedModel(pm, [pm.getJointId(j) for j in PANDA_FINGERS], pin.neutral(pm))
    pm.gravity.linear[:] = [0.0, 0.0, -9.81]
    frame = pm.frames[pm.getFrameId("tool_tilted")]
    R = frame.placement.rotation
    assert abs(R[2, 0]) > 0.1 and abs(R[2, 1]) > 0.1  # the frame is not a rotation about z alone
    pm.inertias[frame.parentJoint] = pm.inertias[frame.parentJoint] + frame.placement.act(pin.Inertia(mp, com, mp * J))
    data = pm.createData()
    rng = np.random.default_rng(11)
    for q, dq, _, ddqr in _states(arm, rng, 40):
        _close(arm.regressor(q, dq, dq, ddqr) @ phi, pin.rnea(pm, data, q, dq, ddqr), "tilted payload: Y1 phi = rnea")
        U = pin.crba(pm, data, q)  # its upper triangle
        _close(arm.mass_matrix(q, phi), np.triu(U) + np.triu(U, 1).T, "tilted payload: M = crba")
