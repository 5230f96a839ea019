"""Scenarios are data: TOML round trip, strict keys, one-line errors, nothing evaluated."""

import subprocess
import sys

import numpy as np
import pytest

import tvadapt
from tvadapt._errors import ScenarioError
from tvadapt.scenarios import builtin_names, builtin_text, dumps, loads
from tvadapt.scenarios._io import with_settings


@pytest.mark.parametrize("name", builtin_names())
def test_builtin_round_trip(name):
    sc = tvadapt.scenario(name)
    again = loads(dumps(sc))
    assert again == sc
    assert loads(builtin_text(name)) == sc


def test_builtins_exist():
    assert {"paper-single-link", "paper-two-link", "paper-two-link-ideal"} <= set(builtin_names())


def test_scenario_plant_is_the_simulated_plant():
    sc = tvadapt.scenario("paper-single-link")
    assert sc.plant.parameters(0.125)[0] == pytest.approx(3 + 1.5 * np.sin(4 * np.pi * 0.125))
    assert sc.plant.mass_matrix(np.zeros(1), np.array([2.0]))[0, 0] == 2.0
    tl = tvadapt.scenario("paper-two-link")
    assert set(("p1", "p2", "p3")) <= set(tl.plant.parameter_names)
    np.testing.assert_allclose(tl.plant.parameters(3.0), [3.4, 0.4, 0.3])


@pytest.mark.parametrize("settings, match", [
    ({"loop.durationx": 1.0}, r"unknown key 'durationx' \(did you mean 'duration'\?\)"),
    ({"control.gains.eps": 1.5}, r"eps: must satisfy 0 < eps < 1"),
    ({"control.gains.q_exponent": 1.0}, r"q_exponent: must be >= 2"),
    ({"control.gains.Kv": [-1.0]}, r"Kv\[0\]: must be > 0 \(a positive definite diagonal gain\), got -1.0"),
    ({"control.gains.interval": 0.003}, r"interval: T must be a whole number"),
    ({"loop.substep": 0.0003}, r"loop.substep: Ts/substep must be a whole number"),
    ({"control.gains.reset": "sometimes"}, r"reset: must be one of recentre, hold, restart"),
    ({"controller": "mpc"}, r"controller: unknown name 'mpc'"),
    ({"loop.Ts": "fast"}, r"loop.Ts: must be a number"),
    ({"plant.parameters.I": {"offset": -1.0}}, r"not positive definite"),
    ({"control.gains.initial": {"I": [9.0]}}, r"initial: the initial estimates of group k0 lie outside"),
    ({"control.gains.sets.I": {"centre": [3.0, 0.0], "half_width": [2.5, -1.0]}}, r"half_width\[1\]: must be > 0, got -1.0"),
])
def test_bad_values_name_the_key(settings, match):
    with pytest.raises(ScenarioError, match=match):
        with_settings(tvadapt.scenario("paper-single-link"), settings)


def test_true_coefficient_outside_projection_set_warns():
    with pytest.warns(UserWarning, match=r"true k0\[I\] reaches .* outside the inner projection set"):
        with_settings(tvadapt.scenario("paper-single-link"),
                      {"control.gains.sets.I": {"centre": [3.0, 0.0], "half_width": [1.5, 40.0]}})


def test_nothing_in_a_file_is_evaluated(tmp_path):
    marker = tmp_path / "pwned"
    text = builtin_text("paper-single-link").replace("duration = 10.0", f"duration = \"__import__('os').system('touch {marker}')\"")
    with pytest.raises(ScenarioError, match="loop.duration: must be a number"):
        loads(text)
    assert not marker.exists()


def run_cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "tvadapt._cli", *args], capture_output=True, text=True, cwd=cwd)


def test_cli_user_error_is_one_line_exit_2(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(builtin_text("paper-single-link").replace("[loop]", "[loop]\nspeed = 3"))
    p = run_cli("run", str(bad))
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and "Traceback" not in p.stderr
    assert str(bad) in p.stderr and "unknown key 'speed'" in p.stderr
    p = run_cli("--debug", "run", str(bad))
    assert p.returncode == 2 and "Traceback" in p.stderr


def test_cli_show_then_run_edited_file(tmp_path):
    p = run_cli("scenario", "show", "paper-single-link")
    assert p.returncode == 0
    f = tmp_path / "my.toml"
    f.write_text(p.stdout.replace("duration = 10.0", "duration = 0.2").replace("settle_time = 1.0", "settle_time = 0.1"))
    p = run_cli("run", str(f), "--controller", "robust", "--out", str(tmp_path / "o"))
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "o" / "paper-single-link__robust" / "metrics.json").exists()
    assert (tmp_path / "o" / "paper-single-link__robust" / "result.nc").exists()


