"""The Panda from its URDF: the regressor, the closed loop, the real-time step (issue 13's speed targets).

    PYTHONPATH=src python benchmarks/bench_panda.py

Each figure with the load average beside it; run on a quiet machine.

1. Each model function for the Panda from Python (``ChainModel.regressor`` etc.: the compiled recursion over the
   44 parameters of ``panda``, allocation included) against its Pinocchio counterpart from Python for the same states,
   in this process: Y1 against ``computeJointTorqueRegressor`` (7 x 70; target: at most 2x), M against ``crba``, C
   against ``computeCoriolisMatrix``, g against ``computeGeneralizedGravity`` (Y2 has no counterpart).
   Then inside compiled code (the functions called from a numba loop, as the kernel calls them): one plant RK4 stage
   (M, C, g and M(q, dphi) at one q, with dphi nonzero as during the payload's ramps and zero as otherwise) and the
   law's Y1 and Y2 at one q; each function alone at a new q every call.
2. 10 s of ``panda-pick-place`` at 1 kHz on the built-in plant, compiled, warm, per controller; target: at most 1 s.
3. The real-time step from Python for the Panda: the kernel's flat step (``Engine.realtime_step_flat``, the compiled
   law; the desired rows given, as a robot's trajectory generator gives them) replayed on the measurements of the
   10 s Taylor run; p50/p99/p99.9; target: p99 <= 50 us.
4. Where the adaptive laws' time goes: the share of samples at which each estimate group ends its step on the
   boundary of its set (the projection's metric step, tvadapt.projection, ran), and the cost of that step for the
   44-estimate arm group at the run's estimates pushed 1e-6 and 1e-3 (relative) outside.
"""

from __future__ import annotations

import os
import time

import numpy as np

import tvadapt
from tvadapt.controllers._build import build_design
from tvadapt.engine._build import engine_for
from tvadapt.engine._pack import design_arrays, flat_design, flat_state
from tvadapt.models import get_model
from tvadapt.models._urdf_chain import PANDA_FINGERS, PANDA_URDF, example_robot_path


def load() -> str:
    return f"load {os.getloadavg()[0]:.2f}"


def _pinocchio_panda():
    import pinocchio as pin
    pm = pin.buildModelFromUrdf(str(example_robot_path(PANDA_URDF)))
    pm = pin.buildReducedModel(pm, [pm.getJointId(j) for j in PANDA_FINGERS], pin.neutral(pm))
    pm.gravity.linear[:] = [0.0, 0.0, -9.81]
    return pin, pm, pm.createData()


def _best(f, S, calls, reps=5):
    b = np.inf
    for _ in range(reps):
        t = time.perf_counter()
        for k in range(calls):
            f(S[k & 63])
        b = min(b, (time.perf_counter() - t) / calls)
    return b


def from_python(calls: int = 20000) -> None:
    pin, pm, data = _pinocchio_panda()
    arm = get_model("panda")
    phi = arm.parameters_of([2.5])
    rng = np.random.default_rng(0)
    S = [tuple(rng.normal(size=7) for _ in range(4)) for _ in range(64)]
    pairs = (("Y1", lambda s: arm.regressor(s[0], s[1], s[2], s[3]), "computeJointTorqueRegressor",
              lambda s: pin.computeJointTorqueRegressor(pm, data, s[0], s[1], s[3])),
             ("M", lambda s: arm.mass_matrix(s[0], phi), "crba", lambda s: pin.crba(pm, data, s[0])),
             ("C", lambda s: arm.coriolis_matrix(s[0], s[1], phi), "computeCoriolisMatrix",
              lambda s: pin.computeCoriolisMatrix(pm, data, s[0], s[1])),
             ("g", lambda s: arm.gravity(s[0], phi), "computeGeneralizedGravity",
              lambda s: pin.computeGeneralizedGravity(pm, data, s[0])),
             ("Y2", lambda s: arm.inertia_regressor(s[0], s[2]), None, None))
    for name, f, pname, pf in pairs:
        f(S[0])  # compiled or loaded once
        a = _best(f, S, calls)
        if pf is None:
            print(f"  tvadapt {name}: {a * 1e6:.2f} us ({load()})")
            continue
        p = _best(pf, S, calls)
        target = f" (target <= 2: {'met' if a / p <= 2 else 'NOT MET'})" if name == "Y1" else ""
        print(f"  tvadapt {name}: {a * 1e6:.2f} us, pinocchio {pname}: {p * 1e6:.2f} us, ratio {a / p:.2f}{target} ({load()})")


