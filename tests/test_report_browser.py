"""The report page in a real headless Chromium: every figure rendered, the contents' links resolve, no error, no fetch.

The folder is real and small (two tiny sweeps, a tiny two-controller tune and a one-run study, of
100-sample runs, made here, a few seconds) plus a hand-written summary.md that references one of the figures and holds hostile text.
Without Chromium this skips with the reason (tools/ensure-chromium installs it); under CI it fails.
"""

import io
import json

import pytest

import tvadapt
from chromium_check import inspect, require_chromium

SHORT = {"loop.duration": 0.2, "loop.settle_time": 0.1}  # 100 samples at Ts = 2 ms: each run costs ~0.1 s

HOSTILE = "<script>window.pwned = 1</script><img src=x onerror=\"window.pwned = 2\">"


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    require_chromium()  # before making the folder: a skip costs nothing
    pytest.importorskip("matplotlib")
    root = tmp_path_factory.mktemp("reported")
    tvadapt.sweep("paper-two-link", grid={"control.gains.Kv": [[600.0], [1160.0]], "control.gains.Lambda": [20.0, 50.0]},
                  settings=SHORT, out=root / "kv_lambda", workers=1, log=io.StringIO())
    tvadapt.sweep("paper-single-link", grid={"control.gains.interval": [0.002, 0.004]}, controllers=["taylor-adaptive", "slotine-li-bias"],
                  settings=SHORT, out=root / "interval", workers=1, log=io.StringIO())
    from tvadapt.experiments.tuning import tune  # a real compare folder: two controllers tuned with the same (tiny) budget
    tune("paper-single-link", "taylor-adaptive,slotine-li-bias", budget=10, population=5, out=root / "tuned",
         settings=[f"{k}={v}" for k, v in SHORT.items()], log=io.StringIO())
    from tvadapt.experiments.study import Axes, study  # a real study: one sub-study of one run, its maps
    man = study(root / "study", only="single-link", workers=1, settings=SHORT, log=io.StringIO(),
                axes=Axes(T_samples=(1,), orders=(2,), dist_orders=(1,), rules=("recentre",)))
    (root / "maps.json").write_text(json.dumps(man["maps"]))
    (root / "summary.md").write_text(
        "# Two sweeps\n\nThe scenario `" + HOSTILE + "` and " + HOSTILE + " are shown as text.\n\n"
        "- the first sweep: **Kv** against *Lambda*\n- the second: the interval\n\n"
        "![the interval sweep](interval/figures/vs_control.gains.interval.png)\n", encoding="utf-8")
    return root


def test_every_figure_renders_in_chromium(folder, tmp_path):
    require_chromium()
    pngs = sorted(folder.rglob("*.png"))
    # sweeps: 3 (two keys: two against one key, one map) + 1 (one key); tune: the comparison + a convergence per controller
    maps = json.loads((folder / "maps.json").read_text())
    assert maps and len(pngs) == 4 + 1 + 2 + len(maps), pngs
    page = tvadapt.report(folder, log=io.StringIO())
    assert page == folder / "report.html"
    found = inspect(page, screenshot=tmp_path / "report.png")
    assert found["ready"] == "complete"
    # every <img> decoded, one per figure of the folder (the one the summary references is not shown twice)
    assert len(found["images"]) == len(pngs), found["images"]
    for img in found["images"]:
        assert img["complete"] and img["width"] > 0 and img["height"] > 0, img
        assert img["src"].startswith("data:image/png;base64"), img
    # the table of contents: links to every section, each target present
    assert len(found["toc"]) >= 8, found["toc"]
    assert found["missing_targets"] == []
    # the other in-page links (the tune comparison's links to each controller's folder, made into links to its section)
    assert found["links"] >= 2 and found["missing_link_targets"] == []
    # no error or warning in the console, nothing fetched, no script on the page, the hostile text inert and shown
    assert [e for e in found["log"] if e["level"] in ("SEVERE", "WARNING")] == [], found["log"]
    assert found["fetched"] == []
    assert found["scripts"] == 0 and found["pwned"] is None
    assert found["text"].count("<script>window.pwned = 1</script>") == 2
    for section in ("Sweep: kv_lambda", "Sweep: interval", "Tuning: tuned", "Tuning: tuned/taylor-adaptive", "Tuning: tuned/slotine-li-bias",
                    "Study: study", "Sweep: study/single-link__recentre"):
        assert section in found["text"], section


def test_ci_without_chromium_fails(monkeypatch):
    """Under CI a missing browser is a failure, elsewhere a skip with the reason."""
    import chromium_check as browser
    monkeypatch.setattr(browser, "_executables", lambda: (None, None))
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="CI is set"):
        browser.require_chromium()
    monkeypatch.delenv("CI")
    with pytest.raises(pytest.skip.Exception, match="Chromium is not installed"):
        browser.require_chromium()
