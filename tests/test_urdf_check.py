"""A URDF that cannot be a physical serial robot is refused by both loaders, in one line naming the element, the
value and the rule (tvadapt.models._urdf_check), before any model is built or Pinocchio reads the file.

Every bad file is example-robot-data's Panda (or UR5) with one change, written into tmp_path: the rest of the file
is a robot both loaders accept (``test_real_robots_pass``), so each refusal is caused by the one change.
"""

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from tvadapt._errors import ScenarioError
from tvadapt.models._urdf_chain import PANDA_FINGERS, PANDA_URDF, Payload, chain_model, example_robot_path
from tvadapt.models._urdf_check import MAX_BYTES, body_problem, checked_root

UR5 = "ur_description/urdf/ur5_robot.urdf"
XARM7 = "xarm_description/urdf/xarm7.urdf"


def _robot(rel):
    try:
        return example_robot_path(rel)
    except ScenarioError as exc:
        pytest.skip(str(exc))


def _write(tmp_path, root, name="bad.urdf"):
    path = tmp_path / name
    ET.ElementTree(root).write(path)
    return path


def _panda():
    return ET.parse(_robot(PANDA_URDF)).getroot()


def _link(root, name):
    return next(el for el in root.findall("link") if el.get("name") == name)


def _joint(root, name):
    return next(el for el in root.findall("joint") if el.get("name") == name)


def _mass(value):
    def f(root):
        _link(root, "panda_link3").find("inertial/mass").set("value", value)
    return f


def _inertia(**kw):
    def f(root):
        el = _link(root, "panda_link3").find("inertial/inertia")
        for k, v in kw.items():
            el.set(k, v)
    return f


def _attr(kind, name, path, key, value):
    def f(root):
        el = (_link if kind == "link" else _joint)(root, name)
        (el.find(path) if path else el).set(key, value)
    return f


def _duplicate(kind, name):
    def f(root):
        el = (_link if kind == "link" else _joint)(root, name)
        root.append(ET.fromstring(ET.tostring(el)))
    return f


def _loop(root):
    """A joint closing a loop: link 7 back to link 3 (link 3 then has two parents)."""
    root.append(ET.fromstring('<joint name="closing" type="revolute"><parent link="panda_link7"/><child link="panda_link3"/>'
                              '<axis xyz="0 0 1"/><limit effort="10" velocity="1" lower="-1" upper="1"/></joint>'))


def _cycle(root):
    """Two links joined to each other and to nothing else: a loop the root does not reach."""
    root.append(ET.fromstring('<link name="a"/>'))
    root.append(ET.fromstring('<link name="b"/>'))
    root.append(ET.fromstring('<joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>'))
    root.append(ET.fromstring('<joint name="ba" type="fixed"><parent link="b"/><child link="a"/></joint>'))


def _self_loop(root):
    root.append(ET.fromstring('<joint name="self" type="fixed"><parent link="panda_link5"/><child link="panda_link5"/></joint>'))


def _remove_joint(root):
    root.remove(_joint(root, "panda_joint4"))


