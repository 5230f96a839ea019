"""A URDF robot as a scenario key (issue 27, item 1): ``[plant] urdf`` (relative to the scenario file) with ``locked``,
``payload`` and ``gravity`` beside it, ``[control] design_urdf``; the commands on a scenario file alone; scenario_for
on a URDF robot; what excites a parameter that has no effect.

The robot is example-robot-data's UR5 (the 'urdf' extra, as in tests/test_urdf_chain.py); a copy of its URDF is made
in each test's temporary folder only (tvadapt ships none)."""

from __future__ import annotations

import io
import shutil
import subprocess
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest

import tvadapt
from tvadapt._cli import main
from tvadapt._errors import ScenarioError
from tvadapt.experiments._reproduce import have_robot_data

pytestmark = pytest.mark.skipif(not have_robot_data(), reason="example-robot-data (the 'urdf' extra) is not installed")

UR5 = "ur_description/urdf/ur5_robot.urdf"
PAYLOAD = '{ link = "tool0", com = [0.0, 0.0, 0.05], inertia_per_kg = [1e-3, 1e-3, 5e-4] }'
# a short version of docs/models.md's worked example (the same keys; 0.3 s instead of 3 s)
SCENARIO = """
name = "ur5-pick"

[plant]
urdf = "{urdf}"
payload = {payload}
physical = {{ m_p = {{ ramps = [{{ start = 0.1, duration = 0.1, change = 1.0 }}] }} }}
q0 = [0.0, -1.2, 1.2, 0.0, 1.2, 0.0]
dq0 = [0.753982, 0.471239, 0.659734, 1.256637, 1.413717, 1.884956]

[loop]
duration = 0.3
settle_time = 0.1
Ts = 0.002
substep = 0.0005
torque_limit = [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]

[[control.desired]]
amplitude = [0.4]
frequency = [0.3]
[[control.desired]]
offset = -1.2
amplitude = [0.3]
frequency = [0.25]
[[control.desired]]
offset = 1.2
amplitude = [0.3]
frequency = [0.35]
[[control.desired]]
amplitude = [0.5]
frequency = [0.4]
[[control.desired]]
offset = 1.2
amplitude = [0.5]
frequency = [0.45]
[[control.desired]]
amplitude = [0.6]
frequency = [0.5]
"""


def ur5_path() -> Path:
    from tvadapt.models._urdf_chain import example_robot_path
    return example_robot_path(UR5)


@pytest.fixture
def robot(tmp_path):
    """tmp/robot/ur5.urdf (a copy) and tmp/scenarios/ur5.toml naming it by a path relative to the scenario file."""
    (tmp_path / "robot").mkdir()
    (tmp_path / "scenarios").mkdir()
    shutil.copy(ur5_path(), tmp_path / "robot" / "ur5.urdf")
    f = tmp_path / "scenarios" / "ur5.toml"
    f.write_text(SCENARIO.format(urdf="../robot/ur5.urdf", payload=PAYLOAD))
    return f


def machine(path):
    """The scenario file at ``path`` without its controllers (what `tvadapt design` reads: plant, loop, motion)."""
    from tvadapt.experiments.design import machine as machine_part
    from tvadapt.experiments.design import read
    data, where = read(str(path))
    return machine_part(data, where)[0]


def _cli(argv, capsys):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        code = main(argv)
    return code, capsys.readouterr()


def test_design_run_and_export_from_the_scenario_file_alone(robot, tmp_path, capsys, monkeypatch):
    """The worked example's three commands, from another folder than the file's: the URDF is found relative to the
    scenario file, the designed file names it relative to itself, and the run and the export read it."""
    monkeypatch.chdir(tmp_path)
    code, out = _cli(["design", "scenarios/ur5.toml", "--budget", "0", "--out", "designed/ur5.toml"], capsys)
    assert code in (0, 1), out.err  # 1: the rule's design not accepted by the margin runs (budget 0); the file is written
    designed = tmp_path / "designed" / "ur5.toml"
    data = tomllib.loads(designed.read_text())
    assert data["plant"]["urdf"] == "../robot/ur5.urdf"  # relative to the designed file, so the two move together
    assert set(data["controllers"]) == set(tvadapt.CONTROLLER_NAMES)
    code, out = _cli(["run", "designed/ur5.toml", "--out", "runs"], capsys)
    assert code == 0, out.err
    assert "ur5-pick, taylor-adaptive" in out.out and "q6" in out.out
    assert (tmp_path / "runs" / "ur5-pick__taylor-adaptive" / "result.nc").is_file()
    code, out = _cli(["export", "designed/ur5.toml", "--out", "c"], capsys)
    assert code == 0, out.err
    header = (tmp_path / "c" / "ur5_pick_taylor_adaptive.h").read_text()
    assert "6 joint" in out.err and "ur5_pick_taylor_adaptive" in header
    cc = shutil.which("cc")
    if cc:  # the exported controller compiles as C99 with the robot's recursion in it
        p = subprocess.run([cc, "-std=c99", "-O0", "-c", "ur5_pick_taylor_adaptive.c", "-o", "x.o"], cwd=tmp_path / "c",
                           capture_output=True, text=True, timeout=300)
        assert p.returncode == 0, p.stderr


