"""panda-pick-place: its rule-made file is what its stated rule writes, a URDF robot runs in the generic compiled kernel
with nothing compiled for it, and the end-effector figures are Pinocchio's forward kinematics. (The built-in file carries
`tvadapt design`'s designs made from the rule-made one: tests/test_examples.py, DESIGNED and CARRIED.)"""

import importlib.util
import tomllib
from pathlib import Path

import numpy as np
import pytest

import tvadapt
from conftest import shortened
from tvadapt._errors import ScenarioError

try:
    from tvadapt.models._urdf_chain import PANDA_URDF, example_robot_path
    example_robot_path(PANDA_URDF)
except ScenarioError as exc:  # pragma: no cover - without the urdf extra
    pytest.skip(str(exc), allow_module_level=True)

TOOL = Path(__file__).resolve().parents[1] / "tools" / "panda_pick_place.py"


def _tool():
    spec = importlib.util.spec_from_file_location("panda_pick_place_tool", TOOL)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_rule_made_scenario_is_what_the_rule_writes():
    """Every number of the rule-made file (scenarios/builtin/hand-made/panda-pick-place.toml: gains, sets, bounds,
    trajectory) equals what tools/panda_pick_place.py computes now: the gains are the rule's (gains_by_rule), not
    hand-tuned; a changed model or rule fails here. The designs the built-in file carries were made from it."""
    pytest.importorskip("tomli_w")
    from conftest import hand_made_path
    shipped = tomllib.loads(Path(hand_made_path("panda-pick-place")).read_text(encoding="utf-8"))
    assert _close(shipped, _tool().scenario_dict()) == []


def _close(a, b, path="", rtol=1e-12) -> list[str]:
    """The paths where two TOML trees differ: in structure, in a string or an integer, or in a float by more than
    ``rtol`` relative. The rule's gains go through LAPACK (the inverse of M at q_d(0)) and sums over 3000 states, whose
    last bits follow the BLAS build and the CPU (measured: up to 3.5e-14 relative between the machine that wrote the
    file and this one); a changed model or rule moves them by far more."""
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            return [f"{path}: keys {sorted(set(a) ^ set(b))}"]
        return [d for k in a for d in _close(a[k], b[k], f"{path}.{k}", rtol)]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: {len(a)} entries against {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True)) for d in _close(x, y, f"{path}[{i}]", rtol)]
    if isinstance(a, float) and isinstance(b, float):
        return [] if abs(a - b) <= rtol * max(abs(a), abs(b)) else [f"{path}: {a!r} against {b!r}"]
    return [] if (type(a), a) == (type(b), b) else [f"{path}: {a!r} against {b!r}"]


def test_the_torque_limits_are_the_urdfs():
    sc = tvadapt.scenario("panda-pick-place")
    assert list(sc.loop.torque_limit) == [87.0] * 4 + [12.0] * 3 == list(sc.plant.model.torque_limit)


def test_a_urdf_robot_runs_compiled_with_nothing_compiled_for_it():
    """The Panda's compiled run uses the generic kernel (one signature per entry point) and the recursion's C functions;
    another robot (the UR5) gets the same C functions with its own data: only its ctx differs."""
    from tvadapt.engine._build import engine_for, generic_kernel, numba_available
    if not numba_available():
        pytest.skip("numba not available")
    from tvadapt.models import get_model
    from tvadapt.models._urdf_chain import chain_model
    r = tvadapt.simulate(shortened("panda-pick-place", duration=0.02, settle=0.0), engine="compiled")
    assert r.status == "ok" and r.q.shape == (20, 7)
    ur5 = chain_model(example_robot_path("ur_description/urdf/ur5_robot.urdf"))
    E1 = engine_for(get_model("panda"), get_model("panda"), compiled=True)
    E2 = engine_for(ur5, ur5, compiled=True)

    def pair(h):
        return np.ctypeslib.as_array((np.ctypeslib.ctypes.c_int64 * 2).from_address(h))
    for name in ("mass_matrix", "coriolis_matrix", "gravity", "regressor", "inertia_regressor"):
        a, b = pair(getattr(E1.plant, name)), pair(getattr(E2.plant, name))
        assert a[0] == b[0], name  # the same C function
        assert a[1] == get_model("panda").context.ctypes.data and b[1] == ur5.context.ctypes.data, name
    K = generic_kernel(True)
    assert E1.kernel is K and E2.kernel is K and len(K.run_loop.signatures) == 1
    # and the UR5 runs closed-loop in it too
    Y = ur5.regressor(np.zeros(6), np.ones(6), np.ones(6), np.ones(6))
    assert Y.shape == (6, ur5.m) and np.all(np.isfinite(Y))


