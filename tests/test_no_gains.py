"""From no gains to a run (issue 27, item 2): a scenario without gains names `tvadapt design`; each controller needs
only its own gains (a baseline never asks for the Taylor law's gamma)."""

from __future__ import annotations

import pickle
import shlex
import warnings

import pytest

import tvadapt
from tvadapt._cli import main
from tvadapt._errors import MissingGainError, ScenarioError, design_hint

# the single link of the paper, as a newcomer writes it: plant, loop, motion; no controller part
MINIMAL = """
name = "my-link"

[plant]
model = "single-link"
parameters = { I = 3.0 }
q0 = [0.0]

[loop]
duration = 0.05
settle_time = 0.01

[[control.desired]]
amplitude = [0.5]
frequency = [0.5]
"""

# the baseline's gains only: Kv, Lambda and the nominal inertia pd-ff feeds forward with
BASELINE = MINIMAL + """
[control.gains]
Kv = [300.0]
Lambda = [50.0]
nominal = { I = 3.0 }
friction = "none"
"""


def _cli(argv, capsys):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        code = main(argv)
    return code, capsys.readouterr()


def test_a_scenario_without_gains_names_tvadapt_design(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mine.toml").write_text(MINIMAL)
    code, out = _cli(["run", "mine.toml"], capsys)
    assert code == 2 and out.err.count("\n") == 1, out.err
    assert out.err.startswith("tvadapt: error: mine.toml: control.gains.Kv: needs 1 value(s), one per controlled joint, got none")
    assert "`tvadapt design mine.toml --out mine-designed.toml` designs the controllers' gains" in out.err


def test_the_hint_quotes_a_path_with_spaces():
    hint = design_hint("my runs/arm 1.toml")
    command = hint.split("`")[1]
    assert shlex.split(command) == ["tvadapt", "design", "my runs/arm 1.toml", "--out", "arm 1-designed.toml"]
    assert design_hint("scenario") == design_hint("--set")  # no file: the generic command


def test_a_baseline_runs_on_its_own_gains(tmp_path, capsys):
    """pd-ff needs Kv, Lambda and the nominal parameters; the Taylor law's gamma and sets are not asked for."""
    f = tmp_path / "baseline.toml"
    f.write_text(BASELINE)
    code, out = _cli(["run", str(f), "--controller", "pd-ff"], capsys)
    assert code == 0, out.err
    assert "my-link, pd-ff" in out.out
    # the scenario's own controller (the default, taylor-adaptive) is refused, naming the first gain it lacks
    code, out = _cli(["run", str(f)], capsys)
    assert code == 2 and "control.gains.gamma.I: needs a gain for coefficient 0" in out.err
    assert f"`tvadapt design {f} --out baseline-designed.toml`" in out.err


def test_a_file_whose_controller_is_a_baseline_loads_without_the_others_gains(tmp_path):
    f = tmp_path / "baseline.toml"
    f.write_text('controller = "pd-ff"\n' + BASELINE)
    sc = tvadapt.scenario(f)  # every controller is built: the others lack gains only they need, so they are left out
    assert sc.controller == "pd-ff"
    r = tvadapt.simulate(sc)
    assert r.status == "ok"
    with pytest.raises(MissingGainError, match=r"control\.gains\.gamma\.I: needs a gain.*tvadapt design"):
        tvadapt.simulate(sc, "taylor-adaptive")  # asked for by name: refused when it runs


def test_a_bad_gain_is_still_an_error_for_every_controller(tmp_path):
    """Only a missing gain is deferred to the controller that needs it; a given one with a bad value is refused at once."""
    f = tmp_path / "bad.toml"
    f.write_text('controller = "pd-ff"\n' + BASELINE + 'gamma = { I = [1.0, 2.0] }\nsets = { I = { centre = [3.0], half_width = [1.0] } }\n'
                 'order = { I = 2 }\n')
    with pytest.raises(ScenarioError, match=r"control\.gains\.sets\.I: needs centre and half_width for coefficient 1") as e:
        tvadapt.scenario(f)
    assert not isinstance(e.value, MissingGainError)


def test_a_controllers_own_table_must_be_complete(tmp_path):
    """[controllers.robust] says the scenario runs robust: its missing bound is an error when the file is read."""
    f = tmp_path / "robust.toml"
    f.write_text('controller = "pd-ff"\n' + BASELINE.replace("[plant]", "[controllers.robust]\nboundary_layer = 0.01\n\n[plant]")
                 .replace('model = "single-link"', 'model = "single-link"\ndisturbance = ["0.5*sin(t)"]'))
    sc = tvadapt.scenario(f)  # robust's bounds follow from the plant (the design model is the plant's): complete
    assert "robust" in sc.controllers
    g = f.read_text().replace("[controllers.robust]\n", "[controllers.robust]\nrobust = \"given\"\n")
    f.write_text(g)
    with pytest.raises(MissingGainError, match=r"^.*robust\.toml: control\.gains\.residue\.phi: needed; `tvadapt design"):
        tvadapt.scenario(f)


def test_missing_gain_error_crosses_processes_whole():
    e = MissingGainError("control.gains.Kv: needed", "; hint")
    back = pickle.loads(pickle.dumps(e))
    assert str(back) == str(e) == "control.gains.Kv: needed; hint" and back.key == e.key


def test_export_takes_only_the_exported_controllers_gains(tmp_path, capsys):
    f = tmp_path / "baseline.toml"
    f.write_text(BASELINE)
    code, out = _cli(["export", str(f), "--controller", "pd-ff", "--out", str(tmp_path / "c")], capsys)
    assert code == 0, out.err
    assert (tmp_path / "c" / "my_link_pd_ff.h").is_file()
