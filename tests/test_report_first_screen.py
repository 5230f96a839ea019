"""A reproduce folder's report opens with what a reader looks at first: the figure, the verdicts, the pick.

The folder is made here as ``tvadapt reproduce`` lays it out (claims.json, figures/, runs/*/metrics.json and the
summary.md that ``experiments._reproduce.summary`` writes), with invented numbers: what is tested is the page's
order, not the paper's figures (tests/test_reproduce.py renders a real one). The browser test loads it in headless
Chromium at a 1280x800 viewport and measures where things are: the first figure and the lead's two lines lie within
the first screen, above every table, so a page that went back to its tables first fails.
"""

from __future__ import annotations

import io
import json
import shutil
import tempfile
from pathlib import Path

import pytest

import tvadapt
from tvadapt.output.report._folders import PAPER, recommendation

CONTROLLERS = ("taylor-adaptive", "robust", "slotine-li", "slotine-li-bias", "pd-ff", "slotine-li-bias-rate")
SCENARIOS = ("paper-single-link", "paper-two-link", "paper-two-link-ideal")
VIEWPORT = (1280, 800)


def metrics(peak: float, variation: float, status: str = "ok") -> dict:
    """A run's metrics.json with two controlled joints (the first one's figures are read)."""
    return {"peak_error": [2 * peak, 1.0], "peak_error_settled": [peak, 1.0], "rms_error_settled": [peak / 3, 1.0],
            "peak_torque": [150.0, 4.0], "torque_variation_per_s": [variation, 1.0], "peak_robust_term": [1.0, 1.0],
            "estimates_within_sets": True, "status": status}


def write_runs(runs: Path, table: dict) -> None:
    for (s, c), m in table.items():
        (runs / f"{s}__{c}").mkdir(parents=True)
        (runs / f"{s}__{c}" / "metrics.json").write_text(json.dumps(m))


def png(path: Path, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(16.25, 5.72), dpi=100)  # the size of reproduce's controllers_*.png
    ax.bar(range(6), [1, 9, 25, 1.5, 11, 1])
    ax.set_title(title)
    fig.savefig(path)
    plt.close(fig)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    pytest.importorskip("matplotlib")
    from tvadapt.experiments._reproduce import summary
    root = tmp_path_factory.mktemp("repro")
    peaks = dict(zip(CONTROLLERS, (1.12e-4, 9.6e-4, 2.7e-3, 1.6e-4, 1.2e-3, 1.09e-4), strict=True))
    table = {(s, c): metrics(peaks[c] * (k + 1), 6000.0 + 1000 * i) for k, s in enumerate(SCENARIOS) for i, c in enumerate(CONTROLLERS)}
    write_runs(root / "runs", table)
    claims = [{"claim": f"claim {i}: " + "the law keeps the estimates in their sets and the error small " * 3, "notes_row": i,
               "where": "5.1", "paper": "a bound " * 8, "measured": "a measured value " * 12,
               "verdict": v, "reason": "why " * 20}
              for i, v in enumerate(["holds"] * 8 + ["does-not-hold"] + ["not-comparable"] * 2)]
    (root / "claims.json").write_text(json.dumps(claims))
    (root / "figures").mkdir()
    names = ["fig1_robust_states.png", "fig4_adaptive_states.png", "compare_robust_adaptive.png", "controllers_paper-single-link.png",
             "controllers_paper-two-link.png", "compare_paper-two-link.png"]
    for n in names:
        png(root / "figures" / n, n)
    runs = {k: (None, m) for k, m in table.items()}
    (root / "summary.md").write_text(summary(runs, dict.fromkeys(runs, 0.1), claims, names, 46.0))
    return root


def test_title_lead_and_one_figures_heading(folder):
    """The title names what was reproduced; the lead (verdicts, the pick, the two-link comparison) comes before the
    contents; the figures have one heading, and the run tables come after them."""
    from tvadapt.output.report import build
    html, page = build(folder)
    assert f"<title>Reproduction of \u201c{PAPER}\u201d</title>" in html
    assert folder.name not in html.split("</h1>")[0]
    lead, rest = html.split('<section class="lead">')[1].split("</section>", 1)
    assert "8 of 11 hold" in lead and "1 does not" in lead and "2 cannot be compared" in lead
    assert "Which controller to pick" in lead and "controllers_paper-two-link.png" in lead
    assert page.figures[0].name == "controllers_paper-two-link.png"
    assert rest.index('<nav class="toc">') < rest.index("<table")
    headings = [h.split(">", 1)[1] for h in html.split("<h")[1:] if h[0] in "123456"]
    assert sum(h.startswith("Figures<") for h in headings) == 1, headings
    order = [next(i for i, h in enumerate(headings) if h.startswith(t)) for t in
             ("The paper&#x27;s claims", "Figures<", "tvadapt reproduce", "The runs and what made them")]
    assert order == sorted(order), headings
    assert html.count("controllers_paper-two-link.png</code>") == 1  # the lead's figure is not shown again


