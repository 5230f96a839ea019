"""The margin search (experiments/_margins.py) against a stand-in whose margins are known by construction.

The runs are replaced by a rule of the test's own: a delay survives when it is in a given set, a rate limit when it is
at least ``x*`` times the p99 rate. So the delay margin is the longest prefix 0..d of that set (worked out here by
hand), and the slew bisection's ends are bracketing ``x*`` with the ratio the module docstring states: 12 halvings of
log(1e4), ``1e4 ** (1 / 4096)`` = 1.00225. The markdown and the settings are written out by hand from the docstring.
No simulation runs.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from tvadapt._errors import ScenarioError
from tvadapt.experiments import _margins
from tvadapt.experiments._margins import (
    Runner,
    check_max_delay,
    check_tolerance,
    delay_margin,
    parse_factors,
    slew_margin,
    survives,
    to_markdown,
)


def _fig(ok=True, err=(1e-3,), stopped=None, p99=(4.0,)):
    return {"status": "ok" if ok else "diverged", "complete": ok, "finite": ok, "peak_error_settled": list(err) if err else err,
            "peak_error": [9.0], "stopped_at": stopped, "torque_rate_p99": list(p99)}


class _Stand:
    """A Runner without runs: ``figures(settings)`` by the rule given, recording what is asked."""

    def __init__(self, rule, tolerance=None, controlled=(0,), n=1):
        self.rule, self.tolerance, self.asked = rule, tolerance, []
        self.controller = "c"
        self.sc = SimpleNamespace(control=SimpleNamespace(joints=list(controlled)), plant=SimpleNamespace(n=n))

    def figures(self, settings):
        self.asked.append(dict(settings))
        return self.rule(settings)

    delay_settings = Runner.delay_settings
    slew_settings = Runner.slew_settings


@pytest.fixture(autouse=True)
def _no_retuning(monkeypatch):
    monkeypatch.setattr(_margins, "scaled_gains", lambda sc, c, f: {} if f == 1.0 else {"controllers.c.Kv": [f]})


@pytest.mark.parametrize("alive, margin, first", [
    ({0, 1, 2, 3, 4, 5}, 5, None),
    ({0, 1, 3, 4, 5}, 1, 2),  # a hole at 2: the margin stops there though 3..5 survive
    ({1, 2, 3}, -1, 0),  # delay 0 fails: no margin
    ({0}, 0, 1),
    ({0, 1, 2, 3, 4}, 4, 5),  # the last delay searched fails
])
def test_the_delay_margin_is_the_longest_surviving_prefix(alive, margin, first):
    def rule(s):
        d = s["loop.delay"]
        return _fig(d in alive, err=(1e-3 * (d + 1),), stopped=0.1 * d if d not in alive else None)

    r = _Stand(rule)
    got = delay_margin(r, 5, False, 1.0)
    assert got["largest_delay"] == margin
    assert got["beyond_search"] is (margin == 5)
    assert got["first_failing_delay"] == first
    assert got["fails_at"] == (None if first is None else pytest.approx(0.1 * first))
    assert got["surviving_delays"] == sorted(alive)
    assert got["error_at_margin"] == (None if margin < 0 else [pytest.approx(1e-3 * (margin + 1))])
    assert [s["loop.delay"] for s in r.asked] == [0, 1, 2, 3, 4, 5]  # every delay run, holes or not
    assert (got["lookahead"], got["factor"]) == (False, 1.0)


def test_a_tolerance_makes_a_run_with_a_larger_error_fail():
    r = _Stand(lambda s: _fig(True, err=(1e-3 * (s["loop.delay"] + 1), 0.0)), tolerance=3e-3)
    got = delay_margin(r, 5, False, 1.0)
    assert (got["largest_delay"], got["first_failing_delay"]) == (2, 3)  # 3e-3 <= 3e-3 survives, 4e-3 does not


def test_survives():
    assert survives(_fig()) and not survives(_fig(False))
    for k in ("complete", "finite"):
        assert not survives({**_fig(), k: False})
    assert not survives({**_fig(), "status": "invalid"})
    assert survives(_fig(err=(1e-3, 2e-3)), 2e-3) and not survives(_fig(err=(1e-3, 2.1e-3)), 2e-3)
    assert not survives(_fig(err=(1e-3, math.nan)), 1.0)  # a non-finite error does not pass a tolerance
    assert not survives(_fig(err=(1e-3, None)), 1.0)
    assert survives(_fig(err=(1e-3, math.nan)))  # without a tolerance the error is not read
    # no settled error: the peak error (9 rad here) is what the tolerance reads
    assert not survives(_fig(err=None), 1.0) and survives(_fig(err=None), 9.0)
    assert survives(_fig(err=[]), 9.0)  # an empty settled error falls back to the peak error too
    assert not survives({**_fig(err=[]), "peak_error": []}, 9.0)  # no error at all does not pass a tolerance


@pytest.mark.parametrize("x_star", [0.0123, 0.8, 3.3])
def test_the_slew_bisection_brackets_the_threshold(x_star):
    """Survives iff rate limit >= x* p99 (the p99 is 4 N m/s): the bisection ends with largest_failing < x* <=
    smallest_surviving and their ratio (1e4)^(1/2^12) (log bisection of [1e-3, 10], 12 steps)."""
    p99 = 4.0

    def rule(s):
        lim = s.get("loop.rate_limit")
        return _fig(True, p99=(p99,)) if lim is None else _fig(lim[0] >= x_star * p99 * (1 - 1e-12))

    r = _Stand(rule)
    got = slew_margin(r, 1.0)
    lo, hi = got["largest_failing"], got["smallest_surviving"]
    assert lo < x_star <= hi * (1 + 1e-12)
    assert hi / lo == pytest.approx(1e4 ** (1 / 4096), rel=1e-9)
    assert got["rate_limit"] == [pytest.approx(hi * p99, rel=1e-12)]
    assert got["search"] == [1e-3, 10.0] and got["reference_survives"] is True and got["torque_rate_p99"] == [p99]
    assert got["note"] == "" and got["error_at_margin"] == [1e-3]
    assert len(r.asked) == 1 + 2 + 12 + 1  # the reference, both ends, 12 steps, the margin's run


def test_the_slew_search_ends():
    def always(ok):
        return lambda s: _fig(ok) if "loop.rate_limit" in s else _fig(True)

    got = slew_margin(_Stand(always(True)), 1.0)
    assert (got["smallest_surviving"], got["largest_failing"], got["note"]) == (1e-3, None, "survives down to 0.001 x the p99 rate")
    got = slew_margin(_Stand(always(False)), 1.0)
    assert (got["smallest_surviving"], got["largest_failing"], got["note"]) == (None, 10.0, "fails even at 10 x the p99 rate")
    got = slew_margin(_Stand(lambda s: _fig(False)), 1.0)
    assert got["reference_survives"] is False and got["smallest_surviving"] is None and got["largest_failing"] is None
    assert got["note"] == "the fault-free run does not survive"
    r = _Stand(lambda s: _fig(True, err=(2.0,)), tolerance=1.0)  # the reference is held to the tolerance too
    assert slew_margin(r, 1.0)["reference_survives"] is False


def test_the_slew_settings_limit_the_controlled_joints_only():
    r = _Stand(lambda s: _fig(), controlled=(0, 2), n=3)
    s = r.slew_settings(0.5, {"torque_rate_p99": [4.0, 6.0, 8.0]}, 1.0)
    assert s == {"loop.rate_limit": [2.0, 1e300, 4.0]}
    s = r.slew_settings(0.5, {"torque_rate_p99": [0.0, 6.0, 1e-9]}, 0.25)
    assert s == {"loop.rate_limit": [1e-6, 1e300, 1e-6], "controllers.c.Kv": [0.25]}  # at least 1e-6 N m/s


def test_the_delay_settings():
    r = _Stand(lambda s: _fig())
    assert r.delay_settings(3, False, 1.0) == {"loop.delay": 3}
    assert r.delay_settings(3, True, 0.5) == {"loop.delay": 3, "control.gains.lookahead": 3, "controllers.c.lookahead": 3,
                                              "controllers.c.Kv": [0.5]}


def test_the_checks_of_the_arguments():
    assert parse_factors("0.5, 0.25,1") == (0.5, 0.25, 1.0) and parse_factors([0.5]) == (0.5,)
    for bad in ("0", "1.01", "-0.5", "nan", ",", "", [], [True]):
        with pytest.raises(ScenarioError, match="--gain-factors"):
            parse_factors(bad)
    assert check_max_delay(0) == 0 and check_max_delay(200) == 200
    for bad in (-1, 201, 2.0, True, "3"):
        with pytest.raises(ScenarioError, match="MAX_DELAY <= 200"):
            check_max_delay(bad)
    assert check_tolerance(None) is None and check_tolerance(1) == 1.0 and check_tolerance(999.9) == 999.9
    for bad in (0, 0.0, -1.0, 1000.0, math.inf, math.nan, True, "0.1"):
        with pytest.raises(ScenarioError, match="--tolerance"):
            check_tolerance(bad)


def _report(tolerance=None):
    delay = [{"lookahead": la, "factor": f, "largest_delay": m, "beyond_search": b, "error_at_margin": e}
             for la, f, m, b, e in ((False, 1.0, 1, False, [1.24e-3]), (True, 1.0, 4, True, [2e-3, None]),
                                    (False, 0.5, -1, False, None), (True, 0.5, 0, False, []))]
    slew = [{"factor": 1.0, "smallest_surviving": 0.8123, "largest_failing": 0.81, "rate_limit": [3.25, 1e300],
             "error_at_margin": [4e-3], "note": ""},
            {"factor": 0.5, "smallest_surviving": None, "largest_failing": 10.0, "note": "fails even at 10 x the p99 rate"}]
    return {"scenario": "s", "duration": 2.0, "Ts": 0.001, "seed": 7, "max_delay": 4, "tolerance": tolerance,
            "factors": [1.0, 0.5], "controllers": [{"controller": "c", "delay": delay, "slew": slew}]}


def test_the_markdown_written_out_by_hand():
    want = ("""# Margins: s

