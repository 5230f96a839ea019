"""The design's constraints (experiments/design/_margin.py) against numbers worked out by hand from docs/design.md.

No simulation: the figures a run reports are written here, and each energy, verdict and reason is derived in the test
from the module docstring's rule (an accepted design's energy is its largest peak error after settling; a rejected
one's is ``PENALTY (1 + violation)``, the violation the sum of: 1 for estimates outside their sets, each joint's
command excess ``c / limit - 1``, ``FAILED`` for a margin run that does not finish, ``log10(e / (10 err))`` for a margin
error above ten times the design's). The tool error is checked against a one-link arm's chord, ``2 L |sin((q - qd)/2)|``.
Equalities of floats are exact where the rule is a sum of the same few terms; otherwise the tolerance is 1e-12 relative.
"""

from __future__ import annotations

import copy
import math
from types import SimpleNamespace

import numpy as np
import pytest

from tvadapt.experiments.design import _margin
from tvadapt.experiments.design._margin import (
    FAILED,
    MARGINS,
    PENALTY,
    error_of,
    figures,
    margin_data,
    score,
    tool_error,
)

# docs/design.md's constants, written here independently of the module's
DOC_PENALTY, DOC_FAILED, DOC_FACTOR = 1e6, 1e3, 10.0


def test_the_constants_are_the_documented_ones():
    assert (PENALTY, FAILED, _margin.MARGIN_FACTOR) == (DOC_PENALTY, DOC_FAILED, DOC_FACTOR)
    assert _margin.CENTRE_FACTORS == (0.7, 1.3)
    assert MARGINS == ("delay + 1", "centres -30%", "centres +30%")


def _ok(err=(1e-4, 3e-4), cmd=(100.0, 20.0)):
    return {"status": "ok", "complete": True, "finite": True, "peak_error_settled": list(err),
            "peak_torque_command": list(cmd), "estimates_within_sets": True}


def _ev(run=None, **margins):
    ev = {"run": run or _ok(), "margins": {m: _ok() for m in MARGINS}}
    for k, v in margins.items():
        ev["margins"][{"delay": "delay + 1", "minus": "centres -30%", "plus": "centres +30%"}[k]] = v
    return ev


LIMITS = [300.0, 80.0]


def test_an_accepted_design_scores_its_worst_joint():
    assert score(_ev(), LIMITS) == (3e-4, True, "")
    assert score(_ev(run=_ok(err=(5e-4, 3e-4))), LIMITS) == (5e-4, True, "")


def test_estimates_outside_their_sets_add_one():
    run = {**_ok(), "estimates_within_sets": False}
    e, acc, why = score(_ev(run=run), LIMITS)
    assert (e, acc, why) == (DOC_PENALTY * 2.0, False, "estimates left their sets")


def test_the_command_excess_is_summed_over_joints():
    run = _ok(cmd=(330.0, 100.0))  # 10% and 25% over
    e, acc, why = score(_ev(run=run), LIMITS)
    assert not acc and e == pytest.approx(DOC_PENALTY * (1 + 0.10 + 0.25), rel=1e-12)
    assert why == "command 330 N m over the limit"  # the largest command, 4 significant digits
    # only the joint over its limit counts: 1 N m under on the other adds nothing (not a negative excess)
    e, _, _ = score(_ev(run=_ok(cmd=(330.0, 79.0))), LIMITS)
    assert e == pytest.approx(DOC_PENALTY * 1.10, rel=1e-12)
    # a margin run's excess is added too, after the run's
    e, _, why = score(_ev(run=_ok(cmd=(330.0, 20.0)), minus=_ok(cmd=(100.0, 88.0))), LIMITS)
    assert e == pytest.approx(DOC_PENALTY * (1 + 0.10 + 0.10), rel=1e-12)
    assert why == "command 330 N m over the limit; centres -30%: command over the limit"


def test_a_margin_run_that_does_not_finish_adds_failed():
    for broken in ({"status": "diverged"}, {"complete": False}, {"finite": False}):
        f = {**_ok(), **broken}
        e, acc, why = score(_ev(plus=f), LIMITS)
        assert not acc and e == DOC_PENALTY * (1 + DOC_FAILED)
        assert why == f"centres +30%: {f['status']}"
    # two of them: twice
    e, _, why = score(_ev(delay={**_ok(), "status": "invalid"}, plus={**_ok(), "status": "diverged"}), LIMITS)
    assert e == DOC_PENALTY * (1 + 2 * DOC_FAILED) and why == "delay + 1: invalid; centres +30%: diverged"


