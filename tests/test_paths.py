"""No scenario file, setting or folder content makes tvadapt write outside the output folder.

For each writer (run --out, reproduce, sweep, tune, study, robustness, separation, report) a
scenario named "../../x" (from a file or --set) is a one-line error naming the field ``name``,
before anything is written, and nothing appears outside --out. Then the checks of
:mod:`tvadapt._paths` themselves: what a component refuses, links out of the folder, names that
differ only in case.
"""

import io
import os
import warnings
from pathlib import Path

import pytest

from tvadapt._cli import main
from tvadapt._errors import ScenarioError
from tvadapt._paths import component, component_problem, inside, slug
from tvadapt.scenarios import builtin_text

EVIL = "../../x"


def tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


@pytest.fixture
def box(tmp_path):
    """tmp/a/b/out is --out: "../../x" from out/runs would be tmp/a/x, from out tmp/x."""
    out = tmp_path / "a" / "b" / "out"
    out.parent.mkdir(parents=True)
    evil = tmp_path / "a" / "b" / "evil.toml"
    evil.write_text(builtin_text("paper-single-link").replace('name = "paper-single-link"', f'name = "{EVIL}"'))
    before = tree(tmp_path)

    class Box:
        pass

    b = Box()
    b.root, b.out, b.evil = tmp_path, out, evil

    def outside():
        """Everything new under tmp that is not inside --out."""
        return sorted(p for p in tree(tmp_path) - before if not (tmp_path / p).resolve().is_relative_to(out.resolve()))
    b.outside = outside
    return b


def assert_name_error(exc_info):
    msg = str(exc_info.value)
    assert "\n" not in msg
    assert "name: must not contain a path separator ('/'), got '../../x'" in msg, msg