# (id, mutation, what the one line must say)
BAD = [
    ("mass-negative", _mass("-2"), "link 'panda_link3' <inertial>: mass -2 kg: must be > 0"),
    ("mass-zero", _mass("0"), "mass 0 kg: must be > 0"),
    ("mass-nan", _mass("nan"), "every number must be finite, got nan"),
    ("mass-inf", _mass("inf"), "every number must be finite, got inf"),
    ("mass-huge", _mass("1e309"), "must be finite, got inf"),
    ("inertia-negative", _inertia(ixx="-0.1"), "must be positive definite"),
    ("inertia-zero", _inertia(ixx="0", iyy="0", izz="0", ixy="0", ixz="0", iyz="0"), "must be positive definite"),
    ("inertia-indefinite", _inertia(ixy="10"), "must be positive definite"),
    ("inertia-triangle", _inertia(ixx="0.01", iyy="0.01", izz="1", ixy="0", ixz="0", iyz="0"), "violate the triangle inequality"),
    ("inertia-nan", _inertia(iyy="nan"), "iyy='nan': every number must be finite"),
    ("inertial-origin-inf", _attr("link", "panda_link3", "inertial/origin", "xyz", "0 inf 0"), "must be finite, got inf"),
    ("inertial-rpy-nan", _attr("link", "panda_link3", "inertial/origin", "rpy", "nan 0 0"), "must be finite, got nan"),
    ("joint-origin-nan", _attr("joint", "panda_joint2", "origin", "xyz", "0 0 nan"), "joint 'panda_joint2' <origin> xyz"),
    ("joint-rpy-inf", _attr("joint", "panda_joint2", "origin", "rpy", "-inf 0 0"), "must be finite, got -inf"),
    ("axis-zero", _attr("joint", "panda_joint2", "axis", "xyz", "0 0 0"), "joint 'panda_joint2' <axis> xyz='0 0 0': must be nonzero"),
    ("axis-short", _attr("joint", "panda_joint2", "axis", "xyz", "0 1"), "xyz='0 1' is not three numbers (got 2)"),
    ("effort-zero", _attr("joint", "panda_joint4", "limit", "effort", "0"), "joint 'panda_joint4' <limit> effort=0: must be > 0"),
    ("effort-negative", _attr("joint", "panda_joint4", "limit", "effort", "-87"), "effort=-87: must be > 0"),
    ("velocity-zero", _attr("joint", "panda_joint4", "limit", "velocity", "0"), "velocity=0: must be > 0"),
    ("limit-nan", _attr("joint", "panda_joint4", "limit", "lower", "nan"), "lower='nan': every number must be finite"),
    ("lower-above-upper", _attr("joint", "panda_joint4", "limit", "lower", "1"),
     "joint 'panda_joint4' <limit> lower=1 > upper=-0.0698: lower must be <= upper"),
    ("damping-negative", _attr("joint", "panda_joint4", "dynamics", "damping", "-1"),
     "joint 'panda_joint4' <dynamics> damping=-1: must be >= 0"),
    ("friction-negative", _attr("joint", "panda_joint4", "dynamics", "friction", "-0.5"), "friction=-0.5: must be >= 0"),
    ("not-a-number", _mass("heavy"), "value='heavy' is not a number"),
    ("mass-1e300", _mass("1e300"), "value=1e+300: at most 1e+06 kg in size"),
    ("inertia-1e300", _inertia(izz="1e300"), "izz=1e+300: at most 1e+06 kg m^2 in size"),
    ("origin-1e300", _attr("joint", "panda_joint2", "origin", "xyz", "0 1e300 0"), "at most 1000 m in size"),
    ("duplicate-link", _duplicate("link", "panda_link3"), "link 'panda_link3' is defined twice"),
    ("duplicate-joint", _duplicate("joint", "panda_joint3"), "joint 'panda_joint3' is defined twice"),
    ("loop", _loop, "link 'panda_link3' is the child of joints 'panda_joint3' and 'closing'"),
    ("cycle", _cycle, "form a kinematic loop"),
    ("self-loop", _self_loop, "joins link 'panda_link5' to itself"),
    ("two-roots", _remove_joint, "must have one root link, has 2"),
]


def _bad_file(tmp_path, mutate):
    root = _panda()
    mutate(root)
    return _write(tmp_path, root)


def test_real_robots_pass():
    """The robots of example-robot-data tvadapt is tested on are physical: nothing to refuse (no false alarm)."""
    for rel in (PANDA_URDF, UR5, XARM7):
        assert checked_root(_robot(rel)).tag == "robot"


def test_shipped_assets_pass():
    from tvadapt.assets import asset_path
    assert checked_root(asset_path("filling-arm", "urdf")).tag == "robot"


@pytest.mark.parametrize("case", BAD, ids=[c[0] for c in BAD])
def test_chain_model_refuses(tmp_path, case):
    _, mutate, message = case
    path = _bad_file(tmp_path, mutate)
    with pytest.raises(ScenarioError) as err:
        chain_model(path, locked=PANDA_FINGERS)
    text = str(err.value)
    assert message in text and "\n" not in text and len(text) < 400, text


