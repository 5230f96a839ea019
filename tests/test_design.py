"""tvadapt design: the written file loads and is complete, the design meets its own constraints, bad input.

Tiny budgets on a shortened paper-single-link (1 s runs, 1 ms each compiled): what is checked is
the machinery and the constraints (each claim can fail), not how good the designed gains are.
Constraints are re-checked here by runs of the written file (tvadapt.simulate), not by the
design's own evaluation.
"""

import io
import math
import tomllib

import numpy as np
import pytest

import tvadapt
from tvadapt._cli import main
from tvadapt._errors import ScenarioError
from tvadapt.controllers._build import build_design
from tvadapt.controllers._registry import CONTROLLER_NAMES
from tvadapt.experiments.design import design
from tvadapt.experiments.design._loop import spectral_radius
from tvadapt.experiments.design._margin import PENALTY, margin_data, score
from tvadapt.experiments.study._gains import disturbance_gains, sampled_poles
from tvadapt.scenarios import builtin_text
from tvadapt.scenarios._schema import to_dict

SET = ["loop.duration=1.0", "loop.settle_time=0.5", "loop.torque_limit=[300.0]"]
LIMIT = 300.0


def _partial(tmp_path, drop_all=True):
    """paper-single-link with its controller part removed: only [control.gains] nominal is left."""
    data = tomllib.loads(builtin_text("paper-single-link"))
    data["control"]["gains"] = {"nominal": {"I": 3.0}}
    data.pop("controllers", None)
    import tomli_w
    path = tmp_path / "bare.toml"
    path.write_text(tomli_w.dumps(data))
    return path


@pytest.fixture(scope="module")
def designed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("design")
    src = _partial(tmp)
    out = tmp / "designed.toml"
    rep = design(str(src), "taylor-adaptive,slotine-li-bias", budget=4, settings=SET, out=out, log=io.StringIO())
    return out, rep


def test_the_written_file_loads_and_every_controller_builds(designed):
    out, rep = designed
    sc = tvadapt.scenario(str(out))  # validates every controller
    for c in CONTROLLER_NAMES:
        D = build_design(sc, c)
        assert np.all(D.Kv > 0) and np.all(D.lam > 0)
    text = out.read_text()
    for c in ("taylor-adaptive", "slotine-li-bias"):
        assert f"tvadapt run {out} --controller {c}" in text
        assert f"[controllers.{c}]" in text
    assert text.startswith("# Designed by `tvadapt design`")


def _recommended(raw):
    """docs/recommendation.md's procedure applied by hand to a scenario's TOML (steps 2, 3, 5 and p): T = one sample,
    r = 3; the rule `recentre` with a stated disturbance and no delay, `smooth` with delay, `hold` without one; p = 2 for
    a parameter given as a time signal (a non-zero amplitude) except under `hold`, else p = 1."""
    plant, loop = raw["plant"], raw["loop"]
    disturbed = any(a > 0 for d in plant.get("disturbance", []) for a in d["amplitude"])
    rule = ("smooth" if loop.get("delay", 0) > 0 else "recentre") if disturbed else "hold"
    varying = {k for k, v in plant.get("parameters", {}).items() if isinstance(v, dict) and any(a != 0 for a in v.get("amplitude", []))}
    return dict(N=1, Ts=loop["Ts"], r=3, reset=rule, order={k: 2 if k in varying and rule != "hold" else 1 for k in ("I",)})


def test_the_chosen_T_p_r_and_rule_are_stated_and_used(designed, tmp_path):
    """The choice derived by hand from the bare file (a 120 N m disturbance, no delay, I = 3 + 1.5 sin(4 pi t) at
    Ts = 2 ms: recentre, p = 2, r = 3, T = one sample) is the one the file states and its gains use."""
    out, _ = designed
    want = _recommended(tomllib.loads(_partial(tmp_path).read_text()))
    assert want == dict(N=1, Ts=0.002, r=3, reset="recentre", order={"I": 2})  # the derivation, read off the TOML
    sc = tvadapt.scenario(str(out))
    text = out.read_text()
    assert (f"T = {want['N']} sample(s) ({want['N'] * want['Ts']:g} s), p: I = {want['order']['I']}, r = {want['r']}, "
            f"boundary rule '{want['reset']}'") in text
    g = to_dict(sc)["controllers"]["taylor-adaptive"]
    assert g["interval"] == pytest.approx(want["N"] * want["Ts"]) and g["disturbance_order"] == want["r"]
    assert g["reset"] == want["reset"] and g["order"] == want["order"]