def test_run_refuses_the_name_from_a_file(box, capsys):
    code = main(["run", str(box.evil), "--out", str(box.out), "--set", "loop.duration=0.004"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert err.startswith("tvadapt: error: ") and "name: must not contain a path separator ('/')" in err
    assert box.outside() == [] and not box.out.exists()


def test_run_refuses_the_name_from_set(box, capsys):
    code = main(["run", "paper-single-link", "--set", f"name={EVIL}", "--out", str(box.out)])
    err = capsys.readouterr().err
    assert code == 2 and err == "tvadapt: error: --set: name: must not contain a path separator ('/'), got '../../x' " \
                                "(it names files and folders tvadapt writes)\n"
    assert box.outside() == []


def test_run_with_a_good_name_writes_inside_out(box, capsys):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        code = main(["run", "paper-single-link", "--set", "loop.duration=0.004", "--set", "loop.settle_time=0",
                     "--out", str(box.out)])
    assert code == 0, capsys.readouterr().err
    d = box.out / "paper-single-link__taylor-adaptive"  # DIR/<scenario>__<controller>/, no runs/ level (that is reproduce's)
    assert (d / "metrics.json").is_file() and (d / "result.nc").is_file()
    assert sorted(p.name for p in box.out.iterdir()) == ["paper-single-link__taylor-adaptive"]
    assert box.outside() == []


def test_reproduce_refuses_the_name_before_any_run(box):
    from tvadapt.experiments._reproduce import reproduce
    with pytest.raises(ScenarioError) as e:
        reproduce(box.out, workers=1, settings=[f"name={EVIL}"], only=["paper-single-link"])
    assert_name_error(e)
    assert box.outside() == [] and not (box.out / "runs").exists()


def test_reproduce_refuses_one_name_for_every_scenario(box):
    """--set name=same gives every scenario one name: the runs would overwrite each other."""
    from tvadapt.experiments._reproduce import reproduce
    with pytest.raises(ScenarioError, match=r"^--set: two runs would share the folder .*same__taylor-adaptive"):
        reproduce(box.out, workers=1, settings=["name=same"], only=["paper-single-link", "paper-two-link"])
    assert not (box.out / "runs").exists()


def test_sweep_refuses_the_name(box):
    from tvadapt.experiments.sweep import sweep
    with pytest.raises(ScenarioError) as e:
        sweep("paper-single-link", grid={"name": ["ok", EVIL]}, out=box.out, workers=1, figures=False)
    assert_name_error(e)
    with pytest.raises(ScenarioError) as e:
        sweep(str(box.evil), grid={"loop.delay": [0, 1]}, out=box.out, workers=1, figures=False)
    assert_name_error(e)
    assert box.outside() == []


def test_tune_refuses_the_name(box):
    from tvadapt.experiments.tuning import tune
    with pytest.raises(ScenarioError) as e:
        tune(str(box.evil), "taylor-adaptive", budget=16, out=box.out, figures=False)
    assert_name_error(e)
    with pytest.raises(ScenarioError) as e:
        tune("paper-single-link", "taylor-adaptive,robust", budget=16, out=box.out, settings=[f"name={EVIL}"], figures=False)
    assert_name_error(e)
    assert box.outside() == [] and not box.out.exists()


def test_study_refuses_the_name(box):
    from tvadapt.experiments.study import study
    with pytest.raises(ScenarioError) as e:
        study(box.out, only=["single-link__hold"], workers=1, settings=[f"name={EVIL}"], figures=False)
    assert_name_error(e)
    assert box.outside() == [] and not box.out.exists()


def test_robustness_refuses_the_name(box):
    from tvadapt.experiments._robustness import robustness
    with pytest.raises(ScenarioError) as e:
        robustness(str(box.evil), ["taylor-adaptive"], box.out, workers=1)
    assert_name_error(e)
    with pytest.raises(ScenarioError) as e:
        robustness("paper-single-link", ["taylor-adaptive"], box.out, workers=1, settings=[f"name={EVIL}"])
    assert_name_error(e)
    assert box.outside() == [] and not box.out.exists()


def test_separation_refuses_the_name(box):
    from tvadapt.experiments._separation import separation
    with pytest.raises(ScenarioError) as e:
        separation(box.out, budget=16, only=["sep-single-link-fast"], settings=[f"name={EVIL}"], figures=False)
    assert_name_error(e)
    assert box.outside() == [] and not box.out.exists()


def _png(path: Path) -> None:
    import struct
    import zlib
    raw = b"\x00\x00\x00\x00"
    chunk = lambda t, d: struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d))  # noqa: E731
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 1, 1, 8, 2, 0, 0, 0))
                     + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def test_report_writes_only_its_page_and_embeds_nothing_from_outside(box):
    """A folder whose summary names ../../x.png, whose figures link outside, and a report.html linking outside."""
    from tvadapt.output.report import report
    secret = box.root / "a" / "x.png"
    _png(secret)
    before = tree(box.root)
    box.out.mkdir()
    (box.out / "summary.md").write_text("# A run named ../../x\n\n![x](../../x.png)\n")
    (box.out / "figures").mkdir()
    _png(box.out / "figures" / "own.png")
    os.symlink(secret, box.out / "figures" / "leak.png")
    page = report(box.out, log=io.StringIO())
    assert page == box.out / "report.html"
    html = page.read_text()
    assert html.count("data:image/png") == 1  # own.png only: neither ../../x.png nor the link to it
    assert "missing image: ../../x.png" in html
    assert all(p == "a/b/out" or p.startswith("a/b/out/") for p in tree(box.root) - before)
    # the default page is a link to elsewhere: refused, nothing written through it
    page.unlink()
    target = box.root / "a" / "elsewhere.html"
    os.symlink(target, box.out / "report.html")
    with pytest.raises(ScenarioError, match=r"^report: .*report\.html leads outside the output folder"):
        report(box.out, log=io.StringIO())
    assert not target.exists()
    with pytest.raises(ScenarioError, match=r"^--out .*: is a folder"):
        report(box.out, box.root, log=io.StringIO())


# ---------------------------------------------------------------------------------------
# the checks themselves
# ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("bad, why", [
    ("", "must not be empty"), (".", "'.' is not a file name"), ("..", "'..' is not a file name"),
    ("a/b", "path separator ('/')"), ("a\\b", "path separator ('\\\\')"), ("/abs", "path separator"),
    ("x..y", "must not contain '..'"), ("a\nb", "control characters (U+000A)"), ("a\x00b", "control characters (U+0000)"),
    ("a\u202eb", "control characters (U+202E)"), ("a:b", "':'"), ("a*", "'*'"), (" a", "start or end with a space"),
    ("a.", "must not end with '.'"), ("CON", "reserved device name"), ("nul.txt", "reserved device name"),
    ("é" * 101, "at most 200 bytes"), (3, "must be a string"),
])
def test_component_refuses(bad, why):
    assert why in component_problem(bad)
    with pytest.raises(ScenarioError, match=r"^name: "):
        component(bad)


