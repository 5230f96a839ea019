"""What a user waits for before the first number: each case in a new process, wall time to the printed metrics.

    .venv/bin/python benchmarks/bench_coldstart.py            (every case; about two minutes)

Cases, in order, all sharing one fresh cache directory (``TVADAPT_CACHE_DIR``, and numba's cache beside the
generated files in it), so that each case sees what the ones before it left:

1. the one-time cost: ``tvadapt run paper-single-link`` with the cache empty (compiles tvadapt's kernel and
   the single-link model; target <= 30 s, and a line on stderr saying what compiles and that it happens once);
2. with that cache, each <= 5 s: a new model pair (``tvadapt run paper-two-link``: the two-link plant model is
   new), ``tvadapt run filling-arm`` (a model derived from its Lagrangian, derivation included), the README's
   Lagrangian example (a model nobody compiled before) and a first ``make_controller(...).step(...)``;
3. warm, everything cached: ``tvadapt run paper-single-link`` again (<= 2 s).

Times include the interpreter's start and ``import tvadapt``. Nothing is asserted: each line says met or
NOT MET beside its number. The machine's load is printed before and after (time it on a quiet machine).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BIN = Path(sys.executable).parent
LAGRANGIAN = """
import sympy as sp
import tvadapt
from tvadapt.models import lagrangian_model
from tvadapt.scenarios import scenario_for
q, dq, J, mc = sp.symbols("q dq J mc")
lagrangian_model("bench-pendulum-{tag}", q=[q], dq=[dq], T=J * dq**2 / 2, V=-9.81 * mc * sp.cos(q),
                 parameters=[J, mc], time_varying=[J])
J_true = {{"offset": 0.5, "ramps": [{{"start": 1.0, "duration": 1.0, "change": 0.3}}]}}
sc = scenario_for("bench-pendulum-{tag}", parameters={{"J": J_true, "mc": 1.0}}, nominal={{"J": 0.6, "mc": 0.9}},
                  desired=[{{"amplitude": [0.5], "frequency": [0.5]}}], order={{"J": 2}}, w0=50.0, duration=3.0)
print(tvadapt.simulate(sc).metrics()["peak_error_settled"])
"""
STEP = ("import numpy as np, tvadapt; c = tvadapt.make_controller('paper-two-link'); "
        "print(c.compiled, c.step(0.0, np.zeros(2), np.array([1.57, 0.0])))")


def timed(cmd: list[str], env: dict) -> tuple[float, str, str]:
    t = time.perf_counter()
    res = subprocess.run(cmd, env=env, capture_output=True, text=True)
    dt = time.perf_counter() - t
    if res.returncode != 0:
        raise SystemExit(f"{' '.join(cmd[:3])}... failed (rc {res.returncode}):\n{res.stderr[-2000:]}")
    return dt, res.stdout, res.stderr


def compile_lines(stderr: str) -> list[str]:
    return [line.strip() for line in stderr.splitlines() if "compiling" in line]


def main() -> None:
    load0 = os.getloadavg()
    print(f"{os.cpu_count()} cores; load average {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f} before")
    tvadapt = str(BIN / "tvadapt")
    py = sys.executable
    tag = f"{os.getpid()}-{int(time.time())}"
    rows = []
    with tempfile.TemporaryDirectory() as d:
        env = dict(os.environ, TVADAPT_CACHE_DIR=d)
        env.pop("TVADAPT_QUIET", None)
        env.pop("NUMBA_CACHE_DIR", None)  # numba's cache beside the generated files, in d
        # Python's bytecode cached as `make` caches it (under the venv), whatever this environment says: where
        # PYTHONDONTWRITEBYTECODE is set, every process compiles NumPy's and SciPy's sources again (the warm run 2.9 s
        # instead of 1.1 s here), which is the environment's cost, not tvadapt's
        env["PYTHONDONTWRITEBYTECODE"] = ""
        env.setdefault("PYTHONPYCACHEPREFIX", str(BIN.parent / "pycache"))
        cases = [
            ("first run, empty cache: tvadapt run paper-single-link", [tvadapt, "run", "paper-single-link"], 30.0),
            ("new model pair: tvadapt run paper-two-link", [tvadapt, "run", "paper-two-link"], 5.0),
            ("derived model: tvadapt run filling-arm", [tvadapt, "run", "filling-arm"], 5.0),
            ("the README's Lagrangian example (a new model)", [py, "-c", LAGRANGIAN.format(tag=tag)], 5.0),
            ("first make_controller(...).step(...)", [py, "-c", STEP], 5.0),
            ("warm: tvadapt run paper-single-link", [tvadapt, "run", "paper-single-link"], 2.0),
        ]
        for label, cmd, target in cases:
            dt, out, err = timed(cmd, env)
            rows.append((label, dt, target))
            print(f"  {label}: {dt:.1f} s (target <= {target:.0f} s) {'met' if dt <= target else 'NOT MET'}")
            for line in compile_lines(err):
                print(f"      stderr: {line}")
    load1 = os.getloadavg()
    print(f"load average {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f} after")
    print(f"all targets met: {all(dt <= target for _, dt, target in rows)}")


if __name__ == "__main__":
    main()
