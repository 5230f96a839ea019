"""Speed of tvadapt's closed loop and real-time step, as ratios measured in this process run.

    make bench            (or: .venv/bin/python benchmarks/bench_loop.py)
    .venv/bin/python benchmarks/bench_loop.py --step      (the step latency alone)

Compares tvadapt's runs (compiled engine, warm cache) with (a) ``independent_loop.py``: the 20 s
paper-two-link-ideal closed loop written in numba without any tvadapt code (the plant, RK4 at the
scenario's substep, the Taylor law with its estimator, projection, resets and robust term, about
20 logged values per sample), (b) the same loop written with python-control (a discrete-time
``nlsys`` plant doing the RK4 substeps, the only sampled-data form it accepts, closed with a
discrete-time ``nlsys`` controller that calls tvadapt's law), (c) the uncompiled path (the same
kernel run by Python). Then the step latency from Python. The first-run (compile) times are
``bench_coldstart.py``'s. Nothing here is asserted.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import time

import numba
import numpy as np

import tvadapt
from tvadapt.engine import _build as build

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import independent_loop  # noqa: E402 - this folder's baseline, written without any tvadapt code


def best_of(f, repeat=5):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return min(times)


# ------------------------------------------------------------------------------------------
# (a) python-control: the plant as a discrete-time nlsys doing the RK4 substeps, the law as another
# ------------------------------------------------------------------------------------------
def python_control_run(sc, duration):
    """The loop in python-control: the plant a discrete-time nlsys whose update is the RK4 substeps over one
    period under the held torque; the controller a discrete-time nlsys whose state is the law's state
    (estimates, interval count and start, last measured position) and whose output is law (10), both from
    tvadapt's law.step (pure, so python-control may call the output function as often as it likes)."""
    import control as ct

    from tvadapt.controllers._design import ControllerState, init_state
    from tvadapt.engine._sensing import quantise
    from tvadapt.simulation._integrate import integrate_held
    from tvadapt.simulation._step import step
    plant = sc.plant
    L = sc.loop
    D = tvadapt.controllers._build.build_design(sc)
    n, nsub, Ts, nth = plant.n, int(round(L.Ts / L.substep)), L.Ts, D.n_theta
    lim = np.asarray(L.torque_limit, float) if L.torque_limit else None
    diff = L.velocity == "difference"

    def plant_update(t, x, u, params):
        q, dq = integrate_held(plant, t, x[:n], x[n:], u, Ts, nsub)
        return np.concatenate([q, dq])

    def law(t, x, u):
        st = ControllerState(x[:nth].copy(), int(x[nth]), float(x[nth + 1]))
        qm = quantise(u[:n], L.counts_per_rev)
        dqm = (qm - x[nth + 2:nth + 2 + n]) / Ts if (diff and x[-1] > 0) else u[n:]
        tau, st, _ = step(D, st, t, qm, dqm)
        tau = np.clip(tau, -lim, lim) if lim is not None else tau
        return tau, np.concatenate([st.theta, [st.count, st.t0], qm, [1.0]])

    P = ct.nlsys(plant_update, lambda t, x, u, params: x, dt=Ts, states=2 * n, inputs=n, outputs=2 * n, name="plant")
    C = ct.nlsys(lambda t, x, u, params: law(t, x, u)[1], lambda t, x, u, params: law(t, x, u)[0], dt=Ts,
                 states=nth + 3 + n, inputs=2 * n, outputs=n, name="ctrl")
    sysc = ct.interconnect([P, C], connections=[["ctrl.u", "plant.y"], ["plant.u", "ctrl.y"]], inplist=[],
                           outlist=["plant.y", "ctrl.y"], dt=Ts)
    T = np.arange(int(round(duration / Ts))) * Ts
    st0 = init_state(D)
    X0 = np.concatenate([plant.q0, plant.dq0, st0.theta, [0.0, 0.0], np.zeros(n), [0.0]])
    return ct.input_output_response(sysc, T, 0, X0=X0)


# ------------------------------------------------------------------------------------------
def interleaved(fns: dict, repeat: int = 10, cpu: dict | None = None) -> dict:
    """Best wall time of each function, the calls alternating (a shared, loaded machine drifts; this keeps ratios
    honest). With ``cpu`` (a dict), also each one's best CPU time of this thread (``time.thread_time``: the time
    the machine's other jobs take the core away is not counted) into it."""
    best = {k: math.inf for k in fns}
    for _ in range(repeat):
        for k, f in fns.items():
            c = time.thread_time()
            t = time.perf_counter()
            f()
            best[k] = min(best[k], time.perf_counter() - t)
            if cpu is not None:
                cpu[k] = min(cpu.get(k, math.inf), time.thread_time() - c)
    return best


