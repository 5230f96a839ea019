"""Durable results: checksummed, refused when damaged, bitwise reproducible, and a killed reproduce resumes."""

import json
import os
import random
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import tvadapt
from conftest import shortened
from tvadapt._errors import ScenarioError
from tvadapt.simulation._result import CHECKSUM_ATTR, DATA_CHECKSUM_ATTR, load_result, open_result


def run_cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "tvadapt._cli", *args], capture_output=True, text=True, **kw)


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    r = tvadapt.simulate(shortened("paper-two-link", duration=0.2))
    path = r.to_netcdf(tmp_path_factory.mktemp("nc") / "result.nc")
    return r, path


def test_result_records_checksum_and_versions(saved):
    r, path = saved
    a = open_result(path).attrs
    import h5netcdf
    import numpy
    import xarray
    assert a["numpy_version"] == numpy.__version__ and a["xarray_version"] == xarray.__version__
    assert a["h5netcdf_version"] == h5netcdf.__version__
    assert a["python_version"] == ".".join(map(str, sys.version_info[:3]))
    assert a["seed"] == 0 and "seed = 0" in a["scenario_toml"]
    assert len(a[CHECKSUM_ATTR]) == 64 and len(a[DATA_CHECKSUM_ATTR]) == 64
    back = load_result(path)  # a Result again, with the stored scenario's design
    np.testing.assert_array_equal(back.theta, r.theta)
    assert back.metrics() == r.metrics()


def test_flipped_byte_in_the_data_is_refused(saved, tmp_path):
    r, path = saved
    raw = bytearray(path.read_bytes())
    at = raw.find(np.ascontiguousarray(r.q).tobytes()[8:40])  # q's stored bytes (contiguous, uncompressed)
    assert at > 0
    raw[at + 5] ^= 0x01
    bad = tmp_path / "bad.nc"
    bad.write_bytes(bytes(raw))
    with pytest.raises(ScenarioError, match=r"bad\.nc: checksum mismatch"):
        open_result(bad)
    p = run_cli("verify", str(bad))
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "checksum mismatch" in p.stderr and "Traceback" not in p.stderr


def test_any_flipped_byte_is_refused_or_harmless(saved, tmp_path):
    """A flip anywhere: refused with one line, or (a flip in unused padding) the same contents read back."""
    r, path = saved
    raw = path.read_bytes()
    rng = random.Random(5)
    refused = 0
    for i in range(20):
        b = bytearray(raw)
        b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
        f = tmp_path / f"f{i}.nc"
        f.write_bytes(bytes(b))
        try:
            back = open_result(f)
        except ScenarioError as exc:
            assert "\n" not in str(exc) and str(f) in str(exc)
            refused += 1
            continue
        np.testing.assert_array_equal(back["q"].values, r.q)
        np.testing.assert_array_equal(back["theta"].values, r.theta)
    assert refused > 0


def test_truncated_and_foreign_files_are_refused(saved, tmp_path):
    r, path = saved
    cut = tmp_path / "cut.nc"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.raises(ScenarioError, match="not a readable result file"):
        open_result(cut)
    ds = open_result(path)
    del ds.attrs[CHECKSUM_ATTR]
    foreign = tmp_path / "foreign.nc"
    ds.to_netcdf(foreign, engine="h5netcdf")
    with pytest.raises(ScenarioError, match="not a tvadapt result file"):
        open_result(foreign)
    ds = open_result(path)
    ds.attrs["scenario_toml"] = ds.attrs["scenario_toml"].replace("seed = 0", "seed = 1")  # an edited scenario
    edited = tmp_path / "edited.nc"
    ds.to_netcdf(edited, engine="h5netcdf")
    with pytest.raises(ScenarioError, match="checksum mismatch"):
        open_result(edited)


