"""The sampled-data loop: plant (RK4 substeps) -> sensing -> controller -> ZOH -> plant."""

from __future__ import annotations

import sys
import time

import numpy as np

from .controllers.factory import build_design
from .controllers.law import estimated_functions, init_state, step
from .errors import ScenarioError
from .integrate import integrate_held
from .lyapunov import lyapunov_function
from .plant import Plant
from .reduction import design_view
from .result import Result
from .scenarios.schema import Scenario
from .sensing import lowpass_coefficient, quantise, saturate, velocity_estimate


def check_loop(scenario: Scenario) -> int:
    """Validate the loop settings; return the number of RK4 substeps per control period."""
    L = scenario.loop
    for key in ("duration", "Ts", "substep"):
        if not getattr(L, key) > 0:
            raise ScenarioError(f"loop.{key}: must be > 0, got {getattr(L, key)}")
    if L.mode not in ("sampled", "continuous"):
        raise ScenarioError(f"loop.mode: must be 'sampled' or 'continuous', got {L.mode!r}")
    if L.velocity not in ("measured", "difference"):
        raise ScenarioError(f"loop.velocity: must be 'measured' or 'difference', got {L.velocity!r}")
    if L.delay < 0 or L.counts_per_rev < 0 or L.velocity_cutoff < 0:
        raise ScenarioError("loop.delay, loop.counts_per_rev and loop.velocity_cutoff: must be >= 0")
    if any(x <= 0 for x in L.torque_limit):
        raise ScenarioError("loop.torque_limit: every entry must be > 0")
    if L.mode == "continuous":
        return 1
    ratio = L.Ts / L.substep
    k = round(ratio)
    if k < 1 or abs(ratio - k) > 1e-6 * ratio:
        raise ScenarioError(f"loop.substep: Ts/substep must be a whole number, got {ratio:.6g}")
    return int(k)


def simulate(scenario: Scenario, controller: str | None = None, progress: bool | None = None) -> Result:
    """Run ``scenario`` with ``controller`` (default: the scenario's) and return the Result.

    A run whose torque, estimates or state turn non-finite stops there with ``status =
    "diverged"``, the time and values in ``message``, and the partial record kept.
    """
    if scenario.plant_spec.simulator == "mujoco":  # the plant integrated by MuJoCo, same loop (tvadapt.mujoco_plant)
        from .mujoco_plant import simulate_mujoco
        return simulate_mujoco(scenario, controller, progress)
    # overflow on the way to a divergence is expected and reported through the status
    with np.errstate(over="ignore", invalid="ignore"):
        return _simulate(scenario, controller, progress)


def _simulate(scenario: Scenario, controller: str | None, progress: bool | None) -> Result:
    nsub = check_loop(scenario)
    L = scenario.loop
    plant = Plant.from_spec(scenario.plant_spec)
    D = build_design(scenario, controller, plant)
    if L.torque_limit and len(L.torque_limit) != plant.n:
        raise ScenarioError(f"loop.torque_limit: needs {plant.n} entries (one per plant joint)")
    limit = np.asarray(L.torque_limit, float) if L.torque_limit else None
    continuous = L.mode == "continuous"
    Tc = D.Ts
    N = int(round(L.duration / Tc))
    n, nc, nth = plant.n, D.joints.shape[0], D.n_theta
    view = design_view(plant, D)
    alpha = lowpass_coefficient(L.velocity_cutoff, Tc)
    cpr = 0 if continuous else L.counts_per_rev
    diff_vel = (L.velocity == "difference") and not continuous
    delay = 0 if continuous else L.delay

    log = {k: np.full((N, w), np.nan) for k, w in dict(
        q=n, dq=n, q_meas=n, dq_meas=n, qd=nc, dqd=nc, tau=n, tau_cmd=n, robust=nc, s=nc,
        theta=nth, phi_hat=D.model.m, d_hat=nc).items()}
    if view is not None:
        log["phi_true"] = np.full((N, D.model.m), np.nan)
        log["d_true"] = np.full((N, nc), np.nan)
    t0_log = np.zeros(N)
    q, dq = plant.q0.copy(), plant.dq0.copy()
    state = init_state(D)
    q_prev = quantise(q, cpr)
    v_filt = dq.copy()
    pending = [np.zeros(n)] * delay
    status, message, done = "ok", "", N
    show = sys.stderr.isatty() if progress is None else progress
    t_wall = time.monotonic()
    for k in range(N):
        t = k * Tc
        q_meas = quantise(q, cpr)
        if diff_vel:
            dq_meas = velocity_estimate(q_meas, q_prev, v_filt, Tc, alpha) if k > 0 else v_filt
            v_filt = dq_meas
        else:
            dq_meas = dq.copy()
        q_prev = q_meas
        phi_hat, d_hat = estimated_functions(D, state.theta, state.count * Tc)
        theta_before, t0_before = state.theta, state.t0
        tau_cmd, state, info = step(D, state, t, q_meas, dq_meas)
        if delay:
            pending.append(tau_cmd)
            tau_app = pending.pop(0)
        else:
            tau_app = tau_cmd
        tau_app = saturate(tau_app, limit)
        row = dict(q=q, dq=dq, q_meas=q_meas, dq_meas=dq_meas, qd=D.desired.value(t),
                   dqd=D.desired.derivative(t, 1), tau=tau_app, tau_cmd=tau_cmd, robust=info.robust,
                   s=info.s, theta=theta_before, phi_hat=phi_hat, d_hat=d_hat)
        if view is not None:
            row["phi_true"], row["d_true"] = view(t, q, dq, tau_app)
        for key, v in row.items():
            log[key][k] = v
        t0_log[k] = t0_before
        if not (np.all(np.isfinite(tau_app)) and np.all(np.isfinite(state.theta))):
            status, message, done = "diverged", f"non-finite torque or estimate at t = {t:.6g} s: tau = {tau_app}", k + 1
            break
        q, dq = integrate_held(plant, t, q, dq, tau_app, Tc, nsub)
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(dq))):
            status, message, done = "diverged", f"non-finite state at t = {t + Tc:.6g} s: q = {q}, dq = {dq}", k + 1
            break
        if show and k % max(1, N // 50) == 0:
            _progress(k / N, time.monotonic() - t_wall)
    if show:
        _progress(1.0, time.monotonic() - t_wall, end=True)
    times = np.arange(done) * Tc
    log = {k: v[:done] for k, v in log.items()}
    V = lyapunov_function(D, plant, times, t0_log[:done], log) if view is not None else None
    return Result(scenario=scenario, controller=D.name, design=D, t=times, t0=t0_log[:done],
                  V=V, status=status, message=message, complete=(done == N), **log)


def _progress(frac: float, elapsed: float, end: bool = False) -> None:
    bar = "#" * int(30 * frac)
    sys.stderr.write(f"\r  [{bar:<30}] {100 * frac:5.1f}%  {elapsed:6.1f} s")
    if end:
        sys.stderr.write("\n")
    sys.stderr.flush()