def test_sweep_and_robustness_take_the_urdf_scenario(robot, tmp_path, capsys):
    """sweep's worker processes build the robot from the scenario alone (nothing registered in the parent reaches them)."""
    designed = tmp_path / "d.toml"
    code, out = _cli(["design", str(robot), "--budget", "0", "--no-margins", "--out", str(designed)], capsys)
    assert code in (0, 1), out.err
    code, out = _cli(["sweep", str(designed), "--grid", "loop.delay=0,1", "--set", "loop.duration=0.05",
                      "--set", "loop.settle_time=0", "--workers", "2", "--no-figures", "--out", str(tmp_path / "sw")], capsys)
    assert code == 0, out.err
    rows = (tmp_path / "sw" / "runs.csv").read_text().splitlines()
    assert len(rows) == 3 and all(",ok," in r for r in rows[1:])
    code, out = _cli(["robustness", str(designed), "--controller", "pd-ff", "--set", "loop.duration=0.05",
                      "--set", "loop.settle_time=0", "--workers", "1", "--out", str(tmp_path / "rb")], capsys)
    assert code == 0, out.err
    assert (tmp_path / "rb" / "ur5-pick.json").is_file()


def test_the_plant_is_the_urdf_chain_with_the_keys_beside_it(robot, tmp_path):
    """The scenario's plant model against chain_model built directly from the same file and arguments."""
    from tvadapt.models._urdf_chain import Payload, chain_model
    sc = machine(robot)
    direct = chain_model(ur5_path(), payload=Payload("tool0", (0.0, 0.0, 0.05), (1e-3, 1e-3, 5e-4)))
    m = sc.plant.model
    assert m.parameter_names == direct.parameter_names and m.physical_names == ("m_p",)
    rng = np.random.default_rng(5)
    phi = direct.parameters_of([1.0])
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, 6)
        np.testing.assert_allclose(m.mass_matrix(q, phi), direct.mass_matrix(q, phi), rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(m.gravity(q, phi), direct.gravity(q, phi), rtol=1e-13, atol=1e-12)
    # gravity and locked joints, given in the file
    text = robot.read_text().replace("[plant]\n", "[plant]\ngravity = [0.0, 0.0, 0.0]\n")
    g0 = tmp_path / "scenarios" / "g0.toml"
    g0.write_text(text)
    sc0 = machine(g0)
    assert sc0.plant.model.name != m.name  # another configuration, another model
    np.testing.assert_array_equal(sc0.plant.model.gravity(rng.uniform(-1, 1, 6), phi), np.zeros(6))
    assert machine(robot).plant.model is m  # the same configuration: read once
    locked = tvadapt.models.chain_model(ur5_path(), locked={"wrist_3_joint": 0.3})
    assert locked.n == 5


def test_urdf_paths_are_relative_to_the_file_and_set_relative_to_the_folder(robot, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    sc = machine("scenarios/ur5.toml")
    assert sc.plant_spec.urdf == str((tmp_path / "robot" / "ur5.urdf").resolve())
    monkeypatch.chdir(tmp_path / "robot")
    from tvadapt.scenarios._robot import plant_model
    from tvadapt.scenarios._schema import Plant, from_dict, to_dict
    spec = from_dict(Plant, {**to_dict(sc.plant_spec), "urdf": "ur5.urdf"}, "plant")  # as --set gives it: from the folder
    assert plant_model(spec) is sc.plant.model


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace('urdf = "../robot/ur5.urdf"', 'urdf = "../robot/missing.urdf"'),
     r"ur5\.toml: plant\.urdf: cannot read '.*missing\.urdf': No such file or directory \(a path relative to the scenario file\)$"),
    (lambda t: t.replace("[plant]\n", '[plant]\nmodel = "two-link"\n'),
     r"ur5\.toml: plant\.model: leave it out when plant\.urdf is given"),
    (lambda t: t.replace('link = "tool0"', 'link = "gripper"'),
     r"ur5\.toml: plant\.payload\.link: 'gripper' is not a link the chain moves; its links are \['shoulder_link'"),
    (lambda t: t.replace("[plant]\n", '[plant]\nlocked = { elbow = 0.0 }\n'),
     r"ur5\.toml: plant\.urdf: locked joint 'elbow' is not a joint of 'ur5'"),
    (lambda t: t.replace("[plant]\n", "[plant]\ngravity = [9.81]\n"),
     r"ur5\.toml: plant\.gravity: needs 3 entries \(m/s\^2 in the root link's frame\), got 1$"),
    (lambda t: t.replace(f"payload = {PAYLOAD}\n", "").replace("physical = {", "#"),
     r"ur5\.toml: control\.gains\.Kv: needs 6 value\(s\).*tvadapt design"),
    (lambda t: t.replace("[loop]", '[control]\ndesign_urdf = "nowhere.urdf"\n\n[loop]'),
     r"ur5\.toml: control\.design_urdf: cannot read"),
])
def test_a_bad_urdf_key_is_a_one_line_error(robot, edit, message):
    robot.write_text(edit(robot.read_text()))
    with pytest.raises(ScenarioError, match=message) as e:
        tvadapt.scenario(robot)
    assert "\n" not in str(e.value)