def ten_seconds(name):
    import dataclasses
    sc = tvadapt.scenario(name)
    return dataclasses.replace(sc, loop=dataclasses.replace(sc.loop, duration=10.0))


def step_latency(ref=None, passes: int = 10, trials: int = 3):
    """The step as a user's loop calls it: the measurements of the 10 s closed-loop run replayed at the
    scenario's rate, ``passes`` times (the first pass is a warm-up and not counted), each call timed
    alone with perf_counter_ns; against an empty compiled function taking the same arguments (numba's
    dispatch and unboxing alone, the floor of any compiled step called from Python).

    ``trials`` such replays, each's percentiles printed, the best trial's (lowest p99) returned and held to the
    targets: the development machine has slow phases lasting longer than one trial (about 0.5 s), in which every
    call is slower, the empty function's too, and which put a trial's p99 over 5 us whatever the code (the
    previous stop's code, run alternately with this one, did the same: docs/engine.md), as the loop's times are
    the best of their repetitions."""
    if ref is None:
        ref = tvadapt.simulate(ten_seconds("paper-two-link"))
    load0 = os.getloadavg()[0]
    probe0 = probe()
    ctrl = tvadapt.make_controller("paper-two-link")
    N = ref.t.shape[0]
    pcns = time.perf_counter_ns
    T, Q, DQ = ref.t, ref.q_meas, ref.dq_meas
    runs = []
    for _ in range(trials):
        lat = np.empty((passes, N))
        for rep in range(passes):
            ctrl.reset()
            row = lat[rep]
            for k in range(N):
                t, qk, dqk = T[k], Q[k], DQ[k]
                t0 = pcns()
                ctrl.step(t, qk, dqk)
                row[k] = pcns() - t0
        lat = lat[1:].reshape(-1)
        runs.append((np.percentile(lat, [50, 99, 99.9]) / 1e3, lat))
    p, lat = min(runs, key=lambda r: r[0][1])
    print("\nstep from Python, each trial (median / p99 / p99.9, us): " +
          "; ".join(f"{r[0][0]:.2f} / {r[0][1]:.2f} / {r[0][2]:.2f}" for r in runs) + " (the best held to the targets)")
    floor = np.empty(N)
    flat = ctrl.compiled and hasattr(ctrl, "_F")  # (the flat buffers: absent before tvadapt's flat-buffer step)
    if flat:
        empty = numba.njit(lambda F, I, S, C, t, q, dq, tau: 1)
        tau = np.empty(2)
        F, I, S, C = ctrl._F, ctrl._I, ctrl._S.copy(), ctrl._C.copy()
        empty(F, I, S, C, 0.0, Q[0], DQ[0], tau)
        for k in range(N):
            t, qk, dqk = T[k], Q[k], DQ[k]
            t0 = pcns()
            empty(F, I, S, C, t, qk, dqk, tau)
            floor[k] = pcns() - t0
    pf = np.percentile(floor, [50, 99]) / 1e3
    rate, gap = clock_gaps()
    print(f"step from Python, the best of {trials} trials (paper-two-link, compiled = {ctrl.compiled}, the {N} samples of the "
          f"10 s run replayed {passes - 1} times after a warm-up pass, {lat.shape[0]} calls timed): "
          f"median {p[0]:.2f} us, p99 {p[1]:.2f} us (target <= 5), p99.9 {p[2]:.2f} us (target <= 20), max {lat.max() / 1e3:.0f} us; "
          f"the control period is {1e6 * ctrl.Ts:.0f} us; load average {load0:.1f} before, {os.getloadavg()[0]:.1f} after; "
          f"machine probe {probe0:.1f} ms before, {probe():.1f} ms after (a fixed loop of 2 M sines: lower is a faster phase)")
    if flat:
        print(f"  an empty compiled function with the same arguments (dispatch and unboxing alone): median {pf[0]:.2f} us, p99 {pf[1]:.2f} us")
    print(f"  the machine itself: a loop reading the clock saw {rate:.0f} gaps > 20 us per second (median {gap:.0f} us); a call of "
          f"{p[0]:.2f} us is hit by one with probability about {100 * rate * p[0] * 1e-6:.3f} % (p99.9 <= 20 us needs < 0.1 %)")
    ctrl.reset()
    q, dq = np.zeros(2), np.ones(2)  # a frozen arm: the estimates run into their sets' boundary
    for k in range(500):
        ctrl.step(k * ctrl.Ts, q, dq)
    sat = np.empty(2000)
    for k in range(sat.shape[0]):
        t0 = pcns()
        ctrl.step((500 + k) * ctrl.Ts, q, dq)
        sat[k] = pcns() - t0
    ps = np.percentile(sat, [50, 99]) / 1e3
    print(f"  estimates held at their sets' boundary (the metric projection (b) at every step): "
          f"median {ps[0]:.1f} us, p99 {ps[1]:.1f} us")
    code = ("import numpy as np, tvadapt; from numba.core.runtime import rtsys; c = tvadapt.make_controller('paper-two-link'); "
            "q, dq = np.array([0.01, 0.0]), np.array([1.5, 0.0]); [c.step(k * c.Ts, q, dq) for k in range(100)]; "
            "a = rtsys.get_allocation_stats(); [c.step(k * c.Ts, q, dq) for k in range(1000)]; b = rtsys.get_allocation_stats(); "
            "print((b.alloc - a.alloc) / 1000, (b.alloc - a.alloc) == (b.free - a.free))")
    res = subprocess.run([sys.executable, "-c", code], env=dict(os.environ, NUMBA_NRT_STATS="1"), capture_output=True, text=True)
    if res.returncode == 0:
        per, freed = res.stdout.split()
        print(f"  numba-runtime allocations per call: {float(per):.0f}, all freed within the call: {freed} (numba's dispatcher makes one "
              f"per array argument it unboxes, 9 here; tests/test_engine.py checks the step makes none beyond them)")
    return p