def test_cli_bounds_prints_the_T_4ms_numbers():
    p = run_cli("bounds", "--c", str(1.5 * (4 * np.pi) ** 2), "--T", "0.004", "--p", "2")
    assert p.returncode == 0 and "0.00189" in p.stdout and "0.947" in p.stdout
    p = run_cli("bounds", "--c", "1", "--T", "0.004", "--p", "0")
    assert p.returncode == 2 and "p must be an integer >= 1" in p.stderr


def test_cli_list_and_unknown_scenario():
    p = run_cli("list")
    assert p.returncode == 0 and "paper-two-link-ideal" in p.stdout and "slotine-li-bias" in p.stdout
    p = run_cli("run", "paper-singel-link")
    assert p.returncode == 2 and "did you mean 'paper-single-link'" in p.stderr


def test_diverging_run_stops_with_status_and_nonzero_exit(tmp_path):
    """Kv Ts / I = 700: the sampled loop is unstable; the run stops at the first step the controller refuses (its
    torque past kernel.TORQUE_BOUND, before anything turns non-finite)."""
    sc = with_settings(tvadapt.scenario("paper-single-link"), {"controllers.pd-ff.Kv": [1.0e6], "loop.duration": 2.0})
    r = tvadapt.simulate(sc, "pd-ff")
    assert r.status == "diverged" and not r.complete and "refused its step" in r.message
    assert r.t.shape[0] < 1000
    # the CLI on the hand-made file, as before the designs: on the designed pd-ff the diverging run's summary.png
    # fails in matplotlib (arange: cannot compute length, from values near overflow), a plotting limit not tested here
    from conftest import hand_made_path
    p = run_cli("run", hand_made_path("paper-single-link"), "--controller", "pd-ff", "--set", "controllers.pd-ff.Kv=[1e6]",
                "--set", "loop.duration=2.0", "--out", str(tmp_path))
    assert p.returncode == 1 and "diverged" in p.stderr
    m = (tmp_path / "paper-single-link__pd-ff" / "metrics.json").read_text()
    assert '"status": "diverged"' in m and '"complete": false' in m


def test_a_scenario_built_in_python_is_validated_like_a_file():
    import dataclasses
    sc = tvadapt.scenario("paper-single-link")
    bad = dataclasses.replace(sc, loop=dataclasses.replace(sc.loop, Ts=-1.0))
    with pytest.raises(ScenarioError, match=r"^scenario: loop.Ts: must be > 0, got -1.0$"):
        tvadapt.make_controller(bad)
    bad = dataclasses.replace(sc, control=dataclasses.replace(sc.control, desired=(tvadapt.scenarios._schema.Signal(expression="sqrt(t - 1)"),)))
    with pytest.raises(ScenarioError, match=r"^scenario: control.desired\[0\]: the argument of sqrt must be > 0"):
        tvadapt.make_controller(bad)
    assert tvadapt.make_controller(sc).Ts == 0.002


def test_validate_only_designs_the_controllers_named():
    """validate(..., only=(name,)) (a sweep's run, which runs one controller) skips the others' designs and
    still checks the named one; the full check finds a bad gain in any controller's table."""
    from tvadapt.scenarios._scenario import Scenario
    from tvadapt.scenarios._schema import from_dict, to_dict
    from tvadapt.scenarios._validate import validate
    d = to_dict(tvadapt.scenario("paper-two-link"))
    d["controllers"]["robust"]["Kv"] = [500.0, 50.0, 5.0]  # a valid table (typed when read), three gains for one joint
    sc = from_dict(Scenario, d, "scenario")
    validate(sc, only=(sc.controller,))
    with pytest.raises(ScenarioError, match=r"^scenario: controllers\.robust\.Kv: needs 1 value\(s\), one per controlled joint"):
        validate(sc)
    with pytest.raises(ScenarioError, match=r"^scenario: controllers\.robust\.Kv"):
        validate(sc, only=("robust",))


def test_validate_checks_a_controller_named_even_if_a_scenario_need_not_carry_its_gains():
    """The full check skips slotine-li-bias-rate on a scenario without its table (its Family.needs_own_gains), but naming it
    checks it: a scenario without gains (what `tvadapt design` completes) is refused for it as for the others."""
    from tvadapt.scenarios._scenario import Scenario
    from tvadapt.scenarios._schema import from_dict, to_dict
    from tvadapt.scenarios._validate import validate
    d = to_dict(tvadapt.scenario("paper-single-link"))
    d["control"]["gains"]["Kv"] = []
    d["controllers"].pop("slotine-li-bias-rate", None)  # no table of its own: the full check skips it
    sc = from_dict(Scenario, d, "scenario")
    assert sc.controller != "slotine-li-bias-rate" and "slotine-li-bias-rate" not in sc.controllers
    for name in ("taylor-adaptive", "slotine-li-bias-rate"):
        with pytest.raises(ScenarioError, match=r"^scenario: control\.gains\.Kv: needs 1 value\(s\)"):
            validate(sc, only=(name,))


# ---------------------------------------------------------------------------------------
# per-coefficient tables accept exactly the design model's names (generated: every table, both places)
# ---------------------------------------------------------------------------------------

