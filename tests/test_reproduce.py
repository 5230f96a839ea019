"""`tvadapt reproduce` writes the documented layout (a shortened run: layout, not numbers)."""

import importlib.util
import io
import json

import pytest

from tvadapt.controllers._registry import CONTROLLER_NAMES
from tvadapt.experiments._reproduce import have_robot_data, reproduce


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    d = tmp_path_factory.mktemp("repro")
    reproduce(d, workers=2, log=io.StringIO(), settings=["loop.duration=1.0", "loop.settle_time=0.5"])
    return d


def test_layout(out):
    for s in ("paper-single-link", "paper-two-link", "paper-two-link-ideal"):
        for c in CONTROLLER_NAMES:
            d = out / "runs" / f"{s}__{c}"
            m = json.loads((d / "metrics.json").read_text())
            assert {"peak_error", "rms_error", "peak_error_settled", "rms_error_settled", "settle_time", "peak_torque",
                    "rms_torque", "torque_variation_per_s", "peak_robust_term", "estimates_within_sets"} <= set(m)
            assert (d / "result.nc").stat().st_size > 0
    assert (out / "runs" / "paper-two-link-delay1__taylor-adaptive" / "metrics.json").exists()
    assert (out / "runs" / "paper-single-link-continuous__taylor-adaptive" / "metrics.json").exists()
    assert (out / "summary.md").exists()
    if importlib.util.find_spec("mujoco"):  # beyond the paper: the MuJoCo plant
        for name in ("paper-two-link-mujoco", "paper-two-link-ideal-mujoco"):
            assert (out / "runs" / f"{name}__taylor-adaptive" / "metrics.json").exists()
        for c in CONTROLLER_NAMES:
            assert (out / "runs" / f"filling-arm-mujoco__{c}" / "metrics.json").exists()
        assert "## Beyond the paper: the MuJoCo plant" in (out / "summary.md").read_text()
    for c in CONTROLLER_NAMES:  # beyond the paper
        assert (out / "runs" / f"filling-arm__{c}" / "metrics.json").exists()
    assert "## Beyond the paper: filling-arm" in (out / "summary.md").read_text()
    if have_robot_data():  # beyond the paper: the Panda from its URDF (tvadapt.experiments._pick_place)
        for c in CONTROLLER_NAMES:
            assert (out / "runs" / f"panda-pick-place__{c}" / "metrics.json").exists()
        assert "## Beyond the paper: panda-pick-place" in (out / "summary.md").read_text()
        if importlib.util.find_spec("mujoco"):  # and on MuJoCo from the same URDF
            for c in CONTROLLER_NAMES:
                assert (out / "runs" / f"panda-pick-place-mujoco__{c}" / "metrics.json").exists()
            assert "On the MuJoCo plant" in (out / "summary.md").read_text()
    assert not list(out.rglob("*.tmp"))


def test_claims_table(out):
    claims = json.loads((out / "claims.json").read_text())
    assert len(claims) >= 8
    for c in claims:
        assert {"claim", "paper", "measured", "verdict"} <= set(c)
        assert c["verdict"] in {"holds", "does-not-hold", "not-comparable"}
        if c["verdict"] == "not-comparable":
            assert c["reason"]
    assert "6000" in " ".join(c["claim"] for c in claims if c["verdict"] == "not-comparable")
    assert {c["notes_row"] for c in claims} - {None} == set(range(1, 9))  # every claim of the list is checked
    assert (out / "claims.md").read_text().count("\n|") >= len(claims) + 1


def test_figures(out):
    pytest.importorskip("matplotlib")
    names = {p.name for p in (out / "figures").glob("*.png")}
    for f in ("fig1", "fig2", "fig3", "fig4", "fig5", "fig7", "fig8", "fig9"):
        assert any(n.startswith(f) for n in names), f
    assert "compare_robust_adaptive.png" in names
    assert "filling_arm.png" in names
    assert ("panda_pick_place.png" in names) == have_robot_data()


def test_report_page(out, tmp_path):
    """reproduce ends with report.html: the claims styled, every figure embedded once, and it renders in Chromium."""
    pytest.importorskip("matplotlib")
    from chromium_check import inspect, require_chromium
    page = out / "report.html"
    html = page.read_text()
    claims = json.loads((out / "claims.json").read_text())
    assert html.count('<span class="verdict ') == len(claims)
    figures = sorted((out / "figures").glob("*.png"))
    assert html.count("<img ") == len(figures) and "<script" not in html
    require_chromium()
    found = inspect(page)
    assert len(found["images"]) == len(figures) and all(i["complete"] and i["width"] > 0 for i in found["images"])
    assert found["missing_targets"] == [] and found["fetched"] == []
    assert [e for e in found["log"] if e["level"] in ("SEVERE", "WARNING")] == [], found["log"]
