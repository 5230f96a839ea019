"""The Panda from its URDF: the regressor, the closed loop, the real-time step (issue 13's speed targets).

    PYTHONPATH=src python benchmarks/bench_panda.py

Each figure with the load average beside it; run on a quiet machine.

1. One Y1 call for the Panda from Python (``ChainModel.regressor``: the compiled recursion, 7 x 43 over the base
   parameters, allocation included) against one ``pinocchio.computeJointTorqueRegressor`` call from Python (7 x 70)
   for the same states, in this process; target: at most 2x.
2. 10 s of ``panda-pick-place`` at 1 kHz on the built-in plant, compiled, warm, per controller; target: at most 1 s.
3. The real-time step from Python for the Panda: the kernel's flat step (``Engine.realtime_step_flat``, the compiled
   law; the desired rows given, as a robot's trajectory generator gives them) replayed on the measurements of the
   10 s Taylor run; p50/p99/p99.9; target: p99 <= 50 us.
"""

from __future__ import annotations

import os
import time

import numpy as np

import tvadapt
from tvadapt.controllers.build import build_design
from tvadapt.engine.build import engine_for
from tvadapt.engine.pack import design_arrays, flat_design, flat_state
from tvadapt.models import get_model
from tvadapt.models.urdf_chain import PANDA_FINGERS, PANDA_URDF, example_robot_path


def load() -> str:
    return f"load {os.getloadavg()[0]:.2f}"


def regressor_ratio(calls: int = 20000) -> None:
    import pinocchio as pin
    arm = get_model("panda")
    pm = pin.buildModelFromUrdf(str(example_robot_path(PANDA_URDF)))
    pm = pin.buildReducedModel(pm, [pm.getJointId(j) for j in PANDA_FINGERS], pin.neutral(pm))
    data = pm.createData()
    rng = np.random.default_rng(0)
    S = [tuple(rng.normal(size=7) for _ in range(4)) for _ in range(64)]
    arm.regressor(*S[0])  # compiled or loaded once
    best = {}
    for name, f in (("tvadapt Y1(q, dq, dqr, ddqr)", lambda s: arm.regressor(s[0], s[1], s[2], s[3])),
                    ("pinocchio computeJointTorqueRegressor(q, v, a)", lambda s: pin.computeJointTorqueRegressor(pm, data, s[0], s[1], s[3]))):
        b = np.inf
        for _ in range(5):
            t = time.perf_counter()
            for k in range(calls):
                f(S[k & 63])
            b = min(b, (time.perf_counter() - t) / calls)
        best[name] = b
        print(f"  {name}: {b * 1e6:.2f} us per call ({load()})")
    a, p = best.values()
    print(f"  ratio tvadapt / pinocchio: {a / p:.2f} (target <= 2: {'met' if a / p <= 2 else 'NOT MET'})")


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
    print(f"  Panda real-time step (taylor-adaptive, 58 estimates): median {p[0]:.1f} us, p99 {p[1]:.1f} us, "
          f"p99.9 {p[2]:.1f} us ({load()}; target p99 <= 50 us: {'met' if p[1] <= 50 else 'NOT MET'})")


def main() -> None:
    print(f"bench_panda ({load()})")
    print("1. one Y1 call from Python")
    regressor_ratio()
    print("2. 10 s of panda-pick-place at 1 kHz, built-in plant, compiled")
    runs = closed_loop()
    print("3. the real-time step from Python")
    step_latency(runs["taylor-adaptive"])


if __name__ == "__main__":
    main()