def test_every_writer_is_atomic():
    """Audit: the package writes files only through write_atomic (grep guard on the source)."""
    import pathlib
    import re
    src = pathlib.Path(tvadapt.__file__).parent
    pattern = re.compile(r"\.write_text\(|\.write_bytes\(|open\([^)]*[\"'][wa]b?[\"']|savefig\(|(?<!result)\.to_netcdf\(")
    # the writers that are durable another way: the sweep's table is an append-only log (one
    # whole line per run, flush + fsync, a CRC per line, a torn last line dropped on open), and
    # its .lock file and the engine's compile locks are empty (held with flock, never read)
    other_durable = {("_table.py", 'open(self.path, "a", encoding="utf-8", newline="")'), ("_driver.py", 'open(out / ".lock", "w")'),
                     ("_build.py", 'with open(path, "a") as fh:')}
    hits = []
    for p in src.rglob("*.py"):
        for i, line in enumerate(p.read_text().splitlines(), 1):
            if pattern.search(line) and "tmp" not in line and "def to_netcdf" not in line:
                if not any(p.name == f and snippet in line for f, snippet in other_durable):
                    hits.append(f"{p.name}:{i}: {line.strip()}")
    assert not hits, hits


FAULTY = ["loop.position_noise=1e-4", "loop.dropout_probability=0.05", "loop.spike_probability=0.01", "loop.spike_size=0.01"]