def test_a_margin_error_is_held_to_ten_times_the_designs():
    err = 3e-4  # the design's worst joint
    at = _ok(err=(1e-4, DOC_FACTOR * err))  # exactly 10x: accepted (at most)
    assert score(_ev(delay=at), LIMITS) == (err, True, "")
    over = _ok(err=(1e-4, 100 * err))  # 100x: the violation is log10(100 / 10) = 1
    e, acc, why = score(_ev(delay=over), LIMITS)
    assert not acc and e == pytest.approx(DOC_PENALTY * 2.0, rel=1e-12)
    assert why == "delay + 1: error 0.03 > 10 x 0.0003"
    e, _, _ = score(_ev(minus=_ok(err=(1e-4, 1000 * err))), LIMITS)  # log10(100) = 2
    assert e == pytest.approx(DOC_PENALTY * 3.0, rel=1e-12)
    for bad in (math.inf, math.nan, None):  # a margin error that is not a number: FAILED
        e, acc, _ = score(_ev(plus=_ok(err=(1e-4, bad))), LIMITS)
        assert not acc and e == DOC_PENALTY * (1 + DOC_FAILED)
    e, acc, _ = score(_ev(plus=_ok(err=(0.0, 0.0))), LIMITS)  # zero is within 10x of anything
    assert acc


def test_a_run_that_fails_or_has_no_error_is_the_worst_penalty():
    worst = DOC_PENALTY * (1 + 2 * DOC_FAILED)
    for broken in ({"status": "diverged", "message": "q left the envelope"}, {"complete": False}, {"finite": False}):
        run = {**_ok(), **broken}
        e, acc, why = score(_ev(run=run), LIMITS)
        assert (e, acc) == (worst, False)
        assert why == f"run {run['status']}: {run.get('message', '')}"
    e, acc, why = score(_ev(run={**_ok(), "status": "x", "message": "m" * 400}), LIMITS)
    assert len(why) == 160 and why.startswith("run x: mmm")  # truncated to one line's worth
    for err in ([], [math.nan, 1e-4], [None, 1e-4], [math.inf]):
        assert score(_ev(run={**_ok(), "peak_error_settled": err}), LIMITS) == (worst, False, "no error after settling")
    # a margin run's failure (one FAILED) is less than the run's own (two)
    assert score(_ev(delay={**_ok(), "status": "diverged"}), LIMITS)[0] < worst


def test_the_violations_add_up():
    run = {**_ok(cmd=(315.0, 20.0)), "estimates_within_sets": False}
    e, acc, why = score(_ev(run=run, delay={**_ok(), "status": "diverged"}, plus=_ok(err=(1e-4, 0.3))), LIMITS)
    assert not acc
    assert e == pytest.approx(DOC_PENALTY * (1 + 1 + 0.05 + DOC_FAILED + math.log10(0.3 / (10 * 3e-4))), rel=1e-12)
    assert why.split("; ") == ["estimates left their sets", "command 315 N m over the limit", "delay + 1: diverged",
                               "centres +30%: error 0.3 > 10 x 0.0003"]


def test_no_limit_is_no_command_constraint():
    for limit in (None, []):
        assert score(_ev(run=_ok(cmd=(1e9, 1e9))), limit) == (3e-4, True, "")


def test_the_tool_error_is_the_score_when_given():
    f = {**_ok(), "peak_tool_error_settled": 2e-3}
    assert error_of(f) == 2e-3
    assert error_of({**f, "peak_tool_error_settled": None}) == math.inf
    assert error_of({**f, "peak_tool_error_settled": math.nan}) == math.inf
    assert error_of(_ok()) == 3e-4
    assert error_of({"peak_error_settled": None}) == math.inf
    ev = {"run": f, "margins": {m: {**_ok(), "peak_tool_error_settled": 2e-2} for m in MARGINS}}
    assert score(ev, LIMITS) == (2e-3, True, "")  # 10x the tool error exactly: accepted
    ev["margins"]["delay + 1"]["peak_tool_error_settled"] = 2e-1
    e, acc, why = score(ev, LIMITS)
    assert not acc and e == pytest.approx(DOC_PENALTY * 2.0, rel=1e-12) and why.startswith("delay + 1: error 0.2")


class _OneLink:
    """A link of length L turning about z: p(q) = L (cos q0, sin q0, 0)."""

    L = 0.7

    def link_position(self, q, tool):
        assert tool == "tool"
        q = np.asarray(q)
        return np.column_stack([self.L * np.cos(q[:, 0]), self.L * np.sin(q[:, 0]), np.zeros(len(q))])


