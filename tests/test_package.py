"""The package a user installs: ``python -m build`` gives a wheel and an sdist that ``twine check`` passes, and the
wheel, installed into a fresh virtual environment outside the checkout, runs a built-in scenario and
``tvadapt scenario show`` with nothing from the repository.

Offline and fast: the build runs without isolation on this interpreter's setuptools (the ``test`` extra has it), the
wheel is installed with ``--no-deps`` and the environment sees the running interpreter's site-packages (numpy and the
rest) through a ``.pth`` line, which adds the directory but runs none of its ``.pth`` files, so the checkout's
editable install is not visible there. The installed ``tvadapt`` must be the wheel's: the test asserts its path.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def dist(tmp_path_factory):
    pytest.importorskip("build")
    src = tmp_path_factory.mktemp("source")
    # a copy of what the sdist is built from, so that the build's scratch (build/, *.egg-info) stays out of the checkout
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy2(ROOT / name, src / name)
    shutil.copytree(ROOT / "src", src / "src", ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
    out = tmp_path_factory.mktemp("dist")
    subprocess.run([sys.executable, "-m", "build", "--no-isolation", "--outdir", str(out), str(src)],
                   check=True, capture_output=True, text=True)
    return out


def test_wheel_and_sdist_pass_twine_check(dist):
    pytest.importorskip("twine")
    wheels, sdists = sorted(dist.glob("*.whl")), sorted(dist.glob("*.tar.gz"))
    assert len(wheels) == 1 and len(sdists) == 1
    got = subprocess.run([sys.executable, "-m", "twine", "check", "--strict", str(wheels[0]), str(sdists[0])],
                         capture_output=True, text=True)
    assert got.returncode == 0, got.stdout + got.stderr
    names = zipfile.ZipFile(wheels[0]).namelist()
    # the data a run needs ships in the wheel: the built-in scenarios, the models' assets, the type marker
    assert "tvadapt/scenarios/builtin/paper-single-link.toml" in names
    assert "tvadapt/assets/two-link.urdf" in names and "tvadapt/py.typed" in names


def test_installed_wheel_runs_outside_the_checkout(dist, tmp_path):
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=False)
    py = env_dir / "bin" / "python"
    purelib = Path(subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                                  check=True, capture_output=True, text=True).stdout.strip())
    (purelib / "zz_shared.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")  # numpy & co., after the wheel
    subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps", "--no-index", "-q",
                    str(next(dist.glob("*.whl")))], check=True, capture_output=True, text=True)
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env.update(TVADAPT_CACHE_DIR=str(tmp_path / "cache"), TVADAPT_NO_COMPILE="1")
    where = subprocess.run([str(py), "-c", "import tvadapt; print(tvadapt.__file__)"], cwd=work, env=env,
                           check=True, capture_output=True, text=True).stdout.strip()
    assert Path(where).is_relative_to(purelib), where  # the wheel's copy, not the checkout's
    tvadapt_cli = env_dir / "bin" / "tvadapt"  # the console script the wheel installs
    shown = subprocess.run([str(tvadapt_cli), "scenario", "show", "paper-single-link"], cwd=work, env=env,
                           check=True, capture_output=True, text=True).stdout
    assert 'name = "paper-single-link"' in shown
    (work / "my.toml").write_text(shown)
    ran = subprocess.run([str(tvadapt_cli), "run", "my.toml", "--set", "loop.duration=0.2", "--set", "loop.settle_time=0.1"],
                         cwd=work, env=env, capture_output=True, text=True)
    assert ran.returncode == 0, ran.stderr
    assert "peak err" in ran.stdout and " ok " in ran.stdout  # the short table
