"""tvadapt tune: the search space, the constraints, best.toml reproduces the best trial, resume, compare, bad input.

Tiny budgets on a shortened paper-single-link (1 s runs): what is checked is the machinery
(every claim below can fail), not how good the tuned gains are.
"""

import io
import json
import math
from pathlib import Path

import numpy as np
import pytest

import tvadapt
from tvadapt._cli import main
from tvadapt._errors import ScenarioError
from tvadapt.experiments.sweep import _execute as execute
from tvadapt.experiments.sweep._table import parse
from tvadapt.experiments.tuning import tune
from tvadapt.experiments.tuning._objective import PENALTY, objective_column, score
from tvadapt.experiments.tuning._space import space_for
from tvadapt.scenarios._io import with_settings
from tvadapt.scenarios._schema import to_dict

SHORT = {"loop.duration": 1.0, "loop.settle_time": 0.5}
SET = [f"{k}={v}" for k, v in SHORT.items()]


def _tune(out, **kw):
    kw.setdefault("budget", 10)
    kw.setdefault("population", 5)
    return tune("paper-single-link", kw.pop("controller", "taylor-adaptive"), settings=kw.pop("settings", SET), out=out,
                log=io.StringIO(), figures=kw.pop("figures", False), **kw)


def _rows(folder):
    man = json.loads((Path(folder) / "tune.json").read_text())
    assert man["state"] == "done"
    text = (Path(folder) / "trials.csv").read_bytes()
    head = text.split(b"\n", 1)[0].decode().split(",")
    cols = [(c, "str") for c in head[:-1]]
    rows, _ = parse(text, cols, "trials.csv")
    return rows


def test_search_space_covers_the_gains_and_starts_at_the_scenario():
    from conftest import fixture_scenario
    sc = with_settings(fixture_scenario("paper-two-link"), {"loop.delay": 1})
    sp = space_for(sc, to_dict(sc), "taylor-adaptive")
    names = {v.name for v in sp.vars}
    # Kv, Lambda, every adapting Gamma entry (k0, k1 of I; friction; l0..l2), T, boundary layer, velocity filter
    assert {"Kv[0]", "Lambda[0]", "gamma.I[0]", "gamma.I[1]", "gamma.fv1[0]", "gamma.fc1[0]", "gamma.d1[0]", "gamma.d1[1]",
            "gamma.d1[2]", "interval_samples", "boundary_layer", "velocity_cutoff"} <= names
    start = sp.settings([v.start() for v in sp.vars])
    # the scenario's own gains come back exactly (log10 then 10** can move a double by an ulp: allow 4)
    np.testing.assert_allclose(start["controllers.taylor-adaptive.Kv"], [1160.0], rtol=4e-16 * 4)
    np.testing.assert_allclose(start["controllers.taylor-adaptive.gamma.d1"], [174000.0, 1.16e10, 1.0875e14], rtol=4e-16 * 4)
    assert start["controllers.taylor-adaptive.interval"] == pytest.approx(0.002)
    bias = {v.name for v in space_for(sc, to_dict(sc), "slotine-li-bias").vars}
    assert "gamma.d1[0]" in bias and "gamma.d1[1]" not in bias and "interval_samples" not in bias  # one disturbance integrator
    assert "boundary_layer" not in bias  # no robust term in Slotine-Li
    for v in sp.vars:  # every range is non-empty and the search bounds are ordered
        lo, hi = v.bounds()
        assert lo < hi and v.lo < v.hi


def test_score_feasible_beats_infeasible_and_smaller_violation_wins():
    base = {"status": "ok", "complete": True, "estimates_within_sets": True, "peak_error_settled_joint1": 1e-3,
            "peak_torque_command_joint1": 100.0}
    lim = [240.0]
    e, ok, _ = score(base, "peak_error_settled_joint1", [0], lim)
    assert ok and e == 1e-3
    over = dict(base, peak_torque_command_joint1=260.0)
    far = dict(base, peak_torque_command_joint1=480.0)
    e1, ok1, why = score(over, "peak_error_settled_joint1", [0], lim)
    e2, _, _ = score(far, "peak_error_settled_joint1", [0], lim)
    assert not ok1 and "260" in why and PENALTY < e1 < e2
    assert e1 == pytest.approx(PENALTY * (1 + 20 / 240))
    out, ok3, _ = score(dict(base, estimates_within_sets=False), "peak_error_settled_joint1", [0], lim)
    assert not ok3 and out > PENALTY
    dead, _, _ = score({"status": "diverged", "complete": False}, "peak_error_settled_joint1", [0], lim)
    assert dead > e2
    assert score(dict(base, peak_torque_command_joint1=1e9), "peak_error_settled_joint1", [0], None)[1]  # no limit: no constraint


