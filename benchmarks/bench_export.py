"""Speed of the exported C step (tvadapt export) beside tvadapt's compiled step called from Python.

    .venv/bin/python benchmarks/bench_export.py [--calls 1000000]

For the single link (paper-single-link), the paper's two-link arm (paper-two-link: link 1 controlled with the
reduced model (33), link 2 open loop), the two-link arm with both joints under its two-link model, and the filling
arm (a 3-joint model derived from its Lagrangian) and the Panda (7 joints, its URDF's recursive regressor): the
controller is exported, compiled with ``cc -std=c99 -O2`` into a small timing program, and stepped ``--calls``
times on the measurements of a recorded closed-loop run (replayed cyclically, time going on), each call timed with
``clock_gettime(CLOCK_MONOTONIC)`` (the clock's own cost, printed, is inside each figure). Beside it, tvadapt's
``Controller.step`` from Python (``make_controller(...).step``, compiled), timed the same way over fewer calls. The
filling arm's and the Panda's desired trajectories have ramps, so their exports have ``_step_desired`` only (the
rows given, as the loop does) and their Python ``Controller.step`` runs the uncompiled path. Nothing here is asserted; the issue's target
is the two-link C step <= 1 us median. The load average is printed beside the figures.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import tvadapt
from tvadapt.controllers._build import build_design
from tvadapt.export import export_design

CASES = {"single link": "paper-single-link", "two-link": "paper-two-link", "two-link, both": "two-link-both",
         "filling arm": "filling-arm", "Panda": "panda-pick-place"}
# "two-link, both": the two-link arm with both joints under the two-link model (5 parameter coefficients, friction and
# disturbance of both joints: 13 estimates), the settings of tests/test_controller.py's two-link case, read from there
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from test_controller import TWO_LINK_SAME_MODEL as TWO_LINK_BOTH  # noqa: E402


def scenario(name):
    if name == "two-link-both":
        return tvadapt.scenarios._io.with_settings(tvadapt.scenario("paper-single-link"), TWO_LINK_BOTH)
    return tvadapt.scenario(name)

BENCH_C = r"""
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "ctl.h"

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e9 + ts.tv_nsec;
}

static int cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