@pytest.mark.parametrize("faults", [False, True], ids=["ideal", "seeded-faults"])
# seeded faults: the declared c_r is exceeded, and the run says so
@pytest.mark.filterwarnings("ignore::tvadapt._errors.BoundExceededWarning")
def test_same_scenario_and_seed_is_bitwise_identical_across_processes(tmp_path, faults):
    """Another process, same scenario and seed: the same bits (data checksum and every array);
    with seeded random faults too, and another seed then gives other bits."""
    import dataclasses
    if faults and "position_noise" not in {f.name for f in dataclasses.fields(tvadapt.scenarios._schema.Loop)}:
        pytest.skip("this schema has no random fault keys")
    settings = ["loop.duration=0.2", "loop.settle_time=0.1", "seed=7"] + (FAULTY if faults else [])
    code = ("import sys, tvadapt; from tvadapt.scenarios._io import with_settings; "
            f"sc = with_settings(tvadapt.scenario('paper-two-link'), {settings!r}); "
            "tvadapt.simulate(sc).to_netcdf(sys.argv[1])")
    p = subprocess.run([sys.executable, "-c", code, str(tmp_path / "a.nc")], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    from tvadapt.scenarios._io import with_settings
    sc = with_settings(tvadapt.scenario("paper-two-link"), settings)
    b = tvadapt.simulate(sc).to_netcdf(tmp_path / "b.nc")
    a, b = open_result(tmp_path / "a.nc"), open_result(b)
    assert a.attrs[DATA_CHECKSUM_ATTR] == b.attrs[DATA_CHECKSUM_ATTR]
    assert a.attrs["seed"] == 7
    for k in a.data_vars:
        np.testing.assert_array_equal(a[k].values, b[k].values)
    if faults:
        other = tvadapt.simulate(with_settings(sc, ["seed=8"]))
        assert not np.array_equal(other.q_meas, a["q_meas"].values)


KILL_ARGS = ["reproduce", "--only", "paper-single-link", "--only", "paper-two-link", "--workers", "1",
             "--set", "loop.duration=0.3", "--set", "loop.settle_time=0.1"]
KILL_RUNS = 2 * len(tvadapt.CONTROLLER_NAMES)  # two scenarios, every controller


def _check_whole(out):
    """Every file present reads back whole."""
    for f in out.rglob("*"):
        if f.is_dir() or f.name.endswith(".tmp"):
            continue  # a temporary of a killed write; nothing reads it, reproduce removes it
        if f.suffix == ".nc":
            open_result(f)
        elif f.suffix == ".json":
            json.loads(f.read_text())
        elif f.suffix == ".md":
            assert f.read_text().endswith("\n")
        else:
            raise AssertionError(f"unexpected file {f}")


def _kill_moment(proc, out, rng, mode):
    """Wait for a random moment of the work: right after the n-th new result file, or in the middle
    of a write (a temporary present), or a random time; the runs are too quick to hit by time alone."""
    start = len(list(out.glob("runs/*/result.nc")))
    target = start + rng.randint(0, 2)
    delay = rng.uniform(0.0, 0.3)
    deadline = time.monotonic() + 60
    while proc.poll() is None and time.monotonic() < deadline:
        if mode == "mid-write" and list(out.rglob(".*.tmp")):
            return
        if mode == "after-results" and len(list(out.glob("runs/*/result.nc"))) >= target:
            time.sleep(delay)
            return
        if mode == "random-time":
            time.sleep(rng.uniform(0.5, 2.5))
            return
        time.sleep(0.005)


def test_sigkill_at_random_moments_then_resume(tmp_path):
    """Kill `reproduce` (its whole process group) with SIGKILL 10 times at random moments (after a
    random number of new results, in the middle of a write, or at a random time); every file present
    is whole after each kill; a final rerun completes with each run once and the same bits as an
    uninterrupted run."""
    ref = tmp_path / "ref"
    p = run_cli(*KILL_ARGS, "--out", str(ref))  # also compiles the loop into numba's cache if it is cold (docs/engine.md)
    assert p.returncode == 0, p.stderr
    out = tmp_path / "killed"
    out.mkdir()
    rng = random.Random(11)
    saved_after_kill, killed = [], 0
    for i in range(10):
        proc = subprocess.Popen([sys.executable, "-m", "tvadapt._cli", *KILL_ARGS, "--out", str(out)],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        _kill_moment(proc, out, rng, ("after-results", "mid-write", "random-time")[i % 3])
        try:
            os.killpg(proc.pid, signal.SIGKILL)
            killed += 1
        except ProcessLookupError:  # it had finished
            pass
        proc.wait()
        _check_whole(out)
        saved_after_kill.append(len(list(out.glob("runs/*/result.nc"))))
    assert killed >= 10 or saved_after_kill[-1] == KILL_RUNS, (killed, saved_after_kill)
    assert sum(0 < k < KILL_RUNS for k in saved_after_kill) >= 3, saved_after_kill  # kills landed mid-way
    p = run_cli(*KILL_ARGS, "--out", str(out))
    assert p.returncode == 0, p.stderr
    _check_whole(out)
    assert not list(out.rglob("*.tmp"))
    runs = sorted(d.name for d in (out / "runs").iterdir())
    assert runs == sorted(d.name for d in (ref / "runs").iterdir()) and len(runs) == KILL_RUNS
    for name in runs:
        assert sorted(f.name for f in (out / "runs" / name).iterdir()) == ["metrics.json", "result.nc"]
        a, b = open_result(out / "runs" / name / "result.nc"), open_result(ref / "runs" / name / "result.nc")
        assert a.attrs[DATA_CHECKSUM_ATTR] == b.attrs[DATA_CHECKSUM_ATTR]
        assert (out / "runs" / name / "metrics.json").read_text() == (ref / "runs" / name / "metrics.json").read_text()


def test_resume_redoes_a_damaged_or_different_run(tmp_path):
    import io

    from tvadapt.experiments._reproduce import reproduce
    kw = dict(workers=1, log=io.StringIO(), settings=["loop.duration=0.1", "loop.settle_time=0.05"], only=["paper-single-link"])
    reproduce(tmp_path, **kw)
    f = tmp_path / "runs" / "paper-single-link__robust" / "result.nc"
    raw = bytearray(f.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    f.write_bytes(bytes(raw))
    (tmp_path / "runs" / "paper-single-link__pd-ff" / "metrics.json").unlink()
    log = io.StringIO()
    reproduce(tmp_path, **{**kw, "log": log})
    lines = log.getvalue().splitlines()
    n = len(tvadapt.CONTROLLER_NAMES)  # every run but the damaged one is skipped (the flip may land in padding: all)
    assert sum("already saved, skipped" in x for x in lines) in (n - 2, n - 1)
    assert not any("robust" in x and "skipped" in x for x in lines) or open_result(f)
    assert (tmp_path / "runs" / "paper-single-link__pd-ff" / "metrics.json").exists()
    open_result(f)
    log = io.StringIO()
    reproduce(tmp_path, **{**kw, "log": log, "settings": ["loop.duration=0.12", "loop.settle_time=0.05"]})
    assert "skipped" not in log.getvalue()  # other settings: every run is redone