@pytest.mark.parametrize("case", BAD, ids=[c[0] for c in BAD])
def test_load_urdf_refuses_before_pinocchio(tmp_path, case):
    """The same refusals from the Pinocchio path, before Pinocchio reads the file (a loop made it die by signal 11)."""
    pytest.importorskip("pinocchio")
    from tvadapt.models._urdf import load
    _, mutate, message = case
    with pytest.raises(ScenarioError, match="urdf: ") as err:
        load(_bad_file(tmp_path, mutate))
    assert message in str(err.value)


def test_the_unchanged_panda_loads(tmp_path):
    """The writer of the mutated files changes nothing by itself: the Panda rewritten as is loads."""
    path = _write(tmp_path, _panda())
    assert chain_model(path, locked=PANDA_FINGERS).n == 7


def test_massless_frames_are_allowed():
    """A link whose mass and inertia are all zero is a frame (the Panda's panda_hand_tcp, UR5's ee_link)."""
    root = ET.parse(_robot(UR5)).getroot()
    assert _link(root, "ee_link").find("inertial/mass").get("value") == "0"
    assert chain_model(_robot(UR5)).n == 6


ENTITY_BOMB = """<?xml version="1.0"?>
<!DOCTYPE robot [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;"><!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;">
<!ENTITY d "&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;"><!ENTITY e "&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;"><!ENTITY f "&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;">]>
<robot name="&f;"><link name="l0"/></robot>
"""


