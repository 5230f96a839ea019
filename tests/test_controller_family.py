"""A controller answers for itself: what differs between controllers is asked of its Family, never of its name.

* A controller's name is a literal in ``src/`` only in its family module, the built-in scenarios and the scenario
  language's default; a scan of every module's string constants enforces it (and is seen to catch a test by name).
* The Family's answers are the name tables they replace (the design rule's r per controller, the adaptive ones,
  the ones validated only when named).
* ``family()`` takes a Family as well as a name; ``register_family`` adds a user's, refusing bad input in one line.
* The worked example of docs/architecture.md: its ``register_family`` block is run, and the controller it registers
  goes through ``build_design``, ``simulate`` and ``tvadapt design``; its diff is applied to a copy of the package,
  where the new controller is a built-in name that builds and validates.
"""

from __future__ import annotations

import ast
import dataclasses
import io
import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

import tvadapt
from tvadapt import _palette
from tvadapt.controllers import CONTROLLER_NAMES, Family, build_design, controller_names, family, register_family
from tvadapt.controllers import _registry as registry
from tvadapt.scenarios import builtin_text, with_settings
from tvadapt.scenarios._schema import Gains
from tvadapt.simulation._result import SERIES

SRC = Path(tvadapt.__file__).parent
DOC = Path(__file__).parents[1] / "docs" / "architecture.md"
FAMILY_MODULES = {"taylor-adaptive": "controllers/_taylor_adaptive.py", "robust": "controllers/_robust.py",
                  "slotine-li": "controllers/_slotine_li.py", "slotine-li-bias": "controllers/_slotine_li.py",
                  "slotine-li-bias-rate": "controllers/_slotine_li.py", "pd-ff": "controllers/_pd_ff.py"}
# the scenario language's default controller (scenarios sit below the controllers and cannot ask the registry)
DEFAULT = ("scenarios/_scenario.py", "taylor-adaptive")
# a word that is a controller's name and also a gains key (control.gains.robust: the robust term's mode) and a logged
# series (the robust term's torque): it may be written with those meanings, never compared with anything
SHARED_WORDS = {"robust"}


def name_literals(source: str, names) -> list[tuple[int, str, bool]]:
    """(line, name, compared) of every string constant of ``source`` equal to one of ``names``; ``compared``: the
    constant is an operand of a comparison (``x == "name"``, ``x in ("name", ...)``)."""
    tree = ast.parse(source)
    parent = {child: node for node in ast.walk(tree) for child in ast.iter_child_nodes(node)}
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in names:
            up = parent.get(node)
            if isinstance(up, (ast.Tuple, ast.List, ast.Set)):
                up = parent.get(up)
            out.append((node.lineno, node.value, isinstance(up, ast.Compare)))
    return sorted(out)


def test_a_controllers_name_is_written_only_in_its_family_module():
    assert set(FAMILY_MODULES) == set(CONTROLLER_NAMES)
    assert SHARED_WORDS <= {f.name for f in dataclasses.fields(Gains)} & set(SERIES)  # the other meanings are real
    found, shared = [], set()
    for p in sorted(SRC.rglob("*.py")):
        rel = p.relative_to(SRC).as_posix()
        for line, name, compared in name_literals(p.read_text(encoding="utf-8"), CONTROLLER_NAMES):
            if rel == FAMILY_MODULES[name] or (rel, name) == DEFAULT:
                continue
            if name in SHARED_WORDS and not compared:
                shared.add(rel)
                continue
            found.append(f"{rel}:{line}: {name!r}")
    assert found == [], "a controller named outside its family module (ask its Family instead):\n" + "\n".join(found)
    assert shared  # the scan does see the shared word where it means the gains key or the series
    # the default is where the scan allows it, and it is the registry's first controller
    from tvadapt.scenarios._scenario import DEFAULT_CONTROLLER
    assert DEFAULT_CONTROLLER == DEFAULT[1] == CONTROLLER_NAMES[0]


def test_the_scan_sees_a_test_by_name():
    src = ('if controller == "pd-ff":\n    x = 1\nif c in ("robust", "slotine-li"):\n    y = 2\n'
           't["robust"] = "bounds"\nmsg = "a pd-ff controller"\n')
    assert name_literals(src, CONTROLLER_NAMES) == [(1, "pd-ff", True), (3, "robust", True), (3, "slotine-li", True),
                                                    (5, "robust", False)]


