"""Instruction counts of the benchmark's regions under callgrind: a measure the machine's load does not move.

    .venv/bin/python benchmarks/instructions.py                 (about 15-25 min of valgrind on the 2-core machine)
    .venv/bin/python benchmarks/instructions.py --only step     (one region)
    .venv/bin/python benchmarks/instructions.py --keep DIR      (keep callgrind's files there and print each region's
                                                                 20 costliest functions, callgrind_annotate)
    PYTHONPATH=<other checkout>/src .venv/bin/python benchmarks/instructions.py   (the same regions on other code)

Each region runs in its own ``valgrind --tool=callgrind`` process with instrumentation off until the
region starts (a three-line C helper, compiled here with ``cc`` against valgrind's ``callgrind.h``,
switches it on and off around the region, after a warm-up call so nothing is compiled inside it):

* ``simulate``: one 20 s ``paper-two-link-ideal`` run with the hand-made gains the independent loop reads
  (``scenarios/builtin/hand-made/``), ``tvadapt.simulate`` (the compiled engine, warm);
* ``hand``: the independent numba loop (``independent_loop.py``, no tvadapt code) on the same problem;
* ``step``: the 5000 measurements of that run replayed through ``make_controller(...).step`` from Python;
* ``hand-law``: the independent loop's law alone over the 10000 states of its own 20 s run (``_law_only``), the
  reference of tvadapt's law stage (the law's C function in ``simulate``'s breakdown, ``--keep``).

Wall time also depends on how the instructions run (cache misses, reference-count atomics, branch
mispredictions): these counts tell whether a change removed work, ``bench_loop.py`` what it costs.
Needs valgrind (with its headers) and a C compiler; prints a note and exits otherwise.
"""

from __future__ import annotations

import ctypes
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HELPER = r"""
#include <valgrind/callgrind.h>
void cg_start(void) { CALLGRIND_ZERO_STATS; CALLGRIND_START_INSTRUMENTATION; CALLGRIND_TOGGLE_COLLECT; }
void cg_stop(void) { CALLGRIND_TOGGLE_COLLECT; CALLGRIND_DUMP_STATS; CALLGRIND_STOP_INSTRUMENTATION; }
"""
REGIONS = ("simulate", "hand", "step", "hand-law")


def child(region: str, helper: str) -> None:
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import bench_loop as B

    import tvadapt
    lib = ctypes.CDLL(helper)
    sc = B.ten_seconds("paper-two-link")
    ref = tvadapt.simulate(sc)
    if region == "simulate":
        # 20 s, the independent loop's problem: the hand-made gains it reads (the built-in carries a design)
        sc = tvadapt.scenario(B.independent_loop.DEFAULT_TOML)

        def f():
            tvadapt.simulate(sc)
    elif region == "hand":  # the independent numba loop (benchmarks/independent_loop.py, no tvadapt code)
        def f():
            B.independent_loop.run(20.0)
    elif region == "hand-law":  # its law alone, on the states of its own closed loop (as its stage_times replays them)
        H = B.independent_loop
        c = H._cfg(H.DEFAULT_TOML)
        N = int(round(20.0 / c["Ts"]))
        log = np.empty((N, len(H.COLS)))
        H._kernel(c, N, log)
        qs, dqs, taus = np.ascontiguousarray(log[:, 1]), np.ascontiguousarray(log[:, 3]), np.empty(N)

        def f():
            H._law_only(N, qs, dqs, c["Ts"], c["nint"], c["p"], c["r"], c["theta0"], c["grp"], c["gamma"], c["centre"],
                        c["half"], c["ctl"], c["lim"][0], taus)
    else:
        ctrl = tvadapt.make_controller("paper-two-link")
        T, Q, DQ = ref.t, ref.q_meas, ref.dq_meas

        def f():
            ctrl.reset()
            for k in range(T.shape[0]):
                ctrl.step(T[k], Q[k], DQ[k])
    f()
    lib.cg_start()
    f()
    lib.cg_stop()


def main() -> None:
    if len(sys.argv) == 4 and sys.argv[1] == "--child":
        child(sys.argv[2], sys.argv[3])
        return
    only = sys.argv[sys.argv.index("--only") + 1].split(",") if "--only" in sys.argv else list(REGIONS)
    cc = shutil.which("cc") or shutil.which("gcc")
    if not (shutil.which("valgrind") and cc and Path("/usr/include/valgrind/callgrind.h").exists()):
        print("instructions.py: needs valgrind (with /usr/include/valgrind/callgrind.h) and a C compiler; not run")
        return
    import tvadapt
    print(f"tvadapt from {Path(tvadapt.__file__).parent}; regions: {', '.join(only)} (instructions executed, callgrind Ir)")
    counts = {}
    keep = Path(sys.argv[sys.argv.index("--keep") + 1]) if "--keep" in sys.argv else None
    with tempfile.TemporaryDirectory() as d:
        src = Path(d) / "cg.c"
        src.write_text(HELPER)
        helper = str(Path(d) / "libcg.so")
        subprocess.run([cc, "-O2", "-shared", "-fPIC", "-o", helper, str(src)], check=True)
        for region in only:
            out = Path(d) / f"cg.{region}.out"
            cmd = ["valgrind", "--tool=callgrind", "--instr-atstart=no", "--collect-atstart=no", f"--callgrind-out-file={out}",
                   sys.executable, __file__, "--child", region, helper]
            subprocess.run(cmd, env=dict(os.environ, PYTHONHASHSEED="0"), check=True, capture_output=True)
            totals = [int(m.group(1)) for p in Path(d).glob(f"cg.{region}.out*")
                      for m in re.finditer(r"^totals:\s+(\d+)", p.read_text(), re.M)]
            counts[region] = max(totals)
            if keep is not None:
                keep.mkdir(parents=True, exist_ok=True)
                for p in Path(d).glob(f"cg.{region}.out*"):
                    shutil.copy(p, keep / p.name)
            # step: the 5000 samples of the 10 s paper-two-link run; simulate and hand: the 10000 of the 20 s run
            per = " (per call: %.0f)" % (counts[region] / 5000) if region == "step" else " (per sample: %.0f)" % (counts[region] / 10000)
            print(f"  {region}: {counts[region]:,} instructions{per}", flush=True)
    if keep is not None and shutil.which("callgrind_annotate"):
        for region in counts:
            for p in sorted(keep.glob(f"cg.{region}.out*")):
                text = subprocess.run(["callgrind_annotate", "--threshold=99", str(p)], capture_output=True, text=True).stdout
                rows = [r for r in text.splitlines() if re.match(r"^\s*[\d,]+ \(", r)][:21]
                print(f"  {region}, {p.name}: the costliest functions (self)", *rows, sep="\n    ")
    if "simulate" in counts and "hand" in counts:
        print(f"  simulate / hand-written = {counts['simulate'] / counts['hand']:.2f} in instructions")


if __name__ == "__main__":
    main()