def test_urdf_keys_without_a_urdf_are_refused():
    for key, value in (("locked", "{ j = 0.0 }"), ("payload", '{ link = "x" }'), ("gravity", "[0.0, 0.0, -1.0]")):
        with pytest.raises(ScenarioError, match=rf"^--set: plant\.{key}: only with plant\.urdf"):
            tvadapt.scenarios.with_settings(tvadapt.scenario("paper-single-link"), [f"plant.{key}={value}"])


def test_design_urdf_is_the_controllers_model(robot):
    """design_urdf naming the same file with the same keys is the same model as the plant's: the design computes its
    sizes from the plant's signals (the same-model path); the file round-trips through dumps."""
    text = robot.read_text().replace("[loop]", '[control]\ndesign_urdf = "../robot/ur5.urdf"\n\n[loop]')
    robot.write_text(text)
    from tvadapt.experiments.design import design
    rep = design(str(robot), "pd-ff", budget=0, margins=False, log=io.StringIO())
    sc = tvadapt.scenarios.loads(rep["text"], "designed", base=Path.cwd())  # no --out: paths relative to the current folder
    from tvadapt.scenarios._robot import design_model
    assert design_model(sc) is sc.plant.model
    assert tvadapt.scenarios.loads(tvadapt.scenarios.dumps(sc), "again") == sc


def test_scenario_for_a_urdf_robot(tmp_path):
    """The physical payload, the URDF's torque limits by default, a zero nominal's set from the plant's range."""
    shutil.copy(ur5_path(), tmp_path / "ur5.urdf")
    desired = [{"offset": o, "amplitude": [a], "frequency": [f]} for o, a, f in
               ((0.0, 0.4, 0.3), (-1.2, 0.3, 0.25), (1.2, 0.3, 0.35), (0.0, 0.5, 0.4), (1.2, 0.5, 0.45), (0.0, 0.6, 0.5))]
    sc = tvadapt.scenario_for(None, None, desired, urdf=str(tmp_path / "ur5.urdf"), w0=40.0, duration=0.3,
                              payload={"link": "tool0", "com": [0.0, 0.0, 0.05], "inertia_per_kg": [1e-3, 1e-3, 5e-4]},
                              physical={"m_p": {"offset": 0.2, "ramps": [{"start": 0.1, "duration": 0.1, "change": 0.8}]}})
    model = sc.plant.model
    assert sc.loop.torque_limit == tuple(model.torque_limit) == (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)
    g = sc.control.gains
    assert g.nominal["m_p"] == 0.0 and g.nominal["Izz1R"] == pytest.approx(float(model.parameters_of()[0]))
    # m_p runs over [0.2, 1.0]: sup |m_p - 0| = 1.0 (the ramp's end), the set 1.5 times that about the nominal 0
    assert g.sets["m_p"].centre == (0.0,) and g.sets["m_p"].half_width == pytest.approx((1.5,), rel=1e-12)
    r = tvadapt.simulate(sc)
    assert r.status == "ok" and r.complete
    with pytest.raises(ScenarioError, match="torque_limit"):
        tvadapt.scenario_for(None, None, desired, urdf=str(tmp_path / "ur5.urdf"), torque_limit=[1.0], duration=0.3)


def test_no_effect_says_what_would_excite_it():
    """A parameter that the motion leaves without effect: the error names the joints whose motion would excite it,
    checked against the regressor itself (each joint moving alone)."""
    from tvadapt.models._urdf_chain import chain_model
    from tvadapt.scenarios._for_model import gains_by_rule
    ur5 = chain_model(ur5_path())
    still = [{"offset": v} for v in (0.0, -1.2, 1.2, 0.0, 1.2, 0.0)]
    with pytest.raises(ScenarioError) as e:
        gains_by_rule(ur5, [tvadapt.scenarios._schema.Signal(offset=d["offset"]) for d in still],
                      dict(zip(ur5.parameter_names, ur5.parameters_of(), strict=True)), 40.0, 0.002, 0.2, 0.1)
    msg = str(e.value)
    assert msg.startswith("gains_by_rule: parameter Izz1R has no effect along the desired motion")
    # Izz1R (the base's inertia about the first axis) acts when joint 1 turns: the message names it
    assert "a motion of q1 (shoulder_pan_joint)" in msg
    q = np.array([0.0, -1.2, 1.2, 0.0, 1.2, 0.0])
    dd = np.zeros(6)
    dd[0] = 1.0
    assert abs(ur5.regressor(q, np.zeros(6), np.zeros(6), dd)[0, 0]) > 0  # the reference: q1's acceleration moves it