def test_objective_keys():
    assert objective_column("peak_error_settled[0]", [0], 2) == "peak_error_settled_joint1"
    assert objective_column("rms_error_settled_joint1", [0], 2) == "rms_error_settled_joint1"
    assert objective_column("peak_torque_command[1]", [0], 2) == "peak_torque_command_joint2"
    for bad in ("peak_error_settled[1]", "peak_eror[0]", "peak_error_settled_joint2", "x"):
        with pytest.raises(ScenarioError, match="--objective"):
            objective_column(bad, [0], 2)


def test_saturation_metrics_against_the_applied_torque():
    """Without delay the applied torque is the clipped command, so the saturated samples are exactly
    those where the two differ: an independent count of saturated_fraction."""
    sc = with_settings(tvadapt.scenario("paper-single-link"), {**SHORT, "loop.torque_limit": [120.0]})
    r = tvadapt.simulate(sc)
    m = r.metrics()
    differs = np.mean(r.tau[:, 0] != r.tau_cmd[:, 0])
    assert 0.0 < differs < 1.0  # the limit bites on part of the run (else the test shows nothing)
    assert m["saturated_fraction"][0] == differs
    assert m["peak_torque_command"][0] == np.abs(r.tau_cmd[:, 0]).max() > 120.0 >= m["peak_torque"][0]


def test_best_toml_reproduces_the_best_trial_exactly(tmp_path):
    m = _tune(tmp_path / "t")
    assert m["trials"] == 10 and m["generations"] == 2
    best = m["best"]
    assert best["feasible"]
    # `tvadapt run best.toml` in this process: its printed metric is the best trial's, bitwise
    buf = io.StringIO()
    import contextlib
    with contextlib.redirect_stdout(buf):
        assert main(["run", str(tmp_path / "t" / "best.toml"), "--json"]) == 0
    printed = json.loads(buf.getvalue())
    assert printed["peak_error_settled"][0] == best["energy"]
    # and best is the smallest energy of all trials in the table
    rows = _rows(tmp_path / "t")
    assert len(rows) <= 10 and min(float(r["energy"]) for r in rows) == best["energy"]


def test_torque_constraint_holds_on_the_tuned_command(tmp_path):
    """Every trial whose command exceeds the limit before saturation is infeasible (energy above the
    penalty), every other finished one is feasible with its metric as energy, and the best trial's
    command, recomputed from its run (max |tau_cmd|, not the metric), is within the limit."""
    settings = SET + ["loop.torque_limit=[150.0]"]
    m = _tune(tmp_path / "t", settings=settings)
    rows = _rows(tmp_path / "t")
    over = [r for r in rows if float(r["peak_torque_command_joint1"]) > 150.0]
    assert over and len(over) < len(rows)  # the limit splits the trials (else this shows nothing)
    for r in rows:
        feasible = r["status"] == "ok" and r["estimates_within_sets"] == "true" and float(r["peak_torque_command_joint1"]) <= 150.0
        assert (r["feasible"] == "true") == feasible
        assert (float(r["energy"]) > PENALTY) == (not feasible)
        if feasible:
            assert float(r["energy"]) == float(r["peak_error_settled_joint1"])
    r = tvadapt.simulate(tvadapt.scenario(str(tmp_path / "t" / "best.toml")))
    assert m["best"]["feasible"] and np.abs(r.tau_cmd).max() <= 150.0


