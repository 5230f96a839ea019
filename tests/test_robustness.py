"""`tvadapt robustness`: the fault matrix runs, is reported in JSON and markdown, and lists what it skipped."""

import json

import pytest

from tvadapt.experiments._robustness import FAULTS, available, fault_settings, robustness
from tvadapt.scenarios import scenario
from tvadapt.scenarios._io import with_settings


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("rob")
    import io
    r = robustness("paper-single-link", ["taylor-adaptive", "pd-ff"], out, workers=2,
                   settings=["loop.duration=0.2", "loop.settle_time=0.1"], log=io.StringIO())
    return out, r


def test_report_files_and_contents(report):
    out, r = report
    stored = json.loads((out / "paper-single-link.json").read_text())
    assert stored["scenario"] == "paper-single-link" and stored["duration"] == 0.2
    ran = {f["name"] for f in stored["faults"]}
    assert ran == {f.name for f in FAULTS if available(f)}
    assert {f["name"] for f in stored["skipped_faults"]} == {f.name for f in FAULTS if not available(f)}
    assert len(stored["runs"]) == 2 * len(ran)
    for run in stored["runs"]:
        assert {"peak_error_settled", "rms_error_settled", "estimates_within_sets", "finite", "status"} <= set(run)
    md = (out / "paper-single-link.md").read_text()
    assert md.count("\n| ") == len(stored["runs"]) + 1
    assert not list(out.glob(".*.tmp"))


def test_fault_levels_are_applied(report):
    out, r = report
    runs = {(x["fault"], x["controller"]): x for x in r["runs"]}
    ref = runs[("none", "pd-ff")]
    sat = runs[("saturation", "pd-ff")]
    assert sat["settings"]["loop.torque_limit"][0] == pytest.approx(0.8 * ref["peak_torque"][0])
    assert runs[("rate-limit", "pd-ff")]["settings"]["loop.rate_limit"][0] == pytest.approx(0.8 * ref["torque_rate_p99"][0])
    assert sat["peak_torque"][0] <= 0.8 * ref["peak_torque"][0] * (1 + 1e-12)  # the limit holds
    assert runs[("delay-1", "pd-ff")]["settings"] == {"loop.delay": 1}


def test_every_available_fault_makes_a_valid_scenario():
    sc = scenario("paper-two-link")
    ref = {"peak_torque": [100.0, 4.0], "peak_torque_rate": [1e4, 1e3], "torque_rate_p99": [5e3, 5e2]}
    for f in FAULTS:
        if available(f):
            with_settings(sc, {tuple(k.split(".")): v for k, v in fault_settings(f, sc, ref).items()})


def test_actuator_faults_leave_open_loop_joints_alone():
    """paper-two-link closes joint 1 only: joint 2's constant torque keeps the scenario's limit and no slew limit."""
    sc = scenario("paper-two-link")
    ref = {"peak_torque": [100.0, 4.0], "peak_torque_rate": [1e4, 0.0], "torque_rate_p99": [5e3, 0.0]}
    by = {f.name: f for f in FAULTS}
    sat = fault_settings(by["saturation"], sc, ref)["loop.torque_limit"]
    assert sat[0] == pytest.approx(80.0) and sat[1] == (list(sc.loop.torque_limit) or [1e300, 1e300])[1]
    rate = fault_settings(by["rate-limit"], sc, ref)["loop.rate_limit"]
    assert rate[0] == pytest.approx(4e3) and rate[1] == 1e300