def _coefficient_cases():
    import tomllib

    from tvadapt.controllers._build import coefficient_names
    from tvadapt.models import get_model
    for name in builtin_names():
        sc = tvadapt.scenario(name)
        model = get_model(sc.control.design_model or sc.plant_spec.model)
        n = len(sc.control.joints or range(sc.plant.n))
        for table, allowed in coefficient_names(model, n).items():
            for place in ("control.gains", f"controllers.{sc.controller}"):
                yield pytest.param(tomllib.loads(builtin_text(name)), table, allowed, place, id=f"{name}-{place}-{table}")


def _value_for(table, allowed):
    return {"sets": {"centre": [0.0], "half_width": [1.0]}, "order": 1, "residue": [0.0]}.get(
        table, [1.0] if table in ("gamma", "initial") else 1.0)


@pytest.mark.parametrize("data, table, allowed, place", list(_coefficient_cases()))
def test_coefficient_tables_refuse_unknown_names(data, table, allowed, place):
    """A typo of a valid key (``fc1_typo``; ``i`` for ``I``) and a coefficient that does not exist (``fc99``: no arm has 99 joints) are
    errors naming the table where they were written and the nearest valid key; no such key is ever ignored."""
    import copy

    import tomli_w
    first = allowed[0]
    for bad, near in ((f"{first}_typo", first), (first.swapcase() if first.swapcase() != first else first + "x", first),
                      ("fc99" if table in ("gamma", "sets", "initial") else "zz9", None)):
        d = copy.deepcopy(data)
        node = d
        for p in place.split(".") + [table]:
            node = node.setdefault(p, {})
        node[bad] = _value_for(table, allowed)
        with pytest.raises(ScenarioError) as e:
            loads(tomli_w.dumps(d), "f.toml")
        msg = str(e.value)
        assert msg.startswith(f"f.toml: {place}.{table}: unknown key {bad!r}"), msg
        assert "\n" not in msg and f"allowed: {', '.join(allowed)}" in msg
        if near is not None:
            assert f"(did you mean {near!r}?)" in msg, msg


def test_the_issue_cases_of_coefficient_tables():
    from pathlib import Path

    from conftest import hand_made_path
    text = Path(hand_made_path("paper-two-link")).read_text()  # the hand-made file's inline tables
    for edit, msg in [
        (("[control.gains.gamma]", "[control.gains.gamma]\nfc1_typo = [1.0]"),
         "control.gains.gamma: unknown key 'fc1_typo' (did you mean 'fc1'?); allowed: I, fv1, fc1, d1"),
        (("[control.gains.sets]", "[control.gains.sets]\nfc7 = { centre = [2.0], half_width = [4.0] }"),
         "control.gains.sets: unknown key 'fc7' (did you mean 'fc1'?); allowed: I, fv1, fc1, d1"),
        (("order = { I = 2 }", "order = { I = 2, p1 = 2 }"),  # a plant parameter, not one of the design model's
         "control.gains.order: unknown key 'p1'; allowed: I"),
        (("[controllers.slotine-li-bias-rate.gamma]", "[controllers.slotine-li-bias-rate.gamma]\nd2 = [1.0, 1.0]"),
         "controllers.slotine-li-bias-rate.gamma: unknown key 'd2' (did you mean 'd1'?); allowed: I, fv1, fc1, d1"),
    ]:
        with pytest.raises(ScenarioError, match="^f.toml: " + __import__("re").escape(msg)):
            loads(text.replace(*edit), "f.toml")


def test_per_controller_overrides_are_typed_when_read():
    """[controllers.NAME] is a GainsOverride: its keys are checked as [control.gains]'s are, when the file is read
    (not when that controller is designed), it holds typed values, and it is written back as it was given."""
    from conftest import fixture_scenario
    from tvadapt.scenarios._io import dumps, loads, with_settings
    from tvadapt.scenarios._schema import Gains, GainsOverride
    sc = fixture_scenario("paper-two-link")  # its bias-rate table gives gamma alone
    own = sc.controllers["slotine-li-bias-rate"]
    assert isinstance(own, GainsOverride) and isinstance(own.gains, Gains)
    assert set(own.keys) == set(own.table()) and "gamma" in own and "Kv" not in own
    assert all(isinstance(x, float) for x in own.gains.gamma["d1"])
    assert loads(dumps(sc), "again").controllers == sc.controllers
    for key, value, message in [
        ("controllers.robust.Kv", "x", r"controllers\.robust\.Kv: must be a list, got str"),
        ("controllers.robust.Kvv", [1.0], r"controllers\.robust: unknown key 'Kvv' \(did you mean 'Kv'\?\)"),
        ("controllers.robust.eps", 1.5, r"controllers\.robust\.eps: must satisfy 0 < eps < 1"),
        ("controllers.robust", 3.0, r"controllers\.robust: must be a table, got float"),
    ]:
        with pytest.raises(ScenarioError, match=message):
            with_settings(sc, {key: value})