@numba.njit(cache=False)
def _probe_loop(n):
    s = 0.0
    for i in range(n):
        s += math.sin(i * 1e-3)
    return s


def probe() -> float:
    """The machine's speed now: a fixed compiled loop (2 M sines), best of 5, in ms.

    The development machine is a virtual one whose speed moves by itself: in one session this
    loop took 18-28 ms, from one process to the next, on an otherwise idle machine, and the step's
    median moved with it (2.3 against 3.6-4.3 us, docs/engine.md). Printed beside the timings so
    that a slow phase shows as one."""
    _probe_loop(10)
    best = math.inf
    for _ in range(5):
        t = time.perf_counter()
        _probe_loop(2_000_000)
        best = min(best, time.perf_counter() - t)
    return 1e3 * best


def clock_gaps(seconds: float = 0.5, threshold_ns: int = 20_000):
    """The machine's own interruptions: a Python loop doing nothing but read the clock for ``seconds``;
    returns (gaps longer than ``threshold_ns`` per second, their median length in us).

    Any code is delayed by them (the kernel's timer tick, CONFIG_HZ = 250 on the development machine,
    other vCPUs' interrupts, the host preempting the virtual machine): a call lasting d seconds is hit
    by one with probability about rate * d, so a p99.9 below the threshold needs rate * d < 0.1 %."""
    pc = time.perf_counter_ns
    n = 1 << 20
    ts = np.empty(n, dtype=np.int64)
    end = pc() + int(seconds * 1e9)
    k = 0
    while k < n:
        ts[k] = pc()
        if ts[k] > end:
            break
        k += 1
    d = np.diff(ts[:k])
    dur = (ts[k - 1] - ts[0]) / 1e9
    big = d[d > threshold_ns]
    return big.size / dur, (float(np.median(big)) / 1e3 if big.size else 0.0)


def met(ok: bool) -> str:
    return "met" if ok else "NOT MET"