int main(int argc, char **argv) {
    long calls = atol(argv[1]), rows, k, i;
    FILE *in = fopen(argv[2], "r");
    double *data, *dt, tau[CTL_N_JOINTS], sink = 0.0, c0, clock_cost;
    const int width = 1 + 2 * CTL_N_JOINTS + 3 * CTL_N_CONTROLLED;
    ctl_state st;
    if (fscanf(in, "%ld", &rows) != 1) return 1;
    data = malloc(sizeof(double) * rows * width);
    dt = malloc(sizeof(double) * calls);
    for (i = 0; i < rows * width; i++)
        if (fscanf(in, "%lf", &data[i]) != 1) return 1;
    fclose(in);
    ctl_init(&st);
    c0 = now();
    for (k = 0; k < 1000000; k++) sink += now();
    clock_cost = (now() - c0) / 1e6;
    for (k = 0; k < calls; k++) {
        const double *r = data + (k % rows) * width;
        double t = k * CTL_TS, t1, t2;
        t1 = now();
#ifdef CTL_DESIRED
        ctl_step_desired(&st, t, r + 1, r + 1 + CTL_N_JOINTS, r + 1 + 2 * CTL_N_JOINTS, tau);
#else
        ctl_step(&st, t, r + 1, r + 1 + CTL_N_JOINTS, tau);
#endif
        t2 = now();
        dt[k] = t2 - t1;
        sink += tau[0];
    }
    qsort(dt, calls, sizeof(double), cmp);
    printf("%.1f %.1f %.1f %g\n", dt[calls / 2], dt[(long)(0.99 * calls)], clock_cost, sink);
    return 0;
}
"""


def recorded(sc, design):
    """(t, q, dq, desired rows) of a closed-loop run of the scenario (its whole duration, at most 4 s)."""
    sc = tvadapt.scenarios._io.with_settings(sc, {"loop.duration": min(4.0, sc.loop.duration)})
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        run = tvadapt.simulate(sc)
    la = design.lookahead * design.Ts
    td = run.t + la
    D = design.desired
    des = np.array([np.concatenate([D.value(t), D.derivative(t, 1), D.derivative(t, 2)]) for t in td])
    return run, des


def c_step(name, sc, calls, work: Path):
    design = build_design(sc, None, sc.plant)
    ex = export_design(design, "ctl")
    run, des = recorded(sc, design)
    d = work / name.replace(" ", "_")
    d.mkdir()
    (d / "ctl.h").write_text(ex.header)
    (d / "ctl.c").write_text(ex.source)
    (d / "bench.c").write_text(BENCH_C)
    rows = np.column_stack([run.t, run.q_meas, run.dq_meas, des])
    (d / "data.txt").write_text(f"{rows.shape[0]}\n" + "\n".join(" ".join(f"{v:.17g}" for v in r) for r in rows) + "\n")
    cc = shutil.which("gcc") or shutil.which("cc")
    flags = ["-std=c99", "-O2"] + ([] if ex.sines else ["-DCTL_DESIRED"])
    subprocess.run([cc, *flags, "-D_POSIX_C_SOURCE=199309L", "-o", str(d / "bench"), str(d / "bench.c"), str(d / "ctl.c"), "-lm"],
                   check=True)
    out = subprocess.run([str(d / "bench"), str(calls), str(d / "data.txt")], check=True, capture_output=True, text=True)
    med, p99, clock, _ = out.stdout.split()
    return float(med), float(p99), float(clock), run


def python_step(sc, run, calls):
    ctl = tvadapt.make_controller(sc)
    rows = run.t.shape[0]
    q = [np.ascontiguousarray(run.q_meas[k]) for k in range(rows)]
    dq = [np.ascontiguousarray(run.dq_meas[k]) for k in range(rows)]
    Ts = ctl.Ts
    dt = np.empty(calls)
    clock = time.perf_counter_ns
    for k in range(calls):
        j = k % rows
        t1 = clock()
        ctl.step(k * Ts, q[j], dq[j])
        dt[k] = clock() - t1
    return float(np.median(dt)), float(np.percentile(dt, 99)), ctl.compiled


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=1_000_000)
    ap.add_argument("--python-calls", type=int, default=100_000)
    args = ap.parse_args()
    if not (shutil.which("gcc") or shutil.which("cc")):
        print("bench_export: skipped: no C compiler (gcc or cc) on PATH")
        return
    load0 = os.getloadavg()[0]
    print(f"exported C step, {args.calls} calls each (cc -std=c99 -O2), beside Controller.step from Python "
          f"({args.python_calls} calls); ns per call, median / p99")
    with tempfile.TemporaryDirectory() as tmp:
        for name, scn in CASES.items():
            sc = scenario(scn)
            med, p99, clock, run = c_step(name, sc, args.calls, Path(tmp))
            pmed, pp99, compiled = python_step(sc, run, args.python_calls if compiled_ok(sc) else args.python_calls // 100)
            how = "compiled" if compiled else "uncompiled (its trajectory has ramps)"
            print(f"  {name:<15} C {med:7.0f} / {p99:7.0f} ns | Controller.step ({how}) {pmed:8.0f} / {pp99:8.0f} ns "
                  f"= {pmed / med:.0f}x the C median   (clock_gettime itself: {clock:.0f} ns)")
    print(f"target: the two-link C step <= 1 us median. load average {load0:.1f} before, {os.getloadavg()[0]:.1f} after "
          f"({os.cpu_count()} cores)")


def compiled_ok(sc) -> bool:
    from tvadapt.engine._pack import compiled_trajectory
    return compiled_trajectory(build_design(sc, None, sc.plant).desired)


if __name__ == "__main__":
    main()