def in_compiled_code(calls: int = 2000, reps: int = 30) -> None:
    import numba

    from tvadapt.engine._context import compiled_module
    arm = get_model("panda")
    mod = compiled_module("tvadapt.models._recursive")
    fM, fC, fg, fY, fY2 = (getattr(mod, f"py_{k}") for k in ("mass_matrix", "coriolis_matrix", "gravity", "regressor",
                                                               "inertia_regressor"))
    ctx = arm.context
    rng = np.random.default_rng(0)
    Q, DQ, X = (rng.uniform(-2, 2, (64, 7)), rng.normal(size=(64, 7)), rng.normal(size=(64, 7)))
    phi, dphi = arm.parameters_of([2.5]), rng.normal(size=arm.m) * 1e-3

    @numba.njit
    def run(which, ctx, Q, DQ, X, phi, dphi, N, M, C, F, g, Y, Y2):
        z = dphi * 0.0
        for r in range(N):
            k = r & 63
            q = Q[k]
            if which == 0:
                fM(ctx, q, phi, M)
                fC(ctx, q, DQ[k], phi, C)
                fg(ctx, q, phi, g)
                fM(ctx, q, dphi, F)
            elif which == 1:
                fM(ctx, q, phi, M)
                fC(ctx, q, DQ[k], phi, C)
                fg(ctx, q, phi, g)
                fM(ctx, q, z, F)
            elif which == 2:
                fY(ctx, q, DQ[k], X[k], DQ[(k + 1) & 63], Y)
                fY2(ctx, q, X[k], Y2)
            elif which == 3:
                fM(ctx, q, phi, M)
            elif which == 4:
                fC(ctx, q, DQ[k], phi, C)
            elif which == 5:
                fg(ctx, q, phi, g)
            elif which == 6:
                fY(ctx, q, DQ[k], X[k], DQ[(k + 1) & 63], Y)
            else:
                fY2(ctx, q, X[k], Y2)
        return 0.0
    arrays = (np.empty((7, 7)), np.empty((7, 7)), np.empty((7, 7)), np.empty(7), np.empty((7, arm.m)),
              np.empty((7, arm.m)))
    names = ("plant stage M, C, g, M(q, dphi), payload ramping", "plant stage, payload still (dphi = 0)",
             "the law's Y1 and Y2", "M alone", "C alone", "g alone", "Y1 alone", "Y2 alone")
    best = [np.inf] * len(names)
    for w in range(len(names)):
        run(w, ctx, Q, DQ, X, phi, dphi, 3, *arrays)
    for _ in range(reps):  # interleaved, the best of each
        for w in range(len(names)):
            t = time.perf_counter()
            run(w, ctx, Q, DQ, X, phi, dphi, calls, *arrays)
            best[w] = min(best[w], time.perf_counter() - t)
    for w, name in enumerate(names):
        print(f"  {name}: {best[w] / calls * 1e6:.2f} us per call ({load()})")


def closed_loop() -> dict:
    sc = tvadapt.scenario("panda-pick-place")
    tvadapt.simulate(sc, "pd-ff")  # compiled or loaded once
    out = {}
    for c in tvadapt.CONTROLLER_NAMES:
        b, r = np.inf, None
        for _ in range(2):
            t = time.perf_counter()
            r = tvadapt.simulate(sc, c)
            b = min(b, time.perf_counter() - t)
        out[c] = r
        print(f"  {c}: {b:.2f} s for 10 s ({load()}; target <= 1 s: {'met' if b <= 1 else 'NOT MET'})")
    return out