def _result(t, q, qd, settle):
    sc = SimpleNamespace(plant=SimpleNamespace(model=_OneLink()), loop=SimpleNamespace(settle_time=settle))
    return SimpleNamespace(scenario=sc, t=t, q=q[:, None], qd=qd[:, None])


def test_the_tool_error_is_the_chord_after_settling():
    """|p(q) - p(qd)| = 2 L |sin((q - qd)/2)| for a link turning about z: peak and RMS over t >= settle (the first
    settled sample counted)."""
    t = np.arange(0, 1.0, 0.01)
    qd = np.sin(3 * t)
    dq = 0.4 * np.exp(-5 * t) * np.cos(7 * t) + 0.02 * t  # largest error before settling (t < 0.5)
    settle = 0.5
    chord = 2 * _OneLink.L * np.abs(np.sin(dq / 2))
    sel = t >= settle - 1e-12
    peak, rms = tool_error(_result(t, qd + dq, qd, t[50]), "tool")
    assert peak == pytest.approx(chord[sel].max(), rel=1e-12)
    assert rms == pytest.approx(math.sqrt(np.mean(chord[sel] ** 2)), rel=1e-12)
    # a spike at exactly the settling sample is counted
    dq2 = dq.copy()
    dq2[50] = 0.3
    peak2, _ = tool_error(_result(t, qd + dq2, qd, t[50]), "tool")
    assert peak2 == pytest.approx(2 * _OneLink.L * math.sin(0.15), rel=1e-12)
    # no settled sample: nan; a non-finite position: inf
    assert all(math.isnan(x) for x in tool_error(_result(t, qd + dq, qd, 2.0), "tool"))
    q3 = qd + dq
    q3[-1] = np.nan
    assert tool_error(_result(t, q3, qd, settle), "tool") == (math.inf, math.inf)


def _run_result(joints=(1, 2), n=3):
    t = np.linspace(0, 1, 5)
    z = np.zeros((5, n))
    design = SimpleNamespace(joints=np.array(joints))
    m = {"peak_error_settled": [1e-3, 2e-3], "rms_error_settled": [5e-4, 6e-4],
         "peak_torque": [10.0, 20.0, 30.0], "torque_variation_per_s": [1.0, 2.0, 3.0],
         "peak_torque_command": [11.0, 21.0, 31.0], "saturated_fraction": [0.0, 0.1, 0.2],
         "peak_robust_term": [0.5, 0.6], "estimates_within_sets": True, "estimate_excursion": {"I": 0.1}}
    return SimpleNamespace(status="ok", complete=True, message="", t=t, q=z, dq=z, tau=z, theta=np.zeros((5, 2)),
                           design=design, metrics=lambda: copy.deepcopy(m), _m=m)


def test_figures_pick_the_controlled_joints():
    """Per-joint figures (torques) of the controlled joints only, in the controlled order; per-controlled figures
    (errors, robust term) as they are."""
    r = _run_result(joints=(2, 0))
    f = figures(r, 1.5)
    assert f["peak_torque"] == [30.0, 10.0] and f["peak_torque_command"] == [31.0, 11.0]
    assert f["torque_variation_per_s"] == [3.0, 1.0] and f["saturated_fraction"] == [0.2, 0.0]
    assert f["peak_error_settled"] == [1e-3, 2e-3] and f["rms_error_settled"] == [5e-4, 6e-4]
    assert f["peak_robust_term"] == [0.5, 0.6]
    assert (f["status"], f["complete"], f["finite"], f["seconds"]) == ("ok", True, True, 1.5)
    assert f["estimates_within_sets"] is True and f["estimate_excursion"] == {"I": 0.1}
    assert "peak_tool_error_settled" not in f
    # given metrics are used as they are, not recomputed
    m = {**r._m, "peak_torque_command": [1.0, 2.0, 3.0]}
    assert figures(r, 0.0, metrics=m)["peak_torque_command"] == [3.0, 1.0]
    # a missing figure is None; no excursion is {}
    m = {k: v for k, v in r._m.items() if k not in ("peak_torque", "peak_robust_term", "estimate_excursion")}
    f = figures(r, 0.0, metrics=m)
    assert f["peak_torque"] is None and f["peak_robust_term"] is None and f["estimate_excursion"] == {}


@pytest.mark.parametrize("field", ["q", "dq", "tau", "theta"])
def test_figures_say_when_anything_is_not_finite(field):
    r = _run_result()
    a = getattr(r, field).copy()
    a[3, 0] = np.inf
    setattr(r, field, a)
    assert figures(r, 0.0)["finite"] is False


