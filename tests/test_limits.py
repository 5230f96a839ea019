"""Every output path and every parser limit of the command line: one line on stderr (exit 2), checked before the work.

Each case is one of the tracebacks or silent surprises of issue 28, run in process through ``tvadapt._cli.main``. The
tests run as root, for whom every folder is writable: a read-only folder is simulated by ``os.access`` saying no
(what tvadapt asks), and checked for real on ``/proc/1``, which not even root may write in.
"""

import os
import stat
from pathlib import Path

import pytest

from tvadapt._cli import _one_line, main
from tvadapt._errors import ScenarioError

SHORT = ["--set", "loop.duration=0.01", "--set", "loop.settle_time=0"]


def _error(capsys, argv, *, code=2):
    got = main(argv)
    err = capsys.readouterr().err
    assert got == code, err
    lines = [x for x in err.splitlines() if x.startswith("tvadapt: error:")]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def _is_char_device(path):
    return stat.S_ISCHR(os.stat(path).st_mode)


@pytest.fixture
def box(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("x")
    (tmp_path / "adir.toml").mkdir()
    return tmp_path


def test_run_out_is_a_file_or_a_device(box, capsys):
    assert "--out afile: exists and is not a folder" in _error(capsys, ["run", "paper-single-link", *SHORT, "--out", "afile"])
    assert "--out /dev/full: exists and is not a folder" in _error(capsys, ["run", "paper-single-link", *SHORT, "--out", "/dev/full"])
    assert "afile/sub: " in _error(capsys, ["run", "paper-single-link", *SHORT, "--out", "afile/sub"])
    assert _is_char_device("/dev/full")


def test_design_out_is_a_folder_a_device_or_under_a_file(box, capsys):
    base = ["design", "paper-single-link", *SHORT, "--budget", "0", "--no-margins", "--out"]
    assert "--out adir.toml: is a folder, not a file" in _error(capsys, base + ["adir.toml"])
    assert "--out /dev/full: not a regular file" in _error(capsys, base + ["/dev/full"])
    assert "--out afile/x.toml: " in _error(capsys, base + ["afile/x.toml"])
    assert _is_char_device("/dev/full")


def test_report_never_replaces_a_device(box, capsys):
    """`tvadapt report DIR --out /dev/full` replaced the device node by a regular file (as root)."""
    line = _error(capsys, ["report", str(box), "--out", "/dev/full"])
    assert "--out /dev/full: not a regular file (a device, a pipe or a socket); tvadapt writes only regular files" in line
    assert _is_char_device("/dev/full")
    assert "is a folder, not a file" in _error(capsys, ["report", str(box), "--out", "adir.toml"])


def test_write_atomic_refuses_devices_and_folders(tmp_path):
    from tvadapt._files import write_text_atomic
    for target, why in (("/dev/full", "not a regular file"), ("/dev/null", "not a regular file"), (tmp_path, "is a folder")):
        with pytest.raises(ScenarioError, match=why):
            write_text_atomic(target, "x")
    assert _is_char_device("/dev/full") and _is_char_device("/dev/null")
    with pytest.raises(ScenarioError, match=r"cannot write: File name too long \(a file name is at most 255 bytes\)"):
        write_text_atomic(tmp_path / ("a" * 250), "x")  # its temporary's name is longer than 255 bytes
    assert os.listdir(tmp_path) == []


def test_read_only_folders(box, capsys, monkeypatch):
    assert "cannot write in /proc/1 (not writable)" in _error(capsys, ["run", "paper-single-link", *SHORT, "--out", "/proc/1/x"])
    real = os.access
    ro = str(box / "ro")
    os.mkdir(ro)
    monkeypatch.setattr(os, "access", lambda p, mode, **kw: False if str(p) == ro else real(p, mode, **kw))
    for argv in (["run", "paper-single-link", *SHORT, "--out", "ro/out"],
                 ["export", "paper-single-link", "--out", "ro"],
                 ["design", "paper-single-link", "--out", "ro/d.toml"],
                 ["report", str(box), "--out", "ro/r.html"],
                 ["sweep", "paper-single-link", "--grid", "loop.delay=0,1", "--out", "ro/s"]):
        assert f"cannot write in {ro} (not writable)" in _error(capsys, argv), argv
    assert os.listdir(ro) == []


def test_names_too_long_for_the_file_system(box, capsys):
    long = "a" * 300
    assert "--prefix: 300 bytes; at most 198" in _error(capsys, ["export", "paper-single-link", "--out", "ex", "--prefix", long])
    assert "a name of 300 bytes; the file system allows at most 255" in _error(
        capsys, ["run", "paper-single-link", *SHORT, "--out", long])
    assert "the file name is 250 bytes; at most 235" in _error(capsys, ["design", "paper-single-link", "--out", "a" * 245 + ".toml"])
    assert not Path("ex").exists()


def test_control_joints(box, capsys):
    line = _error(capsys, ["design", "paper-single-link", "--budget", "0", "--out", "d.toml", "--set", "control.joints=[3]"])
    assert "control.joints[0]: 3 is not a joint of the plant 'single-link' (its joints are 0..0, 0-based)" in line  # was IndexError
    assert "control.joints[1]: joint 1 is named twice" in _error(
        capsys, ["run", "paper-two-link", *SHORT, "--set", "control.joints=[1,1]"])
    assert "control.joints: must name at least one joint (leave it out to control every joint)" in _error(
        capsys, ["run", "paper-single-link", *SHORT, "--set", "control.joints=[]"])  # controlled every joint silently
    text = (Path(__file__).parents[1] / "src/tvadapt/scenarios/builtin/paper-single-link.toml").read_text()
    Path("empty.toml").write_text(text.replace("[control]\n", "[control]\njoints = []\n", 1))
    assert "empty.toml: control.joints: must name at least one joint" in _error(capsys, ["run", "empty.toml"])
    assert "empty.toml: control.joints: must name at least one joint" in _error(
        capsys, ["design", "empty.toml", "--budget", "0", "--out", "d.toml"])


def test_parser_limits(box, capsys):
    digits = "9" * 5000
    assert "--set loop.delay: Exceeds the limit (4300 digits) for integer string conversion: value has 5000 digits" in _error(
        capsys, ["run", "paper-single-link", "--set", f"loop.delay={digits}"])
    deep = "[" * 3000 + "]" * 3000
    assert "--set loop.delay: lists or tables nested too deeply (at most 16 levels)" in _error(
        capsys, ["run", "paper-single-link", "--set", f"loop.delay={deep}"])
    assert "nested too deeply" in _error(capsys, ["run", "paper-single-link", "--set", "loop.delay=" + "[" * 30 + "]" * 30])
    Path("deep.toml").write_text("a = " + deep + "\n")
    Path("deep2.toml").write_text("a = " + "{x=" * 3000 + "1" + "}" * 3000 + "\n")
    Path("digits.toml").write_text(f"seed = {digits}\n")
    for f in ("deep.toml", "deep2.toml"):
        for cmd in (["run", f], ["design", f, "--out", "d.toml"], ["export", f, "--out", "ex"]):
            assert f"{f}: tables or lists nested too deeply (at most 16 levels)" in _error(capsys, cmd), cmd
    assert "digits.toml: Exceeds the limit (4300 digits)" in _error(capsys, ["run", "digits.toml"])
    assert "--grid" not in _error(capsys, ["sweep", "paper-single-link", "--grid", f"loop.delay={deep}", "--out", "s"])


def test_endless_and_huge_inputs(box, capsys, monkeypatch):
    """`tvadapt run /dev/zero` read until memory ran out."""
    for cmd in (["run", "/dev/zero"], ["design", "/dev/zero", "--out", "d.toml"], ["export", "/dev/zero", "--out", "ex"]):
        assert "/dev/zero: not a regular file (a device, a pipe or a folder is not read)" in _error(capsys, cmd), cmd
    import tvadapt.scenarios._io as io
    monkeypatch.setattr(io, "MAX_BYTES", 100)
    Path("big.toml").write_text("# " + "x" * 200 + "\n")
    assert "big.toml: larger than 100 bytes (the most tvadapt reads)" in _error(capsys, ["run", "big.toml"])


def test_verify_a_rechecksummed_file_with_a_missing_or_mistyped_field(tmp_path, capsys):
    from tvadapt.scenarios import scenario
    from tvadapt.scenarios._io import with_settings
    from tvadapt.simulation._loop import simulate
    from tvadapt.simulation._result import CHECKSUM_ATTR, dataset_checksum
    ds = simulate(with_settings(scenario("paper-single-link"), {"loop.duration": 0.01, "loop.settle_time": 0.0})).to_xarray()
    good = tmp_path / "good.nc"
    ds.to_netcdf(good, engine="h5netcdf")
    assert main(["verify", str(good)]) == 0
    assert "ok: paper-single-link / taylor-adaptive, seed 0" in capsys.readouterr().out
    for key, value, want in (("seed", None, "the attribute 'seed' is missing"), ("controller", None, "'controller' is missing"),
                             ("seed", "zero", "the attribute 'seed' must be an integer, got str 'zero'"),
                             ("status", 7, "the attribute 'status' must be text, got int")):
        bad = ds.copy()
        bad.attrs = dict(ds.attrs)
        if value is None:
            del bad.attrs[key]
        else:
            bad.attrs[key] = value
        bad.attrs[CHECKSUM_ATTR] = dataset_checksum(bad)  # re-checksummed: the file is whole, its content is not
        path = tmp_path / f"{key}-{value}.nc"
        bad.to_netcdf(path, engine="h5netcdf")
        assert want in _error(capsys, ["verify", str(path)])


def test_unknown_engine_is_refused():
    from tvadapt.simulation._realtime import make_controller
    with pytest.raises(ScenarioError, match="engine: must be one of 'auto', 'compiled', 'python', got 'numba'"):
        make_controller("paper-single-link", engine="numba")
    assert make_controller("paper-single-link", engine="python").design.name == "taylor-adaptive"


def test_workers_are_capped_at_the_cores(box, capsys, monkeypatch):
    import tvadapt._resources as res
    monkeypatch.setattr(res, "cores", lambda: 2)
    assert res.cap_workers(1000) == 2 and res.cap_workers(2) == 2 and res.cap_workers(1) == 1 and res.cap_workers(None) is None
    assert "--workers 1000: capped at this machine's 2 core(s)" in capsys.readouterr().err
    main(["design", "paper-single-link", "--workers", "1000", "--out", "adir.toml"])  # capped first, then the --out refused
    err = capsys.readouterr().err
    assert "capped at this machine's 2 core(s)" in err and "is a folder, not a file" in err
    assert "--workers: must be an integer >= 1, got 0" in _error(capsys, ["design", "paper-single-link", "--workers", "0",
                                                                        "--out", "d.toml"])
    assert res.cores() >= 1


def test_long_messages_are_cut_to_one_readable_line():
    text = _one_line("a\nb" + "x" * 5000)
    assert "\n" not in text and len(text) <= 1000 and text.endswith("(5003 characters)")
    assert _one_line("short") == "short"


def test_budgets_are_bounded(box, capsys):
    """A budget of 10^7 designs or trials runs for days: refused before the work, at most tvadapt._resources.MAX_BUDGET."""
    assert "--budget: at most 100000 designs per controller, got 100001" in _error(
        capsys, ["design", "paper-single-link", "--budget", "100001", "--out", "d.toml"])
    assert "--budget: at most 100000 trials per controller, got 10000000" in _error(
        capsys, ["tune", "paper-single-link", "--budget", "10000000", "--out", "t"])


def test_argparse_errors_are_cut_too(capsys):
    """argparse's own error echoed a 5000-digit value whole: cut at 300 characters, still one line."""
    with pytest.raises(SystemExit) as exit_:
        main(["design", "paper-single-link", "--seed", "9" * 5000, "--out", "d.toml"])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and err.count("\n") == 1 and len(err) < 400 and "characters)" in err, err
