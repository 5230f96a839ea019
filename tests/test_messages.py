"""What tvadapt tells a user, and the files it leaves: honest messages (issue 27, item 5).

- a cache load says nothing about compiling; a compile says so (engine/_notice.py);
- ``tvadapt list``, ``tvadapt scenario show`` and ``--help`` compile nothing and import no numba;
- files tvadapt writes get the user's umask, as any file ``open`` creates (not mkstemp's 0o600);
- the Makefile's set-up says what it does before the minute of pip.
"""

from __future__ import annotations

import io
import os
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tvadapt._files import file_mode, write_atomic, write_text_atomic
from tvadapt.engine import _notice as notice

ROOT = Path(__file__).resolve().parents[1]


def _wait_for(stream: io.StringIO, timeout: float = 60.0) -> None:
    """Until ``stream`` holds some text (the notice's timer thread wrote its line), at most ``timeout`` s."""
    end = time.monotonic() + timeout
    while not stream.getvalue() and time.monotonic() < end:
        time.sleep(0.01)


def test_a_cache_load_says_nothing(tmp_path, monkeypatch):
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    monkeypatch.setattr(notice, "AFTER", -1.0)  # every block "lasts longer" than the threshold
    monkeypatch.delenv("TVADAPT_QUIET", raising=False)
    (tmp_path / "__pycache__").mkdir()
    (tmp_path / "__pycache__" / "m.c_f-1.py311.nbi").write_text("index")
    with notice.compiling("the model 'x'", tmp_path, fresh=False):
        pass  # a load: numba reads the cache, writes nothing
    assert err.getvalue() == ""


def test_a_load_that_compiled_again_says_so_afterwards(tmp_path, monkeypatch):
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    monkeypatch.setattr(notice, "AFTER", -1.0)
    monkeypatch.delenv("TVADAPT_QUIET", raising=False)
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    old = cache / "m.c_f-1.py311.nbi"
    old.write_text("index")
    os.utime(old, (1e9, 1e9))  # written long ago
    with notice.compiling("the model 'x'", tmp_path, fresh=False):
        (cache / "m.c_f-1.py311.1.nbc").write_bytes(b"code")  # numba found it stale: compiled and wrote it again
    text = err.getvalue()
    assert text.startswith("tvadapt: compiled the model 'x' again (its cache in ") and "out of date" in text
    assert text.count("\n") == 1 and "compiling" not in text


def test_a_compile_says_so_while_it_lasts(tmp_path, monkeypatch):
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    monkeypatch.setattr(notice, "AFTER", 0.0)
    monkeypatch.delenv("TVADAPT_QUIET", raising=False)
    with notice.compiling("the model 'x'", tmp_path, fresh=True):
        _wait_for(err)  # the line is written while the compile runs, not after
        assert err.getvalue() == f"tvadapt: compiling the model 'x' (first use; cached in {tmp_path}) ..."
    assert err.getvalue().endswith(" s\n") and err.getvalue().count("\n") == 1


def test_quiet_silences_the_compile_line(tmp_path, monkeypatch):
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    monkeypatch.setattr(notice, "AFTER", -1.0)
    monkeypatch.setenv("TVADAPT_QUIET", "1")
    with notice.compiling("the model 'x'", tmp_path, fresh=True):
        pass
    assert err.getvalue() == ""


CHECK = """
import sys
from tvadapt._cli import main
try:
    code = main(sys.argv[1:])
except SystemExit as exc:  # --help exits
    code = exc.code
heavy = sorted(m for m in ("numba", "llvmlite", "sympy", "xarray", "matplotlib", "scipy") if m in sys.modules)
print("HEAVY:" + ",".join(heavy))
sys.exit(code)
"""


