"""The step with a trajectory given at run time (a planner's rows), per built-in model: median and p99 from Python.

    .venv/bin/python benchmarks/bench_planner.py

For each built-in model (single-link, two-link, filling-arm, panda: seven joints, the robot as data), its built-in
scenario's controller is stepped from Python with ``Controller.step(t, q, dq, desired=rows)`` over the measurements
of a 2 s closed-loop run (the rows: the scenario's own trajectory, tabulated before the timing, as a planner hands
them over), each call timed alone with ``perf_counter_ns``, three passes after a warm-up pass; beside it, the same
controller without ``desired`` (its trajectory evaluated inside the compiled step when it is a sum of sines, by
NumPy before it otherwise) and an empty compiled function taking the same arguments (numba's dispatch and unboxing
alone: the floor of any compiled step called from Python). Targets (issue "A planner drives the controller"): the
7-DOF arm's p99 <= 20 us, every model compiled. Nothing is asserted; the load average is printed.
"""

from __future__ import annotations

import os
import time

import numba
import numpy as np

import tvadapt
from tvadapt.scenarios import with_settings
from tvadapt.simulation._step import desired_at

MODELS = {"single-link": "paper-single-link", "two-link": "paper-two-link", "filling-arm": "filling-arm",
          "panda": "panda-pick-place"}


def timed(call, reset, n, passes=4):
    """Median and p99 (us) of ``call(k)`` for k < n, each call timed alone, ``passes`` passes (the first not counted)."""
    lat = np.empty((passes, n))
    for rep in range(passes):
        reset()
        for k in range(n):
            t0 = time.perf_counter_ns()
            call(k)
            lat[rep, k] = time.perf_counter_ns() - t0
    return np.percentile(lat[1:].reshape(-1), [50, 99]) / 1e3


def model_latencies(ctrl, T, Q, DQ, rows, empty):
    """(desired given, the controller's own trajectory, the empty compiled function): (median, p99) each."""
    tau = np.empty(ctrl._n)
    given = timed(lambda k: ctrl.step(T[k], Q[k], DQ[k], desired=rows[k]), ctrl.reset, T.shape[0])
    own = timed(lambda k: ctrl.step(T[k], Q[k], DQ[k]), ctrl.reset, T.shape[0])
    floor = (timed(lambda k: empty(ctrl._F, ctrl._I, ctrl._S, ctrl._C, T[k], Q[k], DQ[k], tau, ctrl._fns, rows[k]),
                   lambda: None, T.shape[0]) if ctrl.compiled else (float("nan"), float("nan")))
    return given, own, floor


def main() -> None:
    load0 = os.getloadavg()[0]
    print(f"Controller.step from Python, the 2 s runs' measurements replayed 3 times after a warm-up pass "
          f"(median / p99, us); load average {load0:.1f}")
    empty = numba.njit(lambda F, I, S, C, t, q, dq, tau, fns, desired: 1)
    for model, name in MODELS.items():
        sc = with_settings(tvadapt.scenario(name), {"loop.duration": 2.0})
        run = tvadapt.simulate(sc)
        ctrl = tvadapt.make_controller(sc)
        rows = np.stack([desired_at(ctrl.design, float(t)) for t in run.t])
        g, o, f = model_latencies(ctrl, run.t, run.q_meas, run.dq_meas, rows, empty)
        target = " (target p99 <= 20)" if model == "panda" else ""
        print(f"  {model:<12} compiled {ctrl.compiled}: desired given {g[0]:.2f} / {g[1]:.2f}{target}; its own trajectory "
              f"{o[0]:.2f} / {o[1]:.2f}; the empty compiled function {f[0]:.2f} / {f[1]:.2f}; ratio given / empty "
              f"(median) {g[0] / f[0]:.1f}")
    print(f"  load average {os.getloadavg()[0]:.1f} after")


if __name__ == "__main__":
    main()