@pytest.mark.parametrize("good", ["paper-single-link", "run 1", "Lauf_ä (2)", ".lock", "v1.2", "a" * 200])
def test_component_accepts(good):
    assert component(good) == good


def test_every_builtin_name_and_controller_is_a_component():
    from tvadapt.controllers._registry import CONTROLLER_NAMES
    from tvadapt.scenarios import builtin_names
    for n in list(builtin_names()) + list(CONTROLLER_NAMES):
        assert component_problem(n) is None


def test_slug():
    assert slug("control.gains.Kv[0]") == "control_gains_Kv_0"
    assert slug("../../x") == "x" and slug("///") == "x" and component(slug("a\nb:c")) == "a_b_c"


def test_inside_refuses_a_link_out_of_the_folder(tmp_path):
    out, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    out.mkdir()
    elsewhere.mkdir()
    os.symlink(elsewhere, out / "runs")
    with pytest.raises(ScenarioError, match=r"^name: .*runs leads outside the output folder"):
        inside(out, "runs", "r__c")
    os.symlink(out / "sub", out / "inner")  # a link that stays inside is fine
    assert inside(out, "inner", "f") == out / "inner" / "f"


def test_run_refuses_a_run_folder_linked_elsewhere(tmp_path, capsys):
    out, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    out.mkdir()
    elsewhere.mkdir()
    os.symlink(elsewhere, out / "paper-single-link__taylor-adaptive")
    code = main(["run", "paper-single-link", "--set", "loop.duration=0.004", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "leads outside the output folder" in err
    assert list(elsewhere.iterdir()) == []


def test_inside_refuses_names_differing_only_in_case(tmp_path):
    (tmp_path / "runs" / "Paper__robust").mkdir(parents=True)
    with pytest.raises(ScenarioError, match=r"^name: 'paper__robust' differs only in case from 'Paper__robust'"):
        inside(tmp_path, "runs", "paper__robust")
    assert inside(tmp_path, "runs", "Paper__robust") == tmp_path / "runs" / "Paper__robust"  # the same run again
    assert inside(tmp_path, "runs", "other__robust").parent == tmp_path / "runs"


def test_robustness_refuses_a_report_differing_only_in_case(tmp_path):
    from tvadapt.experiments._robustness import robustness
    (tmp_path / "Paper-single-link.json").write_text("{}")
    with pytest.raises(ScenarioError, match=r"differs only in case from 'Paper-single-link.json'"):
        robustness("paper-single-link", ["taylor-adaptive"], tmp_path, workers=1)


def test_out_that_is_a_file_is_refused(tmp_path):
    from tvadapt.experiments.sweep import sweep
    f = tmp_path / "file"
    f.write_text("")
    with pytest.raises(ScenarioError, match=r"^--out .*file: exists and is not a folder"):
        sweep("paper-single-link", grid={"loop.delay": [0]}, out=f, workers=1, figures=False)


def test_progress_goes_to_the_stderr_of_the_call_not_of_the_import():
    """A default ``log=sys.stderr`` is bound once, at import: a later caller (pytest's capture, a redirected CLI) would
    get a stream that may be closed by then. Every long-running entry point takes ``log=None`` and reads sys.stderr
    when called."""
    import inspect

    from tvadapt.experiments._reproduce import reproduce
    from tvadapt.experiments._robustness import robustness
    from tvadapt.experiments.sweep._driver import run_sweep
    from tvadapt.experiments.tuning._driver import tune_controller
    from tvadapt.simulation._warm import compile_models, warm
    for f in (reproduce, robustness, run_sweep, tune_controller, compile_models, warm):
        assert inspect.signature(f).parameters["log"].default is None, f.__qualname__