@pytest.mark.parametrize("argv", [["list"], ["scenario", "show", "panda-pick-place"], ["--help"], ["run", "--help"]])
def test_list_show_and_help_compile_nothing(tmp_path, argv):
    """With an empty cache: nothing written to it, nothing said on stderr, numba (and the other heavy modules) never
    imported."""
    cache = tmp_path / "cache"
    env = dict(os.environ, TVADAPT_CACHE_DIR=str(cache))
    env.pop("TVADAPT_QUIET", None)
    p = subprocess.run([sys.executable, "-c", CHECK, *argv], capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 0, p.stderr
    assert p.stderr == ""
    assert p.stdout.rstrip().splitlines()[-1] == "HEAVY:"
    assert not cache.exists() or not any(cache.rglob("*"))
    if argv == ["list"]:
        assert "panda-pick-place " in p.stdout and "taylor-adaptive " in p.stdout


def test_list_prints_each_scenarios_description():
    """The description read from each file's text is the one the validated scenario has."""
    import tvadapt
    from tvadapt._cli import main
    out = io.StringIO()
    sys_stdout, sys.stdout = sys.stdout, out
    try:
        assert main(["list"]) == 0
    finally:
        sys.stdout = sys_stdout
    lines = out.getvalue().splitlines()
    for name in ("paper-single-link", "filling-arm"):
        line = next(x for x in lines if x.split()[:1] == [name])
        assert line.split(None, 1)[1] == tvadapt.scenario(name).description.strip()


def test_a_warm_run_says_nothing_about_compiling(tmp_path):
    """Run twice with the session's cache (the second run is warm whatever the first found): no word of compiling."""
    env = dict(os.environ)
    env.pop("TVADAPT_QUIET", None)
    cmd = [sys.executable, "-m", "tvadapt._cli", "run", "paper-single-link", "--controller", "pd-ff",
           "--set", "loop.duration=0.02", "--set", "loop.settle_time=0"]
    subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert p.returncode == 0, p.stderr
    assert "compil" not in p.stderr, p.stderr


@pytest.mark.parametrize("mask", [0o022, 0o027, 0o002])
def test_files_are_written_with_the_users_umask(tmp_path, mask):
    """The mode of a written file is the mode ``open`` gives a new file under the same umask (the reference), and
    the write stays atomic (the temporary file is gone)."""
    old = os.umask(mask)
    try:
        assert file_mode() == 0o666 & ~mask
        reference = tmp_path / "by-open.txt"
        with open(reference, "w") as fh:
            fh.write("x")
        a = write_text_atomic(tmp_path / "a.json", "{}\n")
        b = write_atomic(tmp_path / "sub" / "b.bin", lambda tmp: Path(tmp).write_bytes(b"\0"))
    finally:
        os.umask(old)
    want = stat.S_IMODE(reference.stat().st_mode)
    assert want == 0o666 & ~mask
    assert stat.S_IMODE(a.stat().st_mode) == want and stat.S_IMODE(b.stat().st_mode) == want
    assert a.read_text() == "{}\n"
    assert sorted(p.name for p in tmp_path.rglob(".*.tmp")) == []


def test_an_overwritten_file_gets_the_mode_too(tmp_path):
    """A file of mode 0o600 (as tvadapt wrote them before) rewritten: the new file has the user's mode."""
    path = tmp_path / "metrics.json"
    path.write_text("old")
    os.chmod(path, 0o600)
    old = os.umask(0o022)
    try:
        write_text_atomic(path, "new")
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644 and path.read_text() == "new"


def test_the_makefile_says_what_its_set_up_does():
    """make's set-up (a dry run into a fresh folder) prints a line before pip, and pip's own progress is not hidden."""
    p = subprocess.run(["make", "-n", "-C", str(ROOT), "VENV=/nonexistent/venv", "/nonexistent/venv/.tvadapt-installed"],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    install = next(i for i, x in enumerate(lines) if "pip install" in x and "-e" in x)
    assert "--quiet" not in lines[install] and " -q " not in lines[install]
    assert any(x.startswith("echo") and "about a minute" in x for x in lines[:install])