@pytest.mark.parametrize(("amplitude", "delay", "I_amplitude"), [(120.0, 0, 1.5), (120.0, 1, 1.5), (0.0, 0, 1.5),
                                                                   (120.0, 0, 0.0), (0.0, 2, 0.0)])
def test_the_choice_follows_the_procedure_for_every_case(amplitude, delay, I_amplitude):
    """choose() on the knowledge of a scenario with or without a disturbance, a delay and a time-varying inertia gives
    what the procedure gives by hand (_recommended)."""
    from types import SimpleNamespace

    from tvadapt.experiments.design._choice import choose
    raw = {"plant": {"disturbance": [{"amplitude": [amplitude]}], "parameters": {"I": {"offset": 3.0, "amplitude": [I_amplitude]}}},
           "loop": {"Ts": 0.002, "delay": delay}}
    want = _recommended(raw)
    know = SimpleNamespace(dist=[(amplitude, 1.5)], delay=delay, varying=["I"] if I_amplitude else [],
                           model=SimpleNamespace(parameter_names=("I",)))
    ch = choose(know)
    assert (ch.N, ch.r, ch.reset, ch.order) == (want["N"], want["r"], want["reset"], want["order"])


def test_the_design_meets_its_constraints_in_runs_of_the_file(designed):
    """Command within the limit, estimates in their sets; with one more sample of delay and with the set
    centres 30% off it still finishes with the command within the limit and the error at most 10x."""
    out, rep = designed
    sc = tvadapt.scenario(str(out))
    for c in ("taylor-adaptive", "slotine-li-bias"):
        assert rep["controllers"][c]["accepted"], rep["controllers"][c]["why"]
        m = tvadapt.simulate(sc, c).metrics()
        assert m["status"] == "ok" and m["estimates_within_sets"]
        assert m["peak_torque_command"][0] <= LIMIT
        err = m["peak_error_settled"][0]
        assert err == pytest.approx(rep["controllers"][c]["after"]["peak_error_settled"][0], rel=1e-12)
        data = to_dict(sc)
        for which in ("delay + 1", "centres -30%", "centres +30%"):
            md = margin_data(data, c, which, {})
            msc = tvadapt.scenario(_from(md))
            mm = tvadapt.simulate(msc, c).metrics()
            assert mm["status"] == "ok" and mm["peak_torque_command"][0] <= LIMIT
            assert mm["peak_error_settled"][0] <= 10 * err


def _from(d):
    from tvadapt.scenarios._scenario import Scenario
    from tvadapt.scenarios._schema import from_dict
    return from_dict(Scenario, d)


def test_margin_runs_change_what_they_say(designed):
    out, _ = designed
    data = to_dict(tvadapt.scenario(str(out)))
    d = margin_data(data, "taylor-adaptive", "delay + 1", {})
    assert d["loop"]["delay"] == data["loop"]["delay"] + 1
    for which, f in (("centres -30%", 0.7), ("centres +30%", 1.3)):
        d = margin_data(data, "taylor-adaptive", which, {})
        own, base = d["controllers"]["taylor-adaptive"], data["controllers"]["taylor-adaptive"]
        assert own["sets"]["I"]["centre"][0] == pytest.approx(f * base["sets"]["I"]["centre"][0])
        assert own["sets"]["I"]["centre"][1] == base["sets"]["I"]["centre"][1]  # a rate's centre (0) stays
        assert own["sets"]["d1"] == base["sets"]["d1"]


def test_sets_hold_the_truth_even_with_the_centres_off(designed):
    """Sizes from the plant's signals: I(t) = 3 + 1.5 sin(4 pi t), d(t) = 120 sin(3 pi t) (the file's own plant)."""
    out, _ = designed
    g = to_dict(tvadapt.scenario(str(out)))["controllers"]["taylor-adaptive"]
    t = np.linspace(0, 1, 2001)
    I, dI = 3 + 1.5 * np.sin(4 * np.pi * t), 1.5 * 4 * np.pi * np.cos(4 * np.pi * t)
    d = 120 * np.sin(3 * np.pi * t)
    s = g["sets"]
    for f in (0.7, 1.0, 1.3):
        assert np.max(np.abs(I - f * s["I"]["centre"][0])) < 0.98 * s["I"]["half_width"][0]  # inside P <= 0 (q = 8, eps = 0.1)
    assert np.max(np.abs(dI)) < s["I"]["half_width"][1]
    assert np.max(np.abs(d)) < s["d1"]["half_width"][0]
    assert g["derivative_bound"]["I"] == pytest.approx(1.5 * (4 * np.pi) ** 2, rel=1e-9)  # c_2 = sup|I''|, closed form
    assert g["disturbance_derivative_bound"][0] == pytest.approx(120 * (3 * np.pi) ** 3, rel=1e-9)  # c_3 = sup|d'''|