def step_latency(ref, passes: int = 4) -> None:
    sc = ref.scenario
    D = build_design(sc, "taylor-adaptive", sc.plant)
    E = engine_for(None, D.model, compiled=True)
    F, I = flat_design(design_arrays(D))
    S0, C0, _ = flat_state(D)
    N = ref.t.shape[0]
    desired = np.empty((3, 7))
    tau = np.empty(7)
    lat = np.empty((passes, N))
    pc = time.perf_counter_ns
    step = E.kernel.realtime_step_flat
    S, C = S0.copy(), C0.copy()
    E.realtime_step_flat(F, I, S, C, 0.0, ref.q_meas[0], ref.dq_meas[0], tau, desired)  # compiled or loaded
    fns = E.fns
    for rep in range(passes):
        S[:], C[:] = S0, C0
        row = lat[rep]
        for k in range(N):
            desired[0], desired[1] = ref.qd[k], ref.dqd[k]
            desired[2] = 0.0 if k == 0 else (ref.dqd[k] - ref.dqd[k - 1]) / sc.loop.Ts
            t0 = pc()
            step(F, I, S, C, ref.t[k], ref.q_meas[k], ref.dq_meas[k], tau, fns, desired)
            row[k] = pc() - t0
    p = np.percentile(lat[1:].reshape(-1), [50, 99, 99.9]) / 1e3
    print(f"  Panda real-time step (taylor-adaptive, {D.n_theta} estimates): median {p[0]:.1f} us, p99 {p[1]:.1f} us, "
          f"p99.9 {p[2]:.1f} us ({load()}; target p99 <= 50 us: {'met' if p[1] <= 50 else 'NOT MET'})")


def projection_share(runs, calls: int = 640) -> None:
    import numba

    from tvadapt.engine._models import clone_module_into
    from tvadapt.equations._projection import projection_function
    ns: dict = {}
    clone_module_into(ns, "tvadapt.equations._projection", "")
    metric = ns["metric_projection_into"]

    @numba.njit
    def project(Z, gamma, centre, half_width, eps, q, out, W, N):
        for r in range(N):
            metric(Z[r % Z.shape[0]], gamma, centre, half_width, eps, q, out, W)

    for c in ("slotine-li", "taylor-adaptive"):
        r = runs[c]
        D = build_design(r.scenario, c, r.scenario.plant)
        th = np.asarray(r.theta)
        shares = []
        for g in range(int(D.group.max()) + 1):
            idx = np.flatnonzero(D.group == g)
            P = np.array([projection_function(th[k, idx], D.centre[idx], D.half_width[idx], D.eps[g], D.q_exp[g])
                          for k in range(th.shape[0])])
            shares.append(f"{idx.size} estimates {np.mean(P > 1 - 1e-6):.0%}")
        print(f"  {c}: samples ending on the set's boundary, per group: {', '.join(shares)}")
    idx = np.flatnonzero(D.group == 0)
    ce, hw, ga = D.centre[idx].copy(), D.half_width[idx].copy(), D.gamma_safe[idx].copy()
    out, W = np.empty(idx.size), np.empty((4, idx.size))
    for push in (1e-6, 1e-3):
        Z = np.array([ce + (th[k, idx] - ce) * (1.0 + push) for k in range(1000, 9000, 125)])
        project(Z, ga, ce, hw, float(D.eps[0]), float(D.q_exp[0]), out, W, 2)
        b = np.inf
        for _ in range(10):
            t = time.perf_counter()
            project(Z, ga, ce, hw, float(D.eps[0]), float(D.q_exp[0]), out, W, calls)
            b = min(b, time.perf_counter() - t)
        print(f"  the metric step of the {idx.size}-estimate arm group, {push:g} outside: {b / calls * 1e6:.1f} us per call "
              f"({load()})")


def main() -> None:
    print(f"bench_panda ({load()})")
    print("1. the model functions from Python, against Pinocchio's")
    from_python()
    print("   inside compiled code")
    in_compiled_code()
    print("2. 10 s of panda-pick-place at 1 kHz, built-in plant, compiled")
    runs = closed_loop()
    print("3. the real-time step from Python")
    step_latency(runs["taylor-adaptive"])
    print("4. where the adaptive laws' time goes: the projection's metric step")
    projection_share(runs)


if __name__ == "__main__":
    main()