def _data():
    return {"loop": {"delay": 2, "Ts": 0.002},
            "control": {"gains": {"nominal": {"I": 3.0, "m": 2.0}, "sets": {"I": {"centre": [3.0, 0.0], "half_width": [1.0, 5.0]}}}},
            "controllers": {"c": {"sets": {"I": {"centre": [2.5, 0.1], "half_width": [1.0, 5.0]},
                                           "d1": {"centre": [10.0], "half_width": [200.0]}},
                                  "initial": {"I": [2.6, 0.0], "m": []}}}}


def test_margin_data_delay_plus_one():
    d0 = _data()
    d = margin_data(d0, "c", "delay + 1", {})
    assert d["loop"]["delay"] == 3 and d0["loop"]["delay"] == 2  # a copy
    assert d["controllers"] == d0["controllers"] and d["control"] == d0["control"]
    d0["loop"].pop("delay")
    assert margin_data(d0, "c", "delay + 1", {})["loop"]["delay"] == 1  # no delay stated is 0


@pytest.mark.parametrize("which, f", [("centres -30%", 0.7), ("centres +30%", 1.3)])
def test_margin_data_scales_the_estimated_centres_the_initial_estimates_and_the_nominals(which, f):
    d0 = _data()
    d = margin_data(d0, "c", which, {"robustness.envelope": 3.0})
    own = d["controllers"]["c"]
    assert own["sets"]["I"]["centre"] == [2.5 * f, 0.1]  # the value's centre, not its rate's
    assert own["sets"]["I"]["half_width"] == [1.0, 5.0]
    assert own["sets"]["d1"] == d0["controllers"]["c"]["sets"]["d1"]  # not a parameter: unchanged
    assert own["initial"]["I"] == [2.6 * f, 0.0] and own["initial"]["m"] == []
    assert own["nominal"] == {"I": 3.0 * f, "m": 2.0 * f}  # the shared nominals, scaled, as the controller's own
    assert d["control"] == d0["control"]  # the shared table unchanged
    assert d["robustness"] == {"envelope": 3.0}  # the envelope applied
    assert d0 == _data()  # the input untouched


def test_margin_data_prefers_the_controllers_own_nominal_and_adds_no_sets():
    d0 = {"loop": {}, "control": {"gains": {"nominal": {"I": 3.0}}}, "controllers": {"c": {"nominal": {"J": 4.0}}}}
    d = margin_data(d0, "c", "centres +30%", {})
    assert d["controllers"]["c"] == {"nominal": {"J": pytest.approx(5.2, rel=1e-15)}}  # no sets key made
    d0 = {"loop": {}, "control": {"gains": {"nominal": {"I": 3.0}, "sets": {"I": {"centre": [3.0], "half_width": [1.0]}}}}}
    d = margin_data(d0, "c", "centres -30%", {})
    own = d["controllers"]["c"]
    assert own["sets"]["I"]["centre"] == [pytest.approx(2.1, rel=1e-15)]  # the shared sets, scaled, made the controller's
    assert own["nominal"] == {"I": pytest.approx(2.1, rel=1e-15)}
    assert d["control"]["gains"]["sets"]["I"]["centre"] == [3.0]


def test_evaluate_runs_no_margins_for_a_design_that_does_not_run(monkeypatch):
    calls = []

    def fake(data, controller, tool):
        calls.append(data["loop"].get("delay"))
        assert (controller, tool) == ("c", expected_tool)  # every run of the design's controller, the tool passed on
        return {"status": "ok" if data["loop"].get("ok", True) else "diverged", "complete": True, "finite": True}

    monkeypatch.setattr(_margin, "run_figures", fake)
    d = _data()
    expected_tool = "tcp"
    ev = _margin.evaluate(d, "c", {}, tool="tcp")
    assert list(ev["margins"]) == list(MARGINS) and calls == [2, 3, 2, 2]
    calls.clear()
    expected_tool = None
    ev = _margin.evaluate(d, "c", {})
    assert list(ev["margins"]) == list(MARGINS) and calls == [2, 3, 2, 2]
    calls.clear()
    ev = _margin.evaluate(d, "c", {}, margins=("delay + 1",))
    assert list(ev["margins"]) == ["delay + 1"] and calls == [2, 3]
    calls.clear()
    d["loop"]["ok"] = False
    ev = _margin.evaluate(d, "c", {})
    assert ev["margins"] == {} and calls == [2]


