"""`tvadapt robustness --margins`: the reported margins are re-run independently (the largest delay
survives, one more fails; the slew bisection's ends survive and fail, and its sense is monotone), the
lower-gain design is the stated re-tuning, bad arguments are one-line errors.

On the single link's hand-made gains (the file the built-in carried before its designs): the re-tuning below is
written out from them by hand."""

import io
import json
import math

import pytest

from conftest import hand_made_path
from tvadapt.experiments._margins import margins, scaled_gains
from tvadapt.experiments._robustness import envelope
from tvadapt.scenarios import scenario
from tvadapt.scenarios._io import with_settings
from tvadapt.simulation._loop import simulate

NAME = "paper-single-link"
SINGLE = hand_made_path(NAME)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("margins")
    r = margins(SINGLE, ["taylor-adaptive", "pd-ff"], max_delay=4, factors=(0.5,), out=out, log=io.StringIO())
    return out, r


def _run(controller, settings):
    """A run made from scratch (not through the search's memo): the scenario, its envelope, the settings."""
    sc = scenario(SINGLE)
    sc = with_settings(sc, envelope(sc))
    r = simulate(with_settings(sc, settings), controller, progress=False)
    import numpy as np
    finite = all(np.all(np.isfinite(a)) for a in (r.q, r.dq, r.tau, r.theta))
    return r.status == "ok" and bool(r.complete) and finite


def _design(controller, delay, lookahead, factor):
    s = {"loop.delay": delay}
    if lookahead:
        s["control.gains.lookahead"] = delay
    if factor != 1.0:  # written out by hand: omega_0 -> f omega_0 for the single link's gains
        assert controller == "taylor-adaptive"
        s.update({"control.gains.Kv": [720.0 * factor], "control.gains.Lambda": [20.0 * factor],
                  "control.gains.gamma.d1": [57600.0 * factor**2, 1.536e9 * factor**3]})
    return s


def test_largest_delay_survives_and_one_more_fails(report):
    _, r = report
    checked = 0
    for row in r["controllers"]:
        for d in row["delay"]:
            if row["controller"] != "taylor-adaptive" and d["factor"] != 1.0:
                continue
            m = d["largest_delay"]
            assert d["surviving_delays"][: m + 1] == list(range(m + 1))
            if m >= 0:
                assert _run(row["controller"], _design(row["controller"], m, d["lookahead"] and m > 0, d["factor"])), (row["controller"], d)
            if not d["beyond_search"]:
                assert d["first_failing_delay"] == m + 1
                assert not _run(row["controller"], _design(row["controller"], m + 1, d["lookahead"], d["factor"])), (row["controller"], d)
            checked += 1
    assert checked == 6


def test_the_single_link_finding(report):
    """What docs/reliability.md says: taylor-adaptive leaves the envelope at 2 samples of delay with its own design and with
    lookahead; the loop re-tuned for omega_0 / 2 holds it (3 samples), with or without lookahead."""
    _, r = report
    ta = next(row for row in r["controllers"] if row["controller"] == "taylor-adaptive")
    own, look, half, look_half = ta["delay"]
    assert (own["largest_delay"], look["largest_delay"], half["largest_delay"], look_half["largest_delay"]) == (1, 1, 3, 3)
    assert half["lookahead"] is False and look_half["lookahead"] is True and half["factor"] == look_half["factor"] == 0.5


def test_slew_bisection_ends_and_monotone_sense(report):
    _, r = report
    ta = next(row for row in r["controllers"] if row["controller"] == "taylor-adaptive")
    s = ta["slew"][0]
    lo, hi = s["largest_failing"], s["smallest_surviving"]
    assert lo < hi <= lo * 1.01  # 12 steps over a factor 1e4
    p99 = s["torque_rate_p99"][0]
    assert s["rate_limit"] == [pytest.approx(hi * p99)]
    for x, expect in ((hi, True), (lo, False), (4 * hi, True), (1.5 * hi, True), (lo / 1.5, False), (lo / 4, False)):
        assert _run("taylor-adaptive", {"loop.rate_limit": [x * p99]}) is expect, x
    # the fault matrix's level (0.8 x p99) is below the margin: it leaves the envelope, as docs/reliability.md reports
    assert lo > 0.8