def test_the_familys_answers_are_the_tables_they_replace():
    """The name tables the Family replaced (design/_rule.py's RATE_ORDER, design/_sets.py's ADAPTIVE, the
    validator's NEEDS_OWN_GAINS, the tuner's ROBUST_TERM, the figures' colours), as they were written."""
    rate_order = {"taylor-adaptive": None, "slotine-li-bias": 1, "slotine-li-bias-rate": 2, "slotine-li": 0, "pd-ff": 0, "robust": 0}
    chosen = 7  # a recommended r no family has of its own
    for name, r in rate_order.items():
        assert family(name).design_disturbance_order(chosen) == (chosen if r is None else r), name
    assert {n for n in CONTROLLER_NAMES if family(n).adaptive} == {"taylor-adaptive", "slotine-li", "slotine-li-bias",
                                                                   "slotine-li-bias-rate"}
    assert {n for n in CONTROLLER_NAMES if family(n).needs_own_gains} == {"slotine-li-bias-rate"}
    assert {n for n in CONTROLLER_NAMES if family(n).has_robust_term} == {"taylor-adaptive", "robust"}
    assert {n for n in CONTROLLER_NAMES if family(n).intervals} == {"taylor-adaptive"}
    assert _palette.COLOURS == {"taylor-adaptive": "#1f77b4", "robust": "#d62728", "slotine-li": "#2ca02c",
                                "slotine-li-bias": "#9467bd", "pd-ff": "#ff7f0e"}
    assert {n: f for n, f in _palette.PAPER_FIGURES.items() if f} == {"robust": {"states": "Fig. 1", "torque": "Fig. 3"},
                                                                      "taylor-adaptive": {"states": "Fig. 4", "torque": "Fig. 5"}}


def test_family_takes_a_family_or_a_name():
    fam = family("slotine-li")
    assert family(fam) is fam
    own = Family("not-registered", "a family passed as it is", adaptive=True)
    assert family(own) is own
    sc = tvadapt.scenario("paper-single-link")
    D = build_design(sc, own)  # a Family object builds without being registered
    assert D.name == "not-registered" and D.order_d == 0 and bool(np.any(D.gamma > 0))
    same = build_design(sc, fam)
    ref = build_design(sc, "slotine-li")
    assert same.theta_names == ref.theta_names and np.array_equal(same.gamma, ref.gamma)
    with pytest.raises(tvadapt.ScenarioError, match=r"^controller: unknown name 'nope'; allowed: taylor-adaptive, "):
        family("nope")


@pytest.fixture
def registered():
    """Registers nothing itself: removes whatever the test registered, so no other test sees it."""
    before = dict(registry.FAMILIES)
    yield
    for name in set(registry.FAMILIES) - set(before):
        del registry.FAMILIES[name]
        _palette.COLOURS.pop(name, None)
        _palette.PAPER_FIGURES.pop(name, None)
    assert controller_names() == CONTROLLER_NAMES


@pytest.mark.parametrize(("what", "match"), [
    ("slotine-li", r"^register_family: 'slotine-li' is a built-in controller$"),
    ("", r"^register_family: name must be a non-empty string"),
    ("a,b", r"^register_family: name must be a non-empty string without commas"),
    (None, r"^register_family: needs a tvadapt.controllers.Family, got NoneType$"),
])
def test_register_family_refuses_bad_input(registered, what, match):
    fam = None if what is None else Family(what, "x", adaptive=True)
    with pytest.raises(ValueError, match=match):
        register_family(fam)  # type: ignore[arg-type]


def test_a_name_registered_twice_is_refused_unless_replaced(registered):
    register_family(Family("mine", "first", adaptive=True))
    with pytest.raises(ValueError, match=r"^register_family: a controller 'mine' is already registered"):
        register_family(Family("mine", "second", adaptive=True))
    register_family(Family("mine", "second", adaptive=False), replace=True)
    assert family("mine").summary == "second" and controller_names() == (*CONTROLLER_NAMES, "mine")


def _doc_block(kind: str) -> str:
    text = DOC.read_text(encoding="utf-8")
    section = text[text.index("## Adding a controller"):]
    section = section[:section.index("\n## ", 1)]
    blocks = re.findall(rf"```{kind}\n(.*?)```", section, re.S)
    assert len(blocks) == 1, f"docs/architecture.md, Adding a controller: one ```{kind} block, found {len(blocks)}"
    return blocks[0]


SET = ["loop.duration=0.3", "loop.settle_time=0.1", "loop.torque_limit=[300.0]"]