def test_entity_bomb_and_external_entity_are_one_line(tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("not to be read")
    ext = f'<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY x SYSTEM "file://{secret}">]>\n<robot name="&x;"><link name="l"/></robot>\n'
    param = f'<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY % p SYSTEM "file://{secret}"> %p;]>\n<robot name="r"/>\n'
    for text, want in ((ENTITY_BOMB, "declares the XML entity 'a'"), (ext, "declares the XML entity 'x'"),
                       (param, "declares the XML entity 'p'")):
        path = tmp_path / "e.urdf"
        path.write_text(text)
        for load in (checked_root, lambda p: chain_model(p)):
            with pytest.raises(ScenarioError) as err:
                load(path)
            assert want in str(err.value) and "\n" not in str(err.value)


def test_not_xml_is_one_line(tmp_path):
    path = tmp_path / "x.urdf"
    path.write_text("<robot><link name='a'></robot>")
    with pytest.raises(ScenarioError, match=r"urdf: .*not well-formed XML: mismatched tag"):
        chain_model(path)
    path.write_text("<model/>")
    with pytest.raises(ScenarioError, match="the root element is <model>, not <robot>"):
        chain_model(path)


def test_twenty_thousand_orphan_links_give_a_readable_line(tmp_path):
    """The refusal of a file of 20,000 unjoined links was 560,058 characters long; now one short line."""
    root = _panda()
    for i in range(20_000):
        root.append(ET.fromstring(f'<link name="orphan{i}"/>'))
    with pytest.raises(ScenarioError) as err:
        chain_model(_write(tmp_path, root))
    text = str(err.value)
    assert len(text) < 300 and "\n" not in text, len(text)
    assert "links and" in text and "at most 10000" in text  # more elements than any robot has
    root = _panda()
    for i in range(3_000):
        root.append(ET.fromstring(f'<link name="orphan{i}"/>'))
    with pytest.raises(ScenarioError) as err:
        chain_model(_write(tmp_path, root))
    text = str(err.value)
    assert "has 3001: 'panda_link0', 'orphan0', 'orphan1', 'orphan2', 'orphan3' and 2996 more" in text and len(text) < 300


def test_a_long_chain_of_fixed_joints_needs_no_recursion(tmp_path):
    """3,000 fixed joints in a row (deeper than Python's recursion limit of 1000) after one moving joint."""
    parts = ['<robot name="long"><link name="base"/><link name="l0"><inertial><mass value="1"/>'
             '<inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>'
             '<joint name="j" type="revolute"><parent link="base"/><child link="l0"/><axis xyz="0 0 1"/>'
             '<limit effort="1" velocity="1" lower="-1" upper="1"/></joint>']
    for i in range(1, 3001):
        parts.append(f'<link name="l{i}"/><joint name="f{i}" type="fixed"><parent link="l{i - 1}"/><child link="l{i}"/>'
                     '<origin xyz="0 0 0.001"/></joint>')
    path = tmp_path / "long.urdf"
    path.write_text("".join(parts) + "</robot>")
    arm = chain_model(path)
    assert arm.n == 1 and len(arm.link_names) == 3001
    np.testing.assert_allclose(arm.link_position(np.zeros(1), "l3000"), [0.0, 0.0, 3.0], rtol=1e-12)  # 3000 x 1 mm


def test_devices_and_huge_files_are_not_read(tmp_path, monkeypatch):
    with pytest.raises(ScenarioError, match="not a regular file"):
        chain_model("/dev/zero")
    import tvadapt.models._urdf_check as check
    monkeypatch.setattr(check, "MAX_BYTES", 1000)
    with pytest.raises(ScenarioError, match="larger than 1000 bytes"):
        chain_model(_robot(PANDA_URDF))
    assert MAX_BYTES == 64 * 2**20


def test_body_problem_against_closed_forms():
    """A uniform box a x b x c has I = m/12 (b^2 + c^2, ...): physical for any sides; its moments satisfy the triangle
    inequality with equality only in the limit c -> 0 (a plate), I3 = I1 + I2."""
    m, a, b, c = 2.0, 0.3, 0.2, 0.1
    box = m / 12 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
    assert body_problem(m, box) is None
    plate = m / 12 * np.diag([b * b, a * a, a * a + b * b])
    assert body_problem(m, plate) is None  # equality: a plate is a (limiting) body
    rot = np.linalg.qr(np.random.default_rng(0).normal(size=(3, 3)))[0]
    assert body_problem(m, rot @ box @ rot.T) is None  # the check is on principal moments: any frame
    assert "triangle" in body_problem(m, plate + np.diag([0, 0, 1e-3]))
    assert "mass" in body_problem(-m, box)


def test_payload_inertia_and_com_are_checked():
    arm_path = _robot(PANDA_URDF)
    for payload, want in ((Payload("panda_hand_tcp", inertia_per_kg=(-1e-3, 1e-3, 1e-3)), "positive semidefinite"),
                          (Payload("panda_hand_tcp", inertia_per_kg=(1e-3, 1e-3, 1.0)), "triangle inequality"),
                          (Payload("panda_hand_tcp", com=(0.0, float("nan"), 0.0)), "payload.com: every entry must be finite"),
                          (Payload("panda_hand_tcp", inertia_per_kg=(float("inf"), 1, 1)), "every entry must be finite")):
        with pytest.raises(ScenarioError, match="payload") as err:
            chain_model(arm_path, locked=PANDA_FINGERS, payload=payload)
        assert want in str(err.value), str(err.value)


def test_a_scenario_payload_mass_below_zero_is_refused():
    """panda-pick-place's m_p(t) is a mass: shifted to go below 0 kg during the run, the scenario is refused naming the
    time (before the fix it ran: the mass matrix stayed positive definite, the Panda's links outweigh the payload)."""
    _robot(PANDA_URDF)
    from tvadapt.scenarios import scenario
    from tvadapt.scenarios._io import with_settings
    sc = scenario("panda-pick-place")
    with pytest.raises(ScenarioError, match=r"plant.physical.m_p: a mass, must be >= 0 kg along the run, is -") as err:
        with_settings(sc, {"plant.physical.m_p.offset": -1.0})
    assert "\n" not in str(err.value)


def test_an_axis_of_huge_entries_is_a_direction(tmp_path):
    """(0, 1e300, 0) overflowed when squared for its norm (a NaN axis); scaled first, it is the y axis."""
    arm = chain_model(_bad_file(tmp_path, _attr("joint", "panda_joint2", "axis", "xyz", "0 1e300 0")), locked=PANDA_FINGERS)
    np.testing.assert_array_equal(arm.chain.axis[1], [0.0, 1.0, 0.0])