def tvadapt_stage_times(E, DA, LA, F, I, ref, repeat):
    """tvadapt's two stages timed apart, as ``independent_loop.stage_times`` times the baseline's: the law alone (the
    kernel's compiled step, on the recorded measurements of ``ref`` and the desired tables), and the plant alone (the
    kernel's RK4 substeps under a fixed torque: the open-loop torque on link 2, 0 on link 1). Best of ``repeat``, in s."""
    from tvadapt.engine._pack import flat_state
    ns = sys.modules["tvadapt.engine._kernel_compiled"].__dict__  # the kernel's compiled functions (engine._build)
    step, rk4 = E.kernel.realtime_step_flat, ns["rk4_substep"]
    opts = dict(error_model="numpy", _nrt=False)

    @numba.njit(**opts)
    def law_only(F, I, S, C, T, Q, DQ, desired, fns, tau):
        for k in range(T.shape[0]):
            step(F, I, S, C, T[k], Q[k], DQ[k], tau, fns, desired[k])

    @numba.njit(**opts)
    def plant_only(fns, L, q, dq, tau, q_new, dq_new, W, WM, rate):
        for k in range(L.N):
            for i in range(L.nsub):
                rk4(fns, q, dq, tau, L.h, L.phi_tab, L.phi_step, L.dphi_tab, L.dphi_step, rate, L.dist_tab, L.dist_step,
                    L.friction, 3 * (k * L.nsub + i), q_new, dq_new, W, WM)
                for j in range(q.shape[0]):
                    q[j] = q_new[j]
                    dq[j] = dq_new[j]

    N, n = ref.t.shape[0], LA.q0.shape[0]
    Q, DQ = np.ascontiguousarray(ref.q_meas), np.ascontiguousarray(ref.dq_meas)
    desired = np.ascontiguousarray(np.stack([LA.qd_tab[:N], LA.dqd_tab[:N], LA.ddqd_tab[:N]], axis=1))
    tau, hold = np.zeros(n), np.array([0.0, float(ref.tau[0, 1])])
    work = (np.zeros(n), np.zeros(n), np.zeros((11, n)), np.zeros(4 * n * n))
    rate = bool(LA.dphi_step > 0 or np.any(LA.dphi_tab != 0.0))  # as run_loop decides it: the M(q, dphi) dq term

    def law():
        S, C, _ = flat_state(DA)
        law_only(F, I, S, C, ref.t, Q, DQ, desired, E.fns, tau)

    def plant():
        plant_only(E.fns, LA, LA.q0.copy(), LA.dq0.copy(), hold, *work, rate)

    law()
    plant()
    best = interleaved({"law": law, "plant": plant}, repeat)
    return best["law"], best["plant"]


def twenty_seconds_against_the_independent_loop(repeat: int = 30):
    """20 s of paper-two-link-ideal: tvadapt's ``simulate`` (fixed costs included) against the independent numba loop
    (its Python wrapper included), best of ``repeat`` interleaved; and where each spends its time."""
    sc = tvadapt.scenario(independent_loop.DEFAULT_TOML)  # the hand-made gains, which the independent loop reads
    ref = tvadapt.simulate(sc)
    ind = independent_loop.run(sc.loop.duration)
    err_t = float(ref.metrics()["peak_error_settled"][0])
    err_i = independent_loop.peak_error_link1_after(sc.loop.settle_time, ind)
    agree = float(np.abs(ind["tau"][:, 0] - ref.tau[:, 0]).max())
    # tvadapt's compiled loop alone: the call simulate makes, on the same arrays (its buffers allocated in the timing,
    # as simulate allocates them)
    from tvadapt.controllers._build import build_design
    from tvadapt.engine import _kernel as kernel
    from tvadapt.engine._pack import design_arrays, flat_design, flat_state, log_arrays, loop_arrays
    from tvadapt.scenarios._plant import Plant
    plant = Plant.from_spec(sc.plant_spec)
    D = build_design(sc, None, plant)
    LA = loop_arrays(sc, plant, D, int(round(sc.loop.Ts / sc.loop.substep)), np.asarray(sc.loop.torque_limit, float))
    DA = design_arrays(D)
    E = build.engine_for(plant.model, D.model, True)
    F, I = flat_design(DA)

    def loop_alone():
        out = log_arrays(LA.N, plant.n, D.joints.shape[0], D.n_theta, D.model.m)
        S, C, _ = flat_state(DA)
        arena = np.zeros(kernel.loop_work_size(plant.n, D.joints.shape[0], D.model.m, LA.delay))
        E.kernel.run_loop(DA, LA, out, E.fns, F, I, S, C, arena)

    loop_alone()
    cpu: dict = {}
    best = interleaved({"tvadapt": lambda: tvadapt.simulate(sc), "independent": lambda: independent_loop.run(sc.loop.duration),
                        "loop": loop_alone}, repeat, cpu)
    st = independent_loop.stage_times(sc.loop.duration, reps=repeat)
    N = ref.t.shape[0]
    k = best["loop"]
    law_s, plant_s = tvadapt_stage_times(E, DA, LA, F, I, ref, repeat)
    print(f"20 s paper-two-link-ideal ({N} samples, 4 RK4 substeps each), best of {repeat} interleaved:")
    print(f"  tvadapt.simulate {1e3 * best['tvadapt']:.1f} ms = its compiled loop {1e3 * k:.1f} ms ({1e6 * k / N:.2f} us per sample) "
          f"+ {1e3 * (best['tvadapt'] - k):.1f} ms in Python around it (the signal tables, the log, the Result, the bounds check; "
          f"the design is derived once per scenario object, as the independent loop reads its configuration once)")
    print(f"    its stages, as the independent loop's are timed: plant RK4 alone {1e6 * plant_s / N:.2f} us, law alone "
          f"{1e6 * law_s / N:.2f} us per sample; the rest of the loop (sensing, actuator, logging about 30 values, the "
          f"link-1 view, checks) {1e6 * (k - law_s - plant_s) / N:.2f} us")
    print(f"  independent numba loop {1e3 * best['independent']:.1f} ms (run() with its wrapper) = its loop {1e3 * st['loop_s']:.1f} ms "
          f"({st['loop_per_sample_us']:.2f} us per sample): plant RK4 alone {st['plant_per_sample_us']:.2f} us, "
          f"law alone {st['law_per_sample_us']:.2f} us per sample")
    print(f"  in CPU time of this thread (what the machine's other jobs do not move): tvadapt {1e3 * cpu['tvadapt']:.1f} ms, "
          f"independent {1e3 * cpu['independent']:.1f} ms, ratio {cpu['tvadapt'] / cpu['independent']:.2f}")
    print(f"  the same problem: link-1 peak error after 10 s {err_t:.3e} (tvadapt) and {err_i:.3e} rad (independent); "
          f"link-1 torques agree to {agree:.1e} N m")
    return best["tvadapt"] / best["independent"]