def test_scaled_gains_are_the_stated_retuning():
    sc = scenario(SINGLE)
    s = scaled_gains(sc, "taylor-adaptive", 0.5)
    assert s["controllers.taylor-adaptive.Kv"] == [360.0] and s["controllers.taylor-adaptive.Lambda"] == [10.0]
    assert s["controllers.taylor-adaptive.gamma.d1"] == pytest.approx([57600.0 / 4, 1.536e9 / 8])
    assert not any(k.endswith((".gamma.I", ".gamma.fv1", ".gamma.fc1")) for k in s)  # parameter gains are not placed by omega_0
    # slotine-li-bias-rate: its own rate gain (1.536e6) scaled, not taylor-adaptive's G_l1
    assert scaled_gains(sc, "slotine-li-bias-rate", 0.5)["controllers.slotine-li-bias-rate.gamma.d1"] == pytest.approx([14400.0, 1.92e5])
    assert scaled_gains(sc, "pd-ff", 1.0) == {}
    # a scaled scenario is valid and the factory sees the new gains
    from tvadapt.controllers._build import effective_gains
    g = effective_gains(with_settings(sc, s), "taylor-adaptive")
    assert list(g.Kv) == [360.0] and list(g.gamma["d1"]) == pytest.approx([14400.0, 1.92e8])


def test_report_files(report):
    out, r = report
    md = (out / f"{NAME}-margins.md").read_text()
    stored = json.loads((out / f"{NAME}-margins.json").read_text())
    assert stored["scenario"] == NAME and stored["max_delay"] == 4 and stored["factors"] == [0.5]
    assert [row["controller"] for row in stored["controllers"]] == ["taylor-adaptive", "pd-ff"]
    assert "| taylor-adaptive | 1 (" in md and "| pd-ff |" in md and "| gains x0.5 | lookahead, gains x0.5 |" in md
    assert sorted(p.name for p in out.iterdir()) == [f"{NAME}-margins.json", f"{NAME}-margins.md"]


def test_tolerance_only_shrinks_the_margin(report):
    _, r = report
    t = margins(SINGLE, ["pd-ff"], max_delay=4, factors=(0.5,), tolerance=0.02, log=io.StringIO())
    loose = next(row for row in r["controllers"] if row["controller"] == "pd-ff")
    tight = t["controllers"][0]
    for a, b in zip(loose["delay"], tight["delay"], strict=True):
        assert b["largest_delay"] <= a["largest_delay"]
        if b["largest_delay"] >= 0:
            assert max(b["error_at_margin"]) <= 0.02
    for a, b in zip(loose["slew"], tight["slew"], strict=True):
        assert b["smallest_surviving"] is None or b["smallest_surviving"] >= a["smallest_surviving"] / 1.01
    # pd-ff x0.5 at the envelope's delay margin tracks worse than 0.02 rad: the tolerance bites there
    assert tight["delay"][2]["largest_delay"] < loose["delay"][2]["largest_delay"]


@pytest.mark.parametrize("args, message", [
    (["--margins", "x"], "tvadapt: error: --margins: must be an integer number of samples, got 'x'\n"),
    (["--margins", "-1"], "tvadapt: error: --margins: the largest delay to search must be an integer 0 <= MAX_DELAY <= 200 (samples), got -1\n"),
    (["--margins", "1e9"], "tvadapt: error: --margins: must be an integer number of samples, got '1e9'\n"),
    (["--margins", "2", "--gain-factors", "0.5,2"], "tvadapt: error: --gain-factors: each factor must satisfy 0 < f <= 1, got '2'\n"),
    (["--margins", "2", "--gain-factors", "half"],
     "tvadapt: error: --gain-factors: 'half' is not a number (a comma-separated list of factors 0 < f <= 1)\n"),
    (["--margins", "2", "--gain-factors", ","], "tvadapt: error: --gain-factors: needs at least one factor 0 < f <= 1, got ','\n"),
    (["--margins", "2", "--tolerance", "inf"], "tvadapt: error: --tolerance: must be a number of radians, 0 < tolerance < 1000, got inf\n"),
    (["--tolerance", "0.1"], "tvadapt: error: --gain-factors, --tolerance: only with --margins\n"),
    (["--margins", "2", "--controller", "slotine"], None),
])
def test_bad_margins_argument_is_one_line(args, message, capsys, tmp_path):
    from tvadapt._cli import main
    code = main(["robustness", SINGLE, "--out", str(tmp_path / "o"), *args])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and err.startswith("tvadapt: error: "), err
    if message:
        assert err == message
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_cli_writes_the_margins(capsys, tmp_path):
    from tvadapt._cli import main
    code = main(["robustness", SINGLE, "--margins", "2", "--controller", "pd-ff", "--gain-factors", "0.5",
                 "--set", "loop.duration=2", "--out", str(tmp_path)])
    assert code == 0
    stored = json.loads((tmp_path / f"{NAME}-margins.json").read_text())
    assert stored["duration"] == 2.0 and stored["max_delay"] == 2
    assert all(math.isfinite(x) for x in stored["controllers"][0]["slew"][0]["rate_limit"])
    assert "largest delay: own >= 2" in capsys.readouterr().err