def test_the_end_effector_error_is_pinocchios_forward_kinematics():
    pin = pytest.importorskip("pinocchio")
    from tvadapt.experiments import _pick_place as pick_place
    from tvadapt.models._urdf_chain import PANDA_FINGERS
    sc = shortened("panda-pick-place", duration=0.03, settle=0.0)
    r = tvadapt.simulate(sc, "pd-ff")
    pm = pin.buildModelFromUrdf(str(example_robot_path(PANDA_URDF)))
    pm = pin.buildReducedModel(pm, [pm.getJointId(j) for j in PANDA_FINGERS], pin.neutral(pm))
    data = pm.createData()
    fid = pm.getFrameId(pick_place.TCP)

    def tcp(q):
        pin.framesForwardKinematics(pm, data, q)
        return data.oMf[fid].translation.copy()
    want = [1e3 * np.linalg.norm(tcp(r.q[k]) - tcp(r.qd[k])) for k in range(0, 30, 7)]
    np.testing.assert_allclose(pick_place.ee_error_mm(r)[::7], want, rtol=1e-9, atol=1e-12)
    assert pick_place.events(sc) == (3.0, 6.0)
    text = "\n".join(pick_place.section({(pick_place.SCENARIO, "pd-ff"): (r, r.metrics())}, ["pd-ff"]))
    assert "| pd-ff |" in text and "panda-pick-place" in text


def test_the_design_scores_the_tool_by_pinocchios_forward_kinematics():
    """`tvadapt design --tool LINK`: each design's score is the link's peak position error after settling, here against
    Pinocchio's frame placement of the same URDF (an independent forward kinematics); a link the chain does not move is
    a one-line error naming the allowed ones."""
    pin = pytest.importorskip("pinocchio")
    from tvadapt.experiments import _pick_place as pick_place
    from tvadapt.experiments.design import design
    from tvadapt.experiments.design._margin import evaluate, score
    from tvadapt.models._urdf_chain import PANDA_FINGERS
    from tvadapt.scenarios._schema import to_dict
    sc = shortened("panda-pick-place", duration=0.03, settle=0.01)
    ev = evaluate(to_dict(sc), "pd-ff", {}, margins=(), tool=pick_place.TCP)
    run = ev["run"]
    r = tvadapt.simulate(sc, "pd-ff")
    pm = pin.buildModelFromUrdf(str(example_robot_path(PANDA_URDF)))
    pm = pin.buildReducedModel(pm, [pm.getJointId(j) for j in PANDA_FINGERS], pin.neutral(pm))
    data, fid = pm.createData(), pm.getFrameId(pick_place.TCP)

    def tcp(q):
        pin.framesForwardKinematics(pm, data, q)
        return data.oMf[fid].translation.copy()
    e = np.array([np.linalg.norm(tcp(r.q[k]) - tcp(r.qd[k])) for k in range(len(r.t)) if r.t[k] >= 0.01])
    assert len(e) == 20 and e.max() > 0
    assert run["peak_tool_error_settled"] == pytest.approx(e.max(), rel=1e-9)
    assert run["rms_tool_error_settled"] == pytest.approx(np.sqrt(np.mean(e ** 2)), rel=1e-9)
    energy, ok, why = score(ev, list(sc.loop.torque_limit))
    assert ok, why
    assert energy == run["peak_tool_error_settled"]  # the tool's error in m, not the joints' in rad
    assert energy != max(run["peak_error_settled"])
    with pytest.raises(ScenarioError, match=r"--tool panda_hand_tc: not a link the chain moves; allowed: .*panda_hand_tcp"):
        design("panda-pick-place", tool="panda_hand_tc", budget=0)