def test_sampled_loop_against_closed_forms_and_the_study():
    Ts, I = 0.002, 2.9
    for kv in (100.0, 1000.0, 3000.0):
        a = Ts * kv / I
        assert spectral_radius(I, kv, [], 1, Ts, 0) == pytest.approx(abs(1 - a), rel=1e-12)  # s+ = (1 - a) s
        assert spectral_radius(I, kv, [], 1, Ts, 1) == pytest.approx(max(abs(np.roots([1, -1, a]))), rel=1e-12)  # z^2 - z + a
    for w0 in (50.0, 100.0):
        kv, gl = disturbance_gains(I, w0, 3, 1, Ts)
        poles = sampled_poles(I, kv, gl, 1, Ts)  # the study's independent map (without delay)
        assert spectral_radius(I, kv, gl, 1, Ts, 0) == pytest.approx(max(abs(np.exp(poles * Ts))), rel=1e-9)


def test_score_rejects_what_the_constraints_forbid():
    ok = {"status": "ok", "complete": True, "finite": True, "peak_error_settled": [1e-4], "peak_torque_command": [100.0],
          "estimates_within_sets": True}
    ev = {"run": ok, "margins": {"delay + 1": dict(ok), "centres -30%": dict(ok), "centres +30%": dict(ok)}}
    assert score(ev, [300.0]) == (1e-4, True, "")
    over = {**ev, "run": {**ok, "peak_torque_command": [310.0]}}
    assert not score(over, [300.0])[1] and score(over, [300.0])[0] > PENALTY
    bad_margin = {**ev, "margins": {**ev["margins"], "delay + 1": {**ok, "peak_error_settled": [2e-3]}}}
    assert not score(bad_margin, [300.0])[1] and "delay + 1" in score(bad_margin, [300.0])[2]
    diverged = {**ev, "margins": {**ev["margins"], "centres +30%": {**ok, "status": "diverged"}}}
    e1, ok1, _ = score(diverged, [300.0])
    assert not ok1 and e1 > score(over, [300.0])[0]  # a margin run that fails is worse than a small excess
    assert score(ev, None)[1]  # no torque limit, no torque constraint


@pytest.mark.parametrize("where", ["run", "delay + 1", "centres -30%", "centres +30%"])
def test_the_command_limit_is_held_at_a_tenth_of_a_percent(where):
    """A command 0.1% over the limit (of either joint, each with its own limit) rejects the design, in its run or in
    any margin run; 0.1% under it, and exactly at it, is accepted. The violation is the excess itself (0.001)."""
    limits = [300.0, 80.0]
    ok = {"status": "ok", "complete": True, "finite": True, "peak_error_settled": [1e-4, 2e-4],
          "peak_torque_command": [150.0, 40.0], "estimates_within_sets": True}

    def ev_with(cmd):
        ev = {"run": dict(ok), "margins": {m: dict(ok) for m in ("delay + 1", "centres -30%", "centres +30%")}}
        (ev["run"] if where == "run" else ev["margins"][where])["peak_torque_command"] = cmd
        return ev

    for joint in (0, 1):
        for factor, accepted in ((0.999, True), (1.0, True), (1.001, False)):
            cmd = [150.0, 40.0]
            cmd[joint] = limits[joint] * factor
            energy, acc, why = score(ev_with(cmd), limits)
            assert acc is accepted, (joint, factor, why)
            if accepted:
                assert (energy, why) == (2e-4, "")
            else:
                assert energy == pytest.approx(PENALTY * (1 + 0.001), rel=1e-9) and "over the limit" in why
                assert (where in why) if where != "run" else why.startswith("command")


def test_the_search_runs_within_the_budget(tmp_path):
    src = _partial(tmp_path)
    rep = design(str(src), "slotine-li-bias", budget=36, settings=SET, log=io.StringIO())["controllers"]["slotine-li-bias"]
    assert rep["designs"] <= 36 + 3  # the scan (20), one generation (16), and at most 3 re-runs for widened sets
    assert rep["runs"] <= 4 * rep["designs"]
    assert rep["accepted"] and math.isfinite(rep["energy"])