def test_recommendation_from_the_runs(tmp_path):
    """Within 2x of the smallest peak error after settling, the smoothest torque; a run that did not finish ok is left out."""
    write_runs(tmp_path, {("paper-two-link", "a"): metrics(1e-4, 7000.0), ("paper-two-link", "b"): metrics(1.5e-4, 6000.0),
                          ("paper-two-link", "c"): metrics(3e-4, 1000.0), ("paper-two-link", "d"): metrics(1e-3, 5000.0),
                          ("paper-two-link", "e"): metrics(1e-6, 10.0, status="diverged"),
                          ("paper-single-link", "f"): metrics(1e-9, 1.0)})
    text = recommendation(tmp_path)
    assert "<code>paper-two-link</code>" in text and "<code>f</code>" not in text and "<code>e</code>" not in text
    near = text.split("beside it): ")[1].split(";")[0]
    assert near == "<code>a</code> 1.00e-04 rad, 7e+03 N m/s, <code>b</code> 1.50e-04 rad, 6e+03 N m/s"
    assert "<code>b</code> has the smoothest torque" in text
    assert "The others track 3&ndash;10&times; worse: <code>c</code>, <code>d</code>." in text
    assert recommendation(tmp_path / "none") == ""


# where the page's parts are on the first screen (CSS pixels from the top of the page, the page not scrolled)
MEASURE = """
const box = e => { const r = e.getBoundingClientRect(); return {top: r.top + window.scrollY, bottom: r.bottom + window.scrollY}; };
const img = document.images[0];
return {viewport: [window.innerWidth, window.innerHeight], img: img ? box(img) : null, img_loaded: img ? img.complete && img.naturalWidth > 0 : false,
        lead: [...document.querySelectorAll('section.lead p')].map(box),
        table: document.querySelector('table') ? box(document.querySelector('table')) : null,
        h1: document.querySelector('h1').innerText,
        lead_links: [...document.querySelectorAll('section.lead a')].map(a => document.getElementById(a.getAttribute('href').slice(1)) !== null)};
"""


def test_first_screen_in_chromium(folder, tmp_path):
    from chromium_check import FLAGS, require_chromium
    chromium, driver_path = require_chromium()
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.support.ui import WebDriverWait
    page = tvadapt.report(folder, out=tmp_path / "report.html", log=io.StringIO())
    opts = webdriver.ChromeOptions()
    opts.binary_location = chromium
    for f in FLAGS:
        if not f.startswith("--window-size"):
            opts.add_argument(f)
    profile = tempfile.mkdtemp(prefix="tvadapt-chromium-")
    opts.add_argument(f"--user-data-dir={profile}")
    driver = webdriver.Chrome(service=Service(driver_path), options=opts)
    try:
        driver.set_page_load_timeout(60)
        driver.set_window_size(*VIEWPORT)
        inner = driver.execute_script("return [window.innerWidth, window.innerHeight]")
        # the window's frame, if any, is not part of the viewport: grow the window until the viewport is 1280x800
        driver.set_window_size(2 * VIEWPORT[0] - inner[0], 2 * VIEWPORT[1] - inner[1])
        driver.get(page.resolve().as_uri())
        WebDriverWait(driver, 60, poll_frequency=0.1).until(lambda d: d.execute_script("return document.readyState") == "complete")
        found = driver.execute_script(MEASURE)
        driver.save_screenshot(str(tmp_path / "first-screen.png"))  # what a reader sees first (kept with the test's files)
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)
    assert found["viewport"] == list(VIEWPORT), found
    assert found["h1"] == f"Reproduction of \u201c{PAPER}\u201d"
    assert found["img_loaded"], found
    height = VIEWPORT[1]
    # the first figure starts on the first screen, above the first table, and the verdicts and the pick are read there whole
    assert found["img"]["top"] < height, found
    assert found["table"] is None or found["img"]["bottom"] < found["table"]["top"], found
    assert len(found["lead"]) == 2 and all(p["bottom"] < height for p in found["lead"]), found
    assert found["lead_links"] == [True], found  # "the table" goes to the claims' heading