def main():
    print(f"tvadapt {tvadapt.__version__}, numba {numba.__version__}, numpy {np.__version__}, {os.cpu_count()} cores; "
          f"load average {os.getloadavg()[0]:.1f}; machine probe {probe():.1f} ms (a fixed loop of 2 M sines)\n")
    ratio = twenty_seconds_against_the_independent_loop()
    two, one = ten_seconds("paper-two-link"), ten_seconds("paper-single-link")
    ref = tvadapt.simulate(two)
    tvadapt.simulate(one)
    best = interleaved({"two": lambda: tvadapt.simulate(two), "one": lambda: tvadapt.simulate(one)})
    py = interleaved({"two": lambda: tvadapt.simulate(two, engine="python"), "one": lambda: tvadapt.simulate(one, engine="python")}, 1)
    pc = interleaved({"two": lambda: python_control_run(two, 0.5), "one": lambda: python_control_run(one, 0.5)}, 1)
    print("\n10 s runs: tvadapt (compiled, warm; best of 10 interleaved) against the same loop in python-control (a 0.5 s run, x 20)")
    print("and tvadapt's uncompiled path (one run)")
    for key, name in (("two", "paper-two-link"), ("one", "paper-single-link")):
        t = best[key]
        print(f"  {name}: tvadapt {1e3 * t:.1f} ms | python-control {20 * pc[key]:.2f} s = {20 * pc[key] / t:.0f}x slower"
              f" | uncompiled {py[key]:.2f} s = {py[key] / t:.0f}x slower")
    p = step_latency(ref)
    ratio_pc = 20 * pc["two"] / best["two"]
    print("\ntargets, measured above:")
    print(f"  20 s paper-two-link-ideal, tvadapt / independent numba loop <= 1.5: {ratio:.2f}, {met(ratio <= 1.5)}")
    print(f"  10 s paper-two-link, python-control / tvadapt >= 100: {ratio_pc:.0f}, {met(ratio_pc >= 100)}")
    print(f"  step from Python, p99 <= 5 us: {p[1]:.2f} us, {met(p[1] <= 5.0)}")
    print(f"  step from Python, p99.9 <= 20 us: {p[2]:.2f} us, {met(p[2] <= 20.0)}")
    print(f"  (load average {os.getloadavg()[0]:.1f} at the end; the machine's other jobs move the wall times, benchmarks/instructions.py "
          "counts instructions instead)")


if __name__ == "__main__":
    if sys.argv[1:] == ["--step"]:  # the step latency alone
        print(f"tvadapt {tvadapt.__version__}, numba {numba.__version__}, {os.cpu_count()} cores; load average {os.getloadavg()[0]:.1f}")
        p = step_latency()
        print(f"targets: step p99 <= 5 us: {p[1]:.2f} us, {met(p[1] <= 5.0)}; p99.9 <= 20 us: {p[2]:.2f} us, {met(p[2] <= 20.0)}")
    else:
        main()