@pytest.mark.parametrize("edit, match", [
    (lambda d: d["control"]["gains"].pop("nominal"), r"control\.gains\.nominal\.I: needed"),
    (lambda d: d["control"].pop("desired"), r"control\.desired: needed"),
    (lambda d: d["control"]["gains"].update(nominal={"I": 3.0, "J": 1.0}), r"nominal: unknown key 'J'"),
])
def test_bad_input_is_one_line(tmp_path, edit, match):
    import tomli_w
    data = tomllib.loads(builtin_text("paper-single-link"))
    edit(data)
    p = tmp_path / "bad.toml"
    p.write_text(tomli_w.dumps(data))
    with pytest.raises(ScenarioError, match=match) as ei:
        design(str(p), budget=0, log=io.StringIO())
    assert "\n" not in str(ei.value)


def test_a_reduced_design_model_needs_the_stated_ranges(tmp_path):
    import tomli_w
    data = tomllib.loads(builtin_text("paper-two-link"))
    del data["control"]["gains"]["disturbance_bound"]
    p = tmp_path / "twin.toml"
    p.write_text(tomli_w.dumps(data))
    with pytest.raises(ScenarioError, match=r"control\.gains\.disturbance_bound: needed.*not the plant's"):
        design(str(p), budget=0, log=io.StringIO())


def test_cli_errors_exit_2(tmp_path, capsys):
    assert main(["design", "paper-single-link", "--budget", "-1", "--out", str(tmp_path / "x.toml")]) == 2
    assert "--budget" in capsys.readouterr().err
    assert main(["design", "paper-single-link", "--out", str(tmp_path / "x.txt")]) == 2
    assert "must be a .toml file" in capsys.readouterr().err
    assert main(["design", "paper-single-link", "--controller", "slotine", "--out", str(tmp_path / "x.toml")]) == 2
    assert "unknown controller" in capsys.readouterr().err
    assert main(["design", "paper-single-link", "--tool", "tcp", "--out", str(tmp_path / "x.toml")]) == 2
    assert "--tool tcp: the plant's model 'single-link' has no links" in capsys.readouterr().err  # not a URDF chain
    assert not (tmp_path / "x.toml").exists()


def test_without_margins_each_design_is_one_run_and_the_file_says_so(tmp_path):
    """--no-margins (what the margin constraint costs is measured with it): no margin run is made, the
    design's run still is, and the file's command and constraints say the design was not held to them."""
    out = tmp_path / "no-margins.toml"
    rep = design(str(_partial(tmp_path)), "slotine-li", budget=2, settings=SET, out=out, log=io.StringIO(), margins=False)
    r = rep["controllers"]["slotine-li"]
    assert r["runs"] == r["designs"] >= 2 and r["margins"] == {}  # the scan's two, and any re-run of widened sets
    text = out.read_text()
    assert "--budget 2 --no-margins --out" in text and "NOT the margin runs" in text
    tvadapt.scenario(str(out))  # still a complete scenario


def test_a_stated_disturbance_order_is_the_designs_r_and_the_file_says_so(tmp_path, capsys):
    """--disturbance-order R replaces the recommendation's r = 3: the designed table has r = R, the file's command
    re-makes it and its choice line says r was asked for; a bad R is a one-line error naming the option."""
    out = tmp_path / "r2.toml"
    rep = design(str(_partial(tmp_path)), "taylor-adaptive", budget=0, settings=SET, out=out, log=io.StringIO(),
                 disturbance_order=2)
    r = rep["controllers"]["taylor-adaptive"]
    assert r["accepted"] is True and r["why"] == ""  # the rule's design at r = 2 (budget 0) meets its constraints
    assert rep["choice"].r == 2 and "as asked (--disturbance-order)" in rep["choice"].why
    sc = tvadapt.scenario(str(out))
    assert sc.control.gains.disturbance_order == 2
    text = out.read_text()
    assert "--disturbance-order 2 --out" in text and "r = 2 as asked (--disturbance-order), not the recommended 3" in text
    for bad in ("0", "9", "two"):
        argv = ["design", "paper-single-link", "--disturbance-order", bad, "--out", str(tmp_path / "bad.toml")]
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse's own check of an int ("two"): the same one-line usage error, exit 2
            code = exc.code
        assert code == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and "--disturbance-order" in err, err
    assert not (tmp_path / "bad.toml").exists()