def test_margins_refuse_a_name_leaving_out(tmp_path):
    """The margins' report files are named after the scenario: a name that leaves --out is refused before anything runs."""
    from tvadapt._errors import ScenarioError
    with pytest.raises(ScenarioError, match="name"):
        margins(SINGLE, ["pd-ff"], max_delay=1, settings=["name=../../x"], out=tmp_path / "o", log=io.StringIO())
    assert list(tmp_path.iterdir()) == []


class _Recording:
    """A stand-in for the search's runs: ``figures(settings)`` records each design asked for and survives by a rule of
    the test's own (a run with lookahead equal to its delay survives every delay; without, delays 0 and 1 only), so
    the margins it reports depend on which design is tried where."""

    def __init__(self, runner):
        self.runner, self.asked = runner, []

    def __call__(self, settings):
        self.asked.append(dict(settings))
        d = settings.get("loop.delay", 0)
        look = settings.get("control.gains.lookahead", 0)
        ok = (look == d) if look else d <= 1
        return {"status": "ok" if ok else "diverged", "complete": ok, "finite": ok, "peak_error_settled": [1e-3],
                "peak_error": [1e-3], "stopped_at": None if ok else 0.5}


@pytest.mark.parametrize("factor", [1.0, 0.5])
def test_the_lookahead_design_is_tried_at_every_delay_with_the_delay_as_its_lookahead(factor):
    """delay_margin(lookahead=True) asks, at each delay d = 0..max, for the design with lookahead d (the shared and the
    controller's own key, so that neither wins over the other) on top of the re-tuning for ``factor``, and lookahead 0
    at d = 0; delay_margin(lookahead=False) never sets a lookahead. A lookahead tried at another point (d - 1, from
    d = 2 on, at the largest delay only) changes what is asked and, under the stand-in's rule, the margin."""
    from tvadapt.experiments._margins import Runner, delay_margin
    runner = Runner(scenario(SINGLE), "taylor-adaptive")
    rec = _Recording(runner)
    runner.figures = rec
    retune = scaled_gains(runner.sc, "taylor-adaptive", factor)
    got = delay_margin(runner, 5, True, factor)
    want = [{"loop.delay": 0, **retune}] + [{"loop.delay": d, "control.gains.lookahead": d,
                                             "controllers.taylor-adaptive.lookahead": d, **retune} for d in range(1, 6)]
    assert rec.asked == want
    assert (got["largest_delay"], got["beyond_search"], got["lookahead"], got["factor"]) == (5, True, True, factor)
    rec.asked.clear()
    own = delay_margin(runner, 5, False, factor)
    assert rec.asked == [{"loop.delay": d, **retune} for d in range(6)]
    assert (own["largest_delay"], own["first_failing_delay"], own["surviving_delays"]) == (1, 2, [0, 1])


def test_the_report_lists_the_four_designs_in_the_documented_order(monkeypatch):
    """margins(): own, lookahead, then per factor f the re-tuned design without and with lookahead; under the stand-in's
    rule only the lookahead designs survive beyond delay 1, so a design listed under the wrong heading shows."""
    from tvadapt.experiments import _margins
    monkeypatch.setattr(_margins.Runner, "figures", lambda self, settings: {**_Recording(self)(settings), "torque_rate_p99": [1.0]})
    r = margins(SINGLE, ["taylor-adaptive"], max_delay=3, factors=(0.5,), log=io.StringIO())
    rows = r["controllers"][0]["delay"]
    assert [(d["lookahead"], d["factor"], d["largest_delay"]) for d in rows] == [(False, 1.0, 1), (True, 1.0, 3), (False, 0.5, 1),
                                                                               (True, 0.5, 3)]
