"""tvadapt sweep across real processes: SIGKILLed drivers, and a real Dask scheduler and worker on loopback."""

import io
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import tvadapt
from tvadapt.experiments.sweep._driver import read_table

SETTINGS = ["--set", "loop.duration=0.15", "--set", "loop.settle_time=0.05"]
# 40 runs of about 0.07 s: a few seconds uninterrupted on 2 workers, so kills land at every stage
GRID = ["--grid", "control.gains.Lambda=10,20,30,40,50,60,70,80,90,100", "--grid", "control.gains.eps=0.05,0.1",
        "--controller", "taylor-adaptive,slotine-li"]


def _cli(out):
    return [sys.executable, "-m", "tvadapt._cli", "sweep", "paper-two-link", *SETTINGS, *GRID, "--workers", "2",
            "--no-figures", "--out", str(out)]


def _group_alive(pgid: int) -> list[int]:
    """Pids of live (not zombie) processes in process group ``pgid``."""
    alive = []
    for p in Path("/proc").iterdir():
        if not p.name.isdigit():
            continue
        try:
            stat = (p / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rfind(")") + 2:].split()
        if fields[0] != "Z" and int(fields[2]) == pgid:
            alive.append(int(p.name))
    return alive


def _rows(table: Path) -> list[str]:
    return table.read_text().splitlines()[1:] if table.exists() else []


def test_sweep_killed_at_random_moments_finishes_with_every_run_once(tmp_path):
    out, ref = tmp_path / "killed", tmp_path / "ref"
    subprocess.run(_cli(ref), check=True, capture_output=True, timeout=120)
    expected = sorted(_rows(ref / "runs.csv"))
    assert len(expected) == 40
    rng = np.random.default_rng(7)
    table = out / "runs.csv"
    kills, mid = 0, 0
    while kills < 10:
        before = len(_rows(table))
        proc = subprocess.Popen(_cli(out), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        if kills % 2 == 0:  # anywhere in start-up: imports, manifest, table creation or recovery, first runs
            time.sleep(rng.uniform(0.0, 1.5))
        else:  # while rows are being written: after 1 to 4 more rows, plus up to 10 ms (a row's fsync takes ms),
            # so the kill lands mid-sweep whether a run takes 100 ms (Python loop) or 1 ms (compiled)
            target = before + rng.integers(1, 5)
            while len(_rows(table)) < target and proc.poll() is None:
                time.sleep(0.001)
            time.sleep(rng.uniform(0.0, 0.01))
        if proc.poll() is not None:  # it finished first: start again from scratch so the kills keep landing
            assert proc.returncode == 0
            for f in out.iterdir():
                f.unlink()
            continue
        os.kill(proc.pid, signal.SIGKILL)  # the driver only: its workers must notice and exit
        proc.wait()
        kills += 1
        after = len(_rows(table))
        mid += 0 < after - before and after < 40
        deadline = time.monotonic() + 5
        while _group_alive(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        left = _group_alive(proc.pid)
        for pid in left:  # clean up before failing
            os.kill(pid, signal.SIGKILL)
        assert not left, "pool workers outlived their killed driver"
    assert mid >= 3, f"only {mid} of {kills} kills landed while rows were being written"
    done = subprocess.run(_cli(out), capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    rows = _rows(table)
    assert sorted(rows) == expected  # every run exactly once, every row whole and bitwise as uninterrupted
    assert len({r.split(",")[0] for r in rows}) == 40
    assert len(read_table(out)) == 40  # checksums verified


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def dask_cluster(tmp_path):
    pytest.importorskip("distributed")
    dask = Path(sys.executable).parent / "dask"
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    logs = [open(tmp_path / n, "w") for n in ("scheduler.log", "worker.log")]
    procs = [subprocess.Popen([str(dask), "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                              stdout=logs[0], stderr=subprocess.STDOUT, start_new_session=True, cwd=tmp_path)]
    try:
        procs.append(subprocess.Popen([str(dask), "worker", address, "--nworkers", "1", "--nthreads", "1", "--no-dashboard",
                                       "--host", "127.0.0.1", "--local-directory", str(tmp_path / "dask-worker")],
                                      stdout=logs[1], stderr=subprocess.STDOUT, start_new_session=True, cwd=tmp_path))
        import distributed
        with distributed.Client(address, timeout="30s") as c:
            c.wait_for_workers(1, timeout=60)
        yield address
    finally:
        for p in reversed(procs):
            try:
                os.killpg(p.pid, signal.SIGTERM)
                p.wait(timeout=10)
            except (ProcessLookupError, subprocess.TimeoutExpired):
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()
        for f in logs:
            f.close()


def test_dask_cluster_sweep_equals_local(tmp_path, dask_cluster):
    kw = dict(grid={"control.gains.Lambda": [20.0, 50.0]}, random={"control.gains.eps": (0.05, 0.2)}, samples=2,
              controllers=["taylor-adaptive", "robust"], settings={"loop.duration": 0.2, "loop.settle_time": 0.1},
              figures=False, log=io.StringIO())
    local = tvadapt.sweep("paper-two-link", out=tmp_path / "local", workers=2, **kw)
    log = io.StringIO()
    remote = tvadapt.sweep("paper-two-link", out=tmp_path / "dask", scheduler=dask_cluster, **{**kw, "log": log})
    assert f"on Dask cluster {dask_cluster}" in log.getvalue()
    assert len(remote) == 8 and (remote["status"] == "ok").all()
    assert remote.equals(local)

    def lines(d):
        return sorted((d / "runs.csv").read_text().splitlines())
    assert lines(tmp_path / "dask") == lines(tmp_path / "local")