def test_the_documented_family_registers_builds_runs_and_is_designed(registered, tmp_path):
    exec(compile(_doc_block("python"), "docs/architecture.md", "exec"), {})
    fam = family("slotine-li-ramp")
    assert fam.adaptive and fam.disturbance_order == 2 and not fam.intervals
    sc = with_settings(tvadapt.scenario("paper-single-link"), SET)
    D = build_design(sc, "slotine-li-ramp")
    assert D.order_d == 2 and D.theta_names[-2:] == ("l0[d1]", "l1[d1]") and D.interval_samples == 0
    assert np.all(D.half_width[-2:] < 1e12)  # both disturbance coefficients in projection sets (no rate state)
    res = tvadapt.simulate(sc, "slotine-li-ramp")
    assert res.controller == "slotine-li-ramp" and np.all(np.isfinite(res.tau)) and res.d_hat.shape[0] == res.t.shape[0]
    # a scenario naming it is validated (and refused on a bad gain of its own)
    from tvadapt.scenarios._schema import from_dict, to_dict
    from tvadapt.scenarios._validate import validate
    d = to_dict(sc)
    d["controller"] = "slotine-li-ramp"
    d["controllers"] = {"slotine-li-ramp": {"gamma": {"d1": [1.0]}}}  # r = 2 needs a gain for l1 too
    with pytest.raises(tvadapt.ScenarioError, match=r"^x: controllers\.slotine-li-ramp\.gamma\.d1: needs a gain for coefficient 1"):
        validate(from_dict(tvadapt.Scenario, d, "x"), "x")
    # tvadapt design: its gains from the same choices (adaptive, r = 2: gains and sets for l0 and l1), the file loads
    from tvadapt.experiments.design import design
    data = tomllib.loads(builtin_text("paper-single-link"))
    data["control"]["gains"] = {"nominal": {"I": 3.0}}
    data.pop("controllers", None)
    import tomli_w
    bare = tmp_path / "bare.toml"
    bare.write_text(tomli_w.dumps(data))
    rep = design(str(bare), "slotine-li-ramp", budget=0, settings=SET, log=io.StringIO(), margins=False)
    table = rep["data"]["controllers"]["slotine-li-ramp"]
    assert len(table["gamma"]["d1"]) == 2 and len(table["sets"]["d1"]["half_width"]) == 2
    assert "interval" not in table and "order" not in table and "boundary_layer" not in table
    assert rep["controllers"]["slotine-li-ramp"]["after"]["status"] == "ok"


def apply_diff(diff: str, root: Path) -> list[str]:
    """Apply a unified diff to the files under ``root``: each hunk's old lines must occur exactly once in its file
    (a hunk that no longer matches the code fails); a file from /dev/null is created. Returns the files touched."""
    touched = []
    for part in re.split(r"^(?=--- )", diff, flags=re.M)[1:]:
        head, *hunks = re.split(r"^@@[^\n]*@@\n", part, flags=re.M)
        old_name = re.search(r"^--- (\S+)", head, re.M).group(1)
        new_name = re.search(r"^\+\+\+ b/(\S+)", head, re.M).group(1)
        path = root / new_name
        text = "" if old_name == "/dev/null" else path.read_text(encoding="utf-8")
        for hunk in hunks:
            lines = hunk.splitlines()
            old = "".join(x[1:] + "\n" for x in lines if x[:1] in (" ", "-"))
            new = "".join(x[1:] + "\n" for x in lines if x[:1] in (" ", "+"))
            if old_name == "/dev/null":
                text = new
                continue
            assert text.count(old) == 1, f"{new_name}: the hunk's old lines do not occur once:\n{old}"
            text = text.replace(old, new)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
        touched.append(new_name)
    return touched


def test_apply_diff_refuses_a_hunk_that_does_not_match(tmp_path):
    (tmp_path / "a.py").write_text("x = 1\n")
    with pytest.raises(AssertionError, match="do not occur once"):
        apply_diff("--- a/a.py\n+++ b/a.py\n@@ -1 +1 @@\n-x = 2\n+x = 3\n", tmp_path)
    assert apply_diff("--- a/a.py\n+++ b/a.py\n@@ -1 +1 @@\n-x = 1\n+x = 3\n", tmp_path) == ["a.py"]
    assert (tmp_path / "a.py").read_text() == "x = 3\n"


def test_the_documented_diff_adds_a_builtin_controller(tmp_path):
    """The diff of docs/architecture.md, applied to a copy of the package: the new module and one registry line make
    a built-in controller that the copy's registry lists, builds and validates."""
    copy = tmp_path / "src"
    shutil.copytree(SRC, copy / "tvadapt", ignore=shutil.ignore_patterns("__pycache__"))
    touched = apply_diff(_doc_block("diff"), tmp_path)
    assert touched == ["src/tvadapt/controllers/_slotine_li_ramp.py", "src/tvadapt/controllers/_registry.py"]
    probe = ("import tvadapt\n"
             "from tvadapt.controllers import CONTROLLER_NAMES, build_design\n"
             "from tvadapt.scenarios._validate import validate\n"
             f"assert tvadapt.__file__.startswith({str(copy)!r}), tvadapt.__file__\n"
             "assert CONTROLLER_NAMES[-1] == 'slotine-li-ramp', CONTROLLER_NAMES\n"
             "sc = tvadapt.scenario('paper-single-link')\n"
             "D = build_design(sc, 'slotine-li-ramp')\n"
             "assert D.order_d == 2 and D.theta_names[-2:] == ('l0[d1]', 'l1[d1]')\n"
             "validate(sc, 'paper-single-link')\n"
             "from tvadapt.output._figures import controller_colour\n"
             "assert controller_colour('slotine-li-ramp') == '#8c564b'\n"
             "print('ok')\n")
    env = {**os.environ, "PYTHONPATH": str(copy)}
    out = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr[-2000:]