def test_margin_data_without_a_control_table_or_gains():
    """A scenario whose controller carries everything (no [control] table, or no [control.gains]) is scaled from
    the controller's own nominal and sets."""
    own = {"nominal": {"I": 3.0}, "sets": {"I": {"centre": [3.0], "half_width": [1.0]}}}
    for d0 in ({"loop": {}, "controllers": {"c": copy.deepcopy(own)}},
               {"loop": {}, "control": {"desired": {}}, "controllers": {"c": copy.deepcopy(own)}}):
        d = margin_data(d0, "c", "centres +30%", {})
        assert d["controllers"]["c"]["nominal"] == {"I": pytest.approx(3.9, rel=1e-15)}
        assert d["controllers"]["c"]["sets"]["I"]["centre"] == [pytest.approx(3.9, rel=1e-15)]


def test_the_tool_error_of_a_diverged_run_warns_nothing():
    """A run that left every bound (an infinite position) has an infinite tool error, without NumPy's warnings
    (the design evaluates thousands of runs; a diverged one is expected)."""
    import warnings
    t = np.arange(0, 1.0, 0.01)
    q = np.sin(3 * t)
    q[-1] = np.inf
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert tool_error(_result(t, q, np.sin(3 * t), 0.5), "tool") == (math.inf, math.inf)


def test_figures_with_a_tool_report_its_chord():
    """A link held 0.2 rad off its desired angle: the tool's error is the chord 2 L sin(0.1), peak and RMS."""
    r = _run_result()
    r.scenario = SimpleNamespace(plant=SimpleNamespace(model=_OneLink()), loop=SimpleNamespace(settle_time=0.5))
    r.q, r.qd = np.zeros((5, 1)), np.full((5, 1), 0.2)
    f = figures(r, 0.0, tool="tool")
    chord = 2 * _OneLink.L * math.sin(0.1)
    assert f["tool"] == "tool" and f["peak_tool_error_settled"] == pytest.approx(chord, rel=1e-12)
    assert f["rms_tool_error_settled"] == pytest.approx(chord, rel=1e-12)


def _short():
    from tvadapt.experiments.study import hand_made
    from tvadapt.scenarios._schema import to_dict
    d = to_dict(hand_made("paper-single-link"))
    d["loop"]["duration"], d["loop"]["settle_time"] = 0.2, 0.1
    return d


def test_run_figures_runs_the_controller_asked_for_and_validates_only_it():
    """The figures of pd-ff (not the scenario's taylor-adaptive) are tvadapt.simulate's of pd-ff; a scenario
    incomplete for another controller with its own table (no nominal inertia: robust's (22) needs one) still runs
    taylor-adaptive; an invalid scenario is a figures dict saying so, its message naming the key."""
    import tvadapt
    from tvadapt.scenarios._scenario import Scenario
    from tvadapt.scenarios._schema import from_dict
    d = _short()
    got = _margin.run_figures(d, "pd-ff")
    want = tvadapt.simulate(from_dict(Scenario, d), "pd-ff").metrics()["peak_error_settled"]
    assert got["status"] == "ok" and got["peak_error_settled"] == want
    assert _margin.run_figures(d, "taylor-adaptive")["peak_error_settled"] != want
    bare = copy.deepcopy(d)
    bare["control"]["gains"].pop("nominal")
    assert _margin.run_figures(bare, "taylor-adaptive")["status"] == "ok"
    assert _margin.run_figures(bare, "robust")["status"] == "invalid"
    bad = copy.deepcopy(d)
    bad["loop"]["Ts"] = "x"
    f = _margin.run_figures(bad, "pd-ff")
    assert (f["status"], f["complete"], f["finite"], f["message"]) == ("invalid", False, False, "scenario.loop.Ts: must be a number, got 'x'")


def test_run_figures_passes_the_tool_on(monkeypatch):
    seen = {}

    def fake(result, seconds, metrics=None, tool=None):
        seen["tool"] = tool
        return {}

    monkeypatch.setattr(_margin, "figures", fake)
    _margin.run_figures(_short(), "pd-ff", tool="tcp")
    assert seen == {"tool": "tcp"}


def test_margin_data_with_nothing_to_scale():
    """A controller whose table has its sets but no nominal values, in a scenario without [control.gains]: the
    centres' margin runs scale the parameters named by the nominal values, here none, so nothing changes."""
    own = {"sets": {"I": {"centre": [3.0], "half_width": [1.0]}}}
    d0 = {"loop": {}, "control": {"desired": {}}, "controllers": {"c": copy.deepcopy(own)}}
    d = margin_data(d0, "c", "centres -30%", {})
    assert d["controllers"]["c"] == {**own, "nominal": {}}
