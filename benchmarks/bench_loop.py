"""Speed of tvadapt's closed loop and real-time step, as ratios measured in this process run.

    make bench            (or: .venv/bin/python benchmarks/bench_loop.py)

Compares tvadapt's 10 s runs (compiled engine, warm cache) with (a) the same loop written with
python-control (a discrete-time ``nlsys`` plant doing the RK4 substeps, the only sampled-data
form it accepts, closed with a discrete-time ``nlsys`` controller that calls tvadapt's law),
(b) a hand-written numba loop of the same problem (paper-two-link: the plant, the sensing and
the paper's law with scalar arithmetic; the projection is tvadapt's, compiled), (c) the
uncompiled path (the same kernel run by Python). Then the step latency from Python and the
compile / second-process start times (subprocesses with fresh caches). Nothing here is asserted.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
import time

import numba
import numpy as np

import tvadapt
from tvadapt import projection

REPEAT = 5


def best_of(f, repeat=REPEAT):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return min(times)


# ------------------------------------------------------------------------------------------
# (b) hand-written numba loop of paper-two-link (link 1 on the single-link design, T = Ts)
# ------------------------------------------------------------------------------------------
proj_step = numba.njit(projection.project_step)
clip = numba.njit(projection.clip_to_set)
for _name in ("projection_function", "smooth_projection", "metric_projection", "_solve_scalar", "_sum_at", "_group_indices"):
    setattr(projection, _name, numba.njit(getattr(projection, _name)))


@numba.njit(cache=False)
def _acc(q, dq, tau, sg, p1, p2, p3, fv, fc, out):
    c2, s2 = math.cos(q[1]), math.sin(q[1])
    M00, M01, M11 = p1 + 2 * p3 * c2, p2 + p3 * c2, p2
    r0 = tau[0] - (-p3 * dq[1] * s2 * dq[0] - p3 * (dq[0] + dq[1]) * s2 * dq[1]) - fv[0] * dq[0] - fc[0] * np.sign(sg[0])
    r1 = tau[1] - (p3 * dq[0] * s2 * dq[0]) - fv[1] * dq[1] - fc[1] * np.sign(sg[1])
    det = M00 * M11 - M01 * M01
    out[0] = (M11 * r0 - M01 * r1) / det
    out[1] = (M00 * r1 - M01 * r0) / det


@numba.njit(cache=False)
def handwritten_two_link(N, Ts, nsub, cpr, lim, fv, fc, Kv, lam, gamma, centre, hw, group, eps, qx, rho_I, rho_d, qd_tab, theta0):
    h = Ts / nsub
    q = np.array([0.0, 0.0])
    dq = np.array([0.5 * math.pi, 0.0])
    lsb = 2 * math.pi / cpr
    th = theta0.copy()
    qprev = 0.0
    v = dq[0]
    tau = np.zeros(2)
    W = np.empty((8, 2))
    a1, a2, a3, a4, x, v2, v3, v4 = W[0], W[1], W[2], W[3], W[4], W[5], W[6], W[7]
    out = np.empty(N)
    for k in range(N):
        qm = np.rint(q[0] / lsb) * lsb
        if k > 0:
            v = (qm - qprev) / Ts
        qprev = qm
        qd, dqd, ddqd = qd_tab[k, 0], qd_tab[k, 1], qd_tab[k, 2]
        e = qm - qd
        s = (v - dqd) + lam * e
        dqr = dqd - lam * e
        ddqr = ddqd - lam * (v - dqd)
        sg = 1.0 if dqr > 0 else (-1.0 if dqr < 0 else 0.0)
        rho = abs(ddqr) * rho_I[0] + 0.5 * abs(v + dqr) * rho_I[1] + rho_d
        sw = 1.0 if s > 0 else (-1.0 if s < 0 else 0.0)
        u = -Kv * s + ddqr * th[0] + 0.5 * (v + dqr) * th[1] + v * th[2] + sg * th[3] - th[4] - rho * sw
        w0, w1, w2 = Ts, Ts * Ts / 2, Ts * Ts * Ts / 3  # integrals of 1, tau, tau^2 over the sample
        col = np.array([w0 * ddqr, w1 * ddqr + 0.5 * w0 * (v + dqr), w0 * v, w0 * sg, -w0, -w1, -w2])
        th = proj_step(th, -gamma * col * s, gamma, centre, hw, eps, qx, group, 6)
        # recentre (T = Ts): shift k0 + k1 tau and l0 + l1 tau + l2 tau^2 by T, back into the sets
        th[0] = th[0] + th[1] * Ts
        th[4], th[5] = th[4] + th[5] * Ts + th[6] * Ts * Ts, th[5] + 2 * th[6] * Ts
        th = clip(th, gamma, centre, hw, eps, qx, group, 6)
        tau[0] = min(max(u, -lim[0]), lim[0])
        tau[1] = min(max(4.0, -lim[1]), lim[1])
        out[k] = tau[0]
        for _i in range(nsub):
            sgp = dq.copy()
            _acc(q, dq, tau, sgp, 3.4, 0.4, 0.3, fv, fc, a1)
            for j in range(2):
                v2[j] = dq[j] + 0.5 * h * a1[j]
                x[j] = q[j] + 0.5 * h * dq[j]
            _acc(x, v2, tau, sgp, 3.4, 0.4, 0.3, fv, fc, a2)
            for j in range(2):
                v3[j] = dq[j] + 0.5 * h * a2[j]
                x[j] = q[j] + 0.5 * h * v2[j]
            _acc(x, v3, tau, sgp, 3.4, 0.4, 0.3, fv, fc, a3)
            for j in range(2):
                v4[j] = dq[j] + h * a3[j]
                x[j] = q[j] + h * v3[j]
            _acc(x, v4, tau, sgp, 3.4, 0.4, 0.3, fv, fc, a4)
            for j in range(2):
                q[j] = q[j] + (h / 6) * (dq[j] + 2 * v2[j] + 2 * v3[j] + v4[j])
                dq[j] = dq[j] + (h / 6) * (a1[j] + 2 * a2[j] + 2 * a3[j] + a4[j])
    return out


def handwritten_args(sc):
    D = tvadapt.controllers.factory.build_design(sc)
    L = sc.loop
    N = int(round(L.duration / L.Ts))
    g = np.arange(N) * L.Ts
    qd = np.stack([D.desired.values(g, o)[:, 0] for o in range(3)], axis=1)
    return (N, L.Ts, int(round(L.Ts / L.substep)), L.counts_per_rev, np.array(L.torque_limit), sc.plant.friction[:2],
            sc.plant.friction[2:], D.Kv[0], D.lam[0], D.gamma, D.centre, D.half_width, D.group, D.eps, D.q_exp,
            np.array([D.dphi[0], D.ddphi[0]]), D.dd[0], qd, D.theta0)


# ------------------------------------------------------------------------------------------
# (a) python-control: the plant as a discrete-time nlsys doing the RK4 substeps, the law as another
# ------------------------------------------------------------------------------------------
def python_control_run(sc, duration):
    import control as ct

    from tvadapt.controllers.law import init_state, step
    from tvadapt.integrate import integrate_held
    from tvadapt.sensing import quantise
    plant = sc.plant
    L = sc.loop
    D = tvadapt.controllers.factory.build_design(sc)
    n, nsub, Ts = plant.n, int(round(L.Ts / L.substep)), L.Ts
    lim = np.asarray(L.torque_limit, float) if L.torque_limit else None
    diff = L.velocity == "difference"

    def plant_update(t, x, u, params):
        q, dq = integrate_held(plant, t, x[:n], x[n:], u, Ts, nsub)
        return np.concatenate([q, dq])

    P = ct.nlsys(plant_update, lambda t, x, u, params: x, dt=Ts, states=2 * n, inputs=n, outputs=2 * n, name="plant")
    ctl = {"state": init_state(D), "q_prev": None, "tau": None, "t": None}

    def ctrl_out(t, x, u, params):  # memoised: python-control calls the output function more than once per step
        if ctl["t"] == t:
            return ctl["tau"]
        qm = quantise(u[:n], L.counts_per_rev)
        dqm = (qm - ctl["q_prev"]) / Ts if (diff and ctl["q_prev"] is not None) else u[n:]
        ctl["q_prev"] = qm
        tau, ctl["state"], _ = step(D, ctl["state"], t, qm, dqm)
        ctl["tau"], ctl["t"] = np.clip(tau, -lim, lim) if lim is not None else tau, t
        return ctl["tau"]

    C = ct.nlsys(None, ctrl_out, dt=Ts, inputs=2 * n, outputs=n, name="ctrl")
    sysc = ct.interconnect([P, C], connections=[["plant.u", "ctrl.y"], ["ctrl.u", "plant.y"]], inplist=[], outlist=["plant.y"],
                           dt=Ts)
    T = np.arange(int(round(duration / Ts))) * Ts
    return ct.input_output_response(sysc, T, 0, X0=np.concatenate([plant.q0, plant.dq0]))


# ------------------------------------------------------------------------------------------
def compile_times():
    code = ("import time; t = time.perf_counter(); import tvadapt; sc = tvadapt.scenario('paper-two-link'); "
            "import dataclasses; sc = dataclasses.replace(sc, loop=dataclasses.replace(sc.loop, duration=0.01)); "
            "tvadapt.simulate(sc); print(time.perf_counter() - t)")
    with tempfile.TemporaryDirectory() as d:
        env = dict(os.environ, TVADAPT_CACHE_DIR=d, NUMBA_CACHE_DIR=d)
        first = float(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout)
        second = float(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout)
    plain = ("import time; t = time.perf_counter(); import tvadapt; print(time.perf_counter() - t)")
    imp = float(subprocess.run([sys.executable, "-c", plain], capture_output=True, text=True, check=True).stdout)
    return first, second, imp


def main():
    print(f"tvadapt {tvadapt.__version__}, numba {numba.__version__}, numpy {np.__version__}, {os.cpu_count()} cores\n")
    rows = {}
    for name in ("paper-two-link", "paper-single-link"):
        sc = tvadapt.scenario(name)
        import dataclasses
        sc = dataclasses.replace(sc, loop=dataclasses.replace(sc.loop, duration=10.0))
        tvadapt.simulate(sc)  # warm (cache load)
        rows[name] = {"tvadapt": best_of(lambda sc=sc: tvadapt.simulate(sc))}
        rows[name]["python"] = best_of(lambda sc=sc: tvadapt.simulate(sc, engine="python"), repeat=1)
    sc2 = tvadapt.scenario("paper-two-link")
    sc2 = dataclasses.replace(sc2, loop=dataclasses.replace(sc2.loop, duration=10.0))
    args = handwritten_args(sc2)
    ref = tvadapt.simulate(sc2)
    hw = handwritten_two_link(*args)
    rows["paper-two-link"]["numba"] = best_of(lambda: handwritten_two_link(*args))
    d1 = np.abs(hw[:200] - ref.tau[:200, 0]).max()
    t_pc = best_of(lambda: python_control_run(sc2, 1.0), repeat=1) * 10.0  # 1 s run, scaled to 10 s
    rows["paper-two-link"]["python-control"] = t_pc
    print("10 s runs (best of 5; python-control: a 1 s run x 10; uncompiled: one run)")
    for name, r in rows.items():
        print(f"  {name}: tvadapt {1e3 * r['tvadapt']:.1f} ms; uncompiled {r['python']:.2f} s = {r['python'] / r['tvadapt']:.0f}x")
        if "numba" in r:
            print(f"    hand-written numba {1e3 * r['numba']:.1f} ms: tvadapt / hand-written = {r['tvadapt'] / r['numba']:.2f}"
                  f"  (same problem: first 200 link-1 torques agree to {d1:.1e} N m)")
            print(f"    python-control {t_pc:.2f} s: python-control / tvadapt = {t_pc / r['tvadapt']:.0f}x")
    ctrl = tvadapt.make_controller("paper-two-link")
    q, dq = np.zeros(2), np.ones(2)
    lat = np.empty(20000)
    pc = time.perf_counter_ns
    for k in range(2000):
        ctrl.step(k * ctrl.Ts, q, dq)
    for k in range(lat.shape[0]):
        t0 = pc()
        ctrl.step(k * ctrl.Ts, q, dq)
        lat[k] = pc() - t0
    p = np.percentile(lat, [50, 99, 99.9]) / 1e3
    print(f"\nstep from Python (paper-two-link, compiled = {ctrl.compiled}, 20000 calls): median {p[0]:.2f} us, "
          f"p99 {p[1]:.2f} us, p99.9 {p[2]:.2f} us; the control period is {1e6 * ctrl.Ts:.0f} us")
    from numba.core.runtime import rtsys
    a0 = rtsys.get_allocation_stats()
    for k in range(1000):
        ctrl.step(k * ctrl.Ts, q, dq)
    a1 = rtsys.get_allocation_stats()
    print(f"  numba runtime allocations per step: {(a1.alloc - a0.alloc) / 1000:.0f} (small work arrays inside the law and "
          "the model functions; all freed: {0})".format((a1.alloc - a0.alloc) == (a1.free - a0.free)))
    first, second, imp = compile_times()
    print(f"\nfirst call in a fresh process with empty caches (compile): {first:.1f} s; second process (cache): {second:.2f} s; "
          f"import tvadapt alone: {imp:.2f} s")


if __name__ == "__main__":
    main()