2 s runs, Ts = 0.001 s, seed 7. A run survives when it completes with status ok (inside the robustness envelope) """
            """and nothing is non-finite; the peak tracking error after settling at the margin is in brackets (rad).

## Largest delay survived (samples, 0..4 searched; every smaller delay survives too)

| controller | own | lookahead | gains x0.5 | lookahead, gains x0.5 |
|---|---|---|---|---|
| c | 1 (1.2e-03) | >= 4 (2.0e-03, -) | none (-) | 0 (-) |

## Slowest slew limit survived (x the controller's fault-free 99th percentile torque rate; N m/s per joint)

| controller | own design | gains x0.5 |
|---|---|---|
| c | 0.812 (3.25 N m/s; fails at 0.81; e 4.0e-03) | fails even at 10 x the p99 rate |
""")
    assert to_markdown(_report()) == want
    tol = to_markdown(_report(0.02)).splitlines()[2]
    assert tol.endswith("nothing is non-finite, and its peak tracking error after settling is at most 0.02 rad; the peak "
                        "tracking error after settling at the margin is in brackets (rad).")


def test_a_slew_that_survives_down_to_the_search_end_prints_its_note():
    """The slew entry of a run that survives at the lower end has a smallest surviving rate but no rate limit: the
    table prints its note, not a limit."""
    r = _report()
    r["controllers"][0]["slew"][1] = {"factor": 0.5, "smallest_surviving": 1e-3, "largest_failing": None,
                                      "note": "survives down to 0.001 x the p99 rate"}
    assert to_markdown(r).splitlines()[-1] == ("| c | 0.812 (3.25 N m/s; fails at 0.81; e 4.0e-03) | "
                                               "survives down to 0.001 x the p99 rate |")


def test_the_runner_runs_each_design_once_whatever_the_order_of_its_settings(monkeypatch):
    """Runner.figures memoises by the settings' content (the same keys in another order are the same run), runs
    without a progress bar (the search makes hundreds of runs), and runs the scenario itself for no settings."""
    from tvadapt.experiments import _robustness
    from tvadapt.scenarios import scenario
    from tvadapt.simulation import _loop
    seen = []

    def fake_simulate(sc, controller, progress=None):
        seen.append((sc, controller, progress))
        return SimpleNamespace(delay=sc.loop.delay)

    monkeypatch.setattr(_loop, "simulate", fake_simulate)
    monkeypatch.setattr(_robustness, "_figures", lambda result: {"delay": result.delay})
    r = Runner(scenario("paper-single-link"), "pd-ff")
    a = r.figures({"loop.delay": 2, "loop.duration": 0.5})
    b = r.figures({"loop.duration": 0.5, "loop.delay": 2})
    assert a == b == {"delay": 2} and r.runs == 1 and len(seen) == 1
    assert seen[0][1:] == ("pd-ff", False)
    assert r.figures({})["delay"] == r.sc.loop.delay and r.runs == 2 and seen[1][0] is r.sc


def test_no_error_at_all_is_none():
    assert _margins._err({"peak_error_settled": None, "peak_error": None}) is None
    assert _margins._err({"peak_error_settled": [1.0, math.inf, None], "peak_error": None}) == [1.0, None, None]


def test_the_log_line_of_each_controller(monkeypatch):
    """margins() writes one line per controller: the four delay margins, own and lookahead first, then per factor
    without and with lookahead; under a rule where only lookahead designs survive beyond delay 1 and every slew
    survives, that is own 1, lookahead >= 3 (beyond the search), x0.5 1, lookahead x0.5 >= 3, slews at 0.001."""
    import io

    from tvadapt.experiments.study import hand_made

    def rule(self, settings):
        d = settings.get("loop.delay", 0)
        look = settings.get("control.gains.lookahead", 0)
        ok = (look == d) if look else d <= 1
        return {**_fig(ok, p99=(1.0,)), "peak_error": [1e-3]}

    monkeypatch.setattr(_margins.Runner, "figures", rule)
    log = io.StringIO()
    _margins.margins(hand_made("paper-single-link"), ["taylor-adaptive"], max_delay=3, factors=(0.5,), log=log)
    line = log.getvalue().splitlines()[1]
    assert line.startswith("  taylor-adaptive        largest delay: own 1, lookahead >= 3, x0.5 1, lookahead x0.5 >= 3; "
                           "slowest slew (x p99 rate): own 0.001, x0.5 0.001 ("), line