def test_resume_after_a_kill_reruns_only_the_lost_trials(tmp_path, monkeypatch):
    out = tmp_path / "t"
    first = _tune(out)
    ids = {r["run_id"] for r in _rows(out)}
    table = out / "trials.csv"
    lines = table.read_bytes().split(b"\n")
    # keep the header and 4 trials, then half of the next line: what a kill -9 mid-write leaves
    table.write_bytes(b"\n".join(lines[:5]) + b"\n" + lines[5][: len(lines[5]) // 2])
    kept = 4
    calls = []
    real = execute.run_one
    monkeypatch.setattr(execute, "run_one", lambda *a: calls.append(a[0]) or real(*a))
    again = _tune(out)
    assert len(calls) == first["distinct_runs"] - kept  # the lost ones only
    assert again["best"] == first["best"] and again["history"] == first["history"]
    assert {r["run_id"] for r in _rows(out)} == ids  # every trial recorded once again


def test_a_different_tune_into_the_same_folder_is_refused(tmp_path):
    _tune(tmp_path / "t")
    with pytest.raises(ScenarioError, match="holds a different tune .*objective"):
        _tune(tmp_path / "t", objective="rms_error_settled[0]")


def test_compare_tunes_each_controller_with_the_same_budget(tmp_path):
    m = _tune(tmp_path / "c", controller="taylor-adaptive,slotine-li-bias", figures=True)
    assert m["compare"] == ["taylor-adaptive", "slotine-li-bias"]
    for c in m["compare"]:
        assert m["results"][c]["trials"] == 10
        assert (tmp_path / "c" / c / "best.toml").exists()
        assert json.loads((tmp_path / "c" / c / "tune.json").read_text())["definition"]["budget"] == 10
    text = (tmp_path / "c" / "summary.md").read_text()
    assert "| taylor-adaptive |" in text and "| slotine-li-bias |" in text
    assert (tmp_path / "c" / "figures" / "compare.png").stat().st_size > 10000
    assert (tmp_path / "c" / "taylor-adaptive" / "figures" / "convergence.png").exists()


def test_pool_gives_the_same_trials_as_this_process(tmp_path):
    one = _tune(tmp_path / "a")
    two = _tune(tmp_path / "b", workers=2)
    assert one["history"] == two["history"] and one["best"] == two["best"]


@pytest.mark.parametrize("argv, match", [
    (["--controller", "slotin-li"], "unknown controller 'slotin-li' \\(did you mean"),
    (["--objective", "peak_eror[0]"], "--objective"),
    (["--budget", "3"], "--budget: must be >= the population"),
    (["--population", "3"], "--population: must be >= 5"),
    (["--set", "loop.durashun=1"], "unknown key 'durashun'"),
    (["--workers", "0"], "--workers: must be >= 1"),
])
def test_bad_input_is_one_line(tmp_path, capsys, argv, match):
    code = main(["tune", "paper-single-link", "--out", str(tmp_path / "x"), *argv])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and err.startswith("tvadapt: error: ")
    import re
    assert re.search(match, err), err


def test_finite_energies_in_the_manifest(tmp_path):
    m = _tune(tmp_path / "t")
    assert all(math.isfinite(h[2]) for h in m["history"])


def test_separation_reports_the_ratio_of_the_equally_tuned_bests(tmp_path):
    from tvadapt.experiments._separation import controllers, separation
    m = separation(tmp_path / "s", budget=5, population=5, only="sep-single-link-fast", settings=SET, log=io.StringIO())
    (case,) = m["cases"]
    names = controllers()
    assert names[0] == "taylor-adaptive" and "slotine-li-bias" in names
    sub = json.loads((tmp_path / "s" / "sep-single-link-fast" / "tune.json").read_text())
    assert all(sub["results"][c]["trials"] == 5 for c in names)  # the same budget for every controller
    t, b = sub["results"]["taylor-adaptive"], sub["results"]["slotine-li-bias"]
    if t["feasible"] and b["feasible"]:
        assert case["ratio"]["slotine-li-bias"] == b["best_energy"] / t["best_energy"]
    text = (tmp_path / "s" / "summary.md").read_text()
    assert "| sep-single-link-fast |" in text and "2x" in text
    assert (tmp_path / "s" / "figures" / "ratios.png").exists()
    with pytest.raises(ScenarioError, match="unknown separation case"):
        separation(tmp_path / "s2", only="sep-nothing", log=io.StringIO())


# sha256 of each sep-* file as the built-in scenario was when docs/tuning.md's separation figures were measured
# (before it carried `tvadapt design`'s designs; git show 41dfb45:src/tvadapt/scenarios/builtin/NAME.toml | sha256sum)
SEPARATION_BASE = {
    "sep-single-link-fast": "8d41de5b21d473c9049b90a1ac21921e1aa2487c4bd1b5506584f61589584daa",
    "sep-single-link-payload": "95dd029f0b6c1a418bbb27396235dd9d29cab1b29ebaec7a1a10c897253e0bd9",
    "sep-two-link-fast": "6a116b815e36ef73be462d62fcbda8cb58d2b7cfbbf016ff40959e30ccc81a54",
    "sep-two-link-delay": "52914d858a7c3d3feabf62ab86389188c233f4b010e8f164f1b37817d41485a1",
    "sep-filling-fast": "be96ba08f662c21fbc13ff9597d05cb55489a58a64c177a6c3e1bcbaa1ac6215",
}


def test_separation_starts_every_case_from_the_hand_made_gains_it_was_measured_from(monkeypatch):
    """`tvadapt separation` tunes each case from its hand-made file (tvadapt.experiments.study.hand_made), not from the
    designed built-in, and that file is, below its header, byte for byte the built-in file docs/tuning.md's figures
    were measured from: so those figures stay reproducible."""
    import hashlib
    from importlib import resources

    from tvadapt.experiments import _separation, tuning
    from tvadapt.experiments.study import hand_made
    from tvadapt.scenarios import builtin_text
    assert {c.scenario for c in _separation.CASES} == set(SEPARATION_BASE)
    seen = {}

    class Started(Exception):
        pass

    def fake_tune(scenario, *args, **kwargs):
        seen["scenario"] = scenario
        raise Started

    monkeypatch.setattr(tuning, "tune", fake_tune)
    for name, digest in SEPARATION_BASE.items():
        text = resources.files("tvadapt.scenarios").joinpath("builtin", "hand-made", f"{name}.toml").read_text(encoding="utf-8")
        header, body = text.split("\n#\n", 1)  # the header says why the file is kept; the body is the old built-in file
        assert "hand-made" in header and hashlib.sha256(body.encode()).hexdigest() == digest, name
        with pytest.raises(Started):
            _separation.separation("unused", only=name, figures=False, log=io.StringIO())
        started = seen.pop("scenario")
        assert to_dict(started) == to_dict(hand_made(name)), name
        if "Designed by `tvadapt design`" in builtin_text(name):  # the built-in carries a design: not that one
            assert to_dict(started)["controllers"] != to_dict(tvadapt.scenario(name))["controllers"], name


def test_sep_two_link_delay_is_paper_two_link_with_one_sample_of_delay():
    """Issue 6's delay target is stated on paper-two-link with loop.delay = 1: the separation case is that
    scenario with the hand-made gains it then carried (the same plant, loop and trajectory, and every controller's
    effective gains the same)."""
    from conftest import fixture_scenario
    from tvadapt.controllers._build import effective_gains
    pa = with_settings(fixture_scenario("paper-two-link"), {"loop.delay": 1})
    from tvadapt.experiments.study import hand_made
    pb = hand_made("sep-two-link-delay")
    a, b = to_dict(pa), to_dict(pb)
    for d in (a, b):
        for k in ("name", "description", "controllers"):
            d.pop(k)
    # but the declared c_r: with one sample of delay d''' of the reduced model reaches 3.7e8 (paper-two-link.toml),
    # so the separation case declares the bound that holds for it, paper-two-link the one without delay
    ca = a["control"]["gains"].pop("disturbance_derivative_bound")
    cb = b["control"]["gains"].pop("disturbance_derivative_bound")
    assert cb[0] > ca[0]
    assert a == b
    pa = with_settings(pa, {"control.gains.disturbance_derivative_bound": cb})
    for c in tvadapt.CONTROLLER_NAMES:
        assert effective_gains(pa, c) == effective_gains(pb, c), c
