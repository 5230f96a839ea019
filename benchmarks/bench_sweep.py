"""Sweep throughput and overhead: an N-run sweep against N single runs in this process, divided by the workers.

    python benchmarks/bench_sweep.py            # N = 8 runs of 10 s paper-two-link (a few minutes uncompiled)
    python benchmarks/bench_sweep.py --n 1000   # the issue's figure (needs the compiled engine)

Every number is measured in this one invocation, so the ratios compare like with like on the
same machine at the same moment. On a machine shared with other work the wall-time ratio at 2
workers also measures how much of the second core the sweep got; the CPU-time ratio (driver and
workers against the single runs) is the sweep's own overhead whatever the load.

- baseline: the sweep's N scenarios run one after another here with ``tvadapt.simulate`` and
  ``Result.metrics()``, after one warm-up run (so a compiled engine is already compiled);
- sweep at W workers: ``tvadapt.sweep`` of the same N runs into a fresh folder, everything
  included (per-value validation, expansion, process start, each worker's first compile or
  cache load, per-run validation, pickling, the fsync'd table row, the summary; no figures);
- cost ratio = sweep time / (baseline time / W): 1.0 means no overhead at all; the issue asks
  for at most 1.5 at N = 1,000. Also against a second baseline, the runs as a script would make
  them (``with_settings``, which runs the scenario checks, then ``simulate``): the sweep checks
  every run's scenario in its worker too, so this is the like-for-like one.
"""

from __future__ import annotations

import argparse
import importlib.util
import io
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

import tvadapt
from tvadapt.experiments.sweep._spec import SweepSpec, expand, make_axis
from tvadapt.scenarios._io import with_settings
from tvadapt.scenarios._scenario import Scenario
from tvadapt.scenarios._schema import from_dict, to_dict


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=8, help="runs in the sweep (default 8; the issue's figure is 1000)")
    ap.add_argument("--duration", type=float, default=10.0, help="loop.duration of each run in s (default 10)")
    ap.add_argument("--scenario", default="paper-two-link")
    ap.add_argument("--workers", default="1,2", help="worker counts to measure (default 1,2)")
    args = ap.parse_args(argv)
    workers = [int(w) for w in args.workers.split(",")]

    # the swept key: Lambda drawn in a narrow band, so every run costs about the same and none diverges
    random = {"control.gains.Lambda": (45.0, 55.0)}
    settings = {"loop.duration": args.duration}
    base = with_settings(tvadapt.scenario(args.scenario), settings)
    spec = SweepSpec(base=to_dict(base), random={k: make_axis(k, *v) for k, v in random.items()}, samples=args.n, seed=0)
    runs = expand(spec)
    scenarios = [from_dict(Scenario, r.data, "scenario") for r in runs]
    print(f"bench_sweep: {args.n} runs of {args.duration:g} s {args.scenario}, {os.cpu_count()} cores, "
          f"compiled engine (tvadapt.engine): {'present' if importlib.util.find_spec('tvadapt.engine') else 'absent, the Python loop'}",
          flush=True)

    t = time.perf_counter()
    tvadapt.simulate(scenarios[0], progress=False).metrics()
    warm = time.perf_counter() - t
    t, c = time.perf_counter(), time.process_time()
    for sc in scenarios:
        tvadapt.simulate(sc, progress=False).metrics()
    single, single_cpu = time.perf_counter() - t, time.process_time() - c
    t = time.perf_counter()
    for r in runs:
        tvadapt.simulate(with_settings(base, r.params), progress=False).metrics()
    scripted = time.perf_counter() - t
    print(f"  load average before: {os.getloadavg()[0]:.2f} (above 0 means other processes share the cores)")
    print(f"  {'first run here (includes any compile or cache load)':<54} {warm:9.3f} s")
    print(f"  {f'baseline: {args.n} single runs here':<54} {single:9.3f} s  ({1e3 * single / args.n:9.2f} ms per run)")
    print(f"  {'the same, each scenario built by with_settings':<54} {scripted:9.3f} s  ({1e3 * scripted / args.n:9.2f} ms per run;"
          f" includes the scenario checks)")

    results, cpu = {}, {}
    for w in workers:
        with tempfile.TemporaryDirectory() as d:
            t, c, ch = time.perf_counter(), time.process_time(), _children_cpu()
            frame = tvadapt.sweep(args.scenario, random=random, samples=args.n, seed=0, settings=settings,
                                  workers=w, out=Path(d) / "sweep", figures=False, progress=False, log=io.StringIO())
            sec = time.perf_counter() - t
            cpu[w] = time.process_time() - c + _children_cpu() - ch  # the driver and its (reaped) workers
        assert len(frame) == args.n and (frame["status"] == "ok").all(), frame["status"].value_counts()
        results[w] = sec
        print(f"  {f'sweep, {w} worker(s)':<54} {sec:9.3f} s  ({1e3 * sec / args.n:9.2f} ms per run, {args.n / sec:8.2f} runs/s;"
              f" CPU {cpu[w]:.3f} s)")
    print(f"  load average after: {os.getloadavg()[0]:.2f}")
    print("ratios (measured above, same process run):")
    for w, sec in results.items():
        print(f"  cost of the {args.n}-run sweep / ({args.n} single runs / {w} worker(s)): {sec / (single / w):6.3f}"
              f"   (issue: <= 1.5 at N = 1000 on 2 workers); against runs built by with_settings: {sec / (scripted / w):6.3f}")
    for w in results:
        print(f"  CPU time of the sweep at {w} worker(s) / CPU time of the single runs ({single_cpu:.3f} s): {cpu[w] / single_cpu:6.3f}"
              f"   (the overhead whatever the machine's load; wall ratio = this / parallel efficiency)")
    if 1 in results:
        print(f"  per-run overhead of the sweep at 1 worker: {1e3 * (results[1] - single) / args.n:+.2f} ms "
              f"on {1e3 * single / args.n:.2f} ms per run")
        for w, sec in results.items():
            if w != 1:
                print(f"  throughput {w} workers / 1 worker: {results[1] / sec:5.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
