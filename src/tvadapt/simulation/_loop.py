"""The sampled-data loop: plant (RK4 substeps) -> sensing -> controller -> ZOH -> plant."""

from __future__ import annotations

import functools
import sys
import time
import weakref

import numpy as np

from .._errors import ScenarioError
from ..controllers._build import build_design
from ..controllers._design import Design
from ..controllers._lyapunov import lyapunov_function
from ..engine import _kernel as kernel
from ..engine._pack import design_arrays, log_arrays, loop_arrays
from ..scenarios._scenario import Scenario
from ..scenarios._validate import check_loop
from ._bounds import warn_exceeded_bounds
from ._engines import kernel_for, note
from ._memory import check_memory
from ._result import Result
from ._status import reflex_message, refused_message, state_message


def simulate(scenario: Scenario, controller: str | None = None, progress: bool | None = None,
             engine: str = "auto") -> Result:
    """Run ``scenario`` with ``controller`` (default: the scenario's) and return the Result.

    ``engine``: ``"auto"`` (compiled when numba is importable and the models compile, else the
    uncompiled path with a one-line note), ``"compiled"`` or ``"python"``; both paths run the
    same functions (:mod:`tvadapt.engine._kernel`) and give bitwise identical Results.
    A run whose torque, estimates or state turn non-finite, or whose state leaves
    ``loop.position_limit``/``loop.velocity_limit``, stops there with ``status = "diverged"``,
    the time and values in ``message``, and the partial record kept (``complete = False``); a command over
    ``loop.torque_rate_limit`` stops it with ``status = "reflex"`` (the robot's torque-rate reflex).
    """
    if engine not in ("auto", "compiled", "python"):
        raise ValueError(f"engine must be 'auto', 'compiled' or 'python', got {engine!r}")
    if scenario.plant_spec.simulator == "mujoco":  # the plant integrated by MuJoCo, same loop (tvadapt.simulation._mujoco)
        from ._mujoco import simulate_mujoco
        return simulate_mujoco(scenario, controller, progress, engine)
    # overflow on the way to a divergence is expected and reported through the status
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        return _simulate(scenario, controller, progress, engine)


_DESIGNS: dict[int, tuple] = {}  # id(scenario) -> (weak reference, {controller: Design}): see design_of


def design_of(scenario: Scenario, controller: str | None) -> Design:
    """The Design of ``controller`` for ``scenario``, derived once per scenario object and kept while it lives.

    A Scenario is immutable (a frozen dataclass; a changed one is a new object, ``dataclasses.replace``), and its
    plant is already derived once (``Scenario.plant``). So a scenario simulated again, as a sweep's repeated run or
    a benchmark does, is not designed again (about 0.2-0.9 ms of Python, more with a cold cache after a long run),
    as a loop written by hand derives its gains once. A design that fails is not kept: the error is raised again."""
    key = id(scenario)
    got = _DESIGNS.get(key)
    if got is None or got[0]() is not scenario:
        got = (weakref.ref(scenario), {})
        _DESIGNS[key] = got
        weakref.finalize(scenario, _DESIGNS.pop, key, None)  # before the id can be reused
    designs = got[1]
    D = designs.get(controller)
    if D is None:
        D = designs[controller] = build_design(scenario, controller, scenario.plant)
    return D


def _simulate(scenario: Scenario, controller: str | None, progress: bool | None, engine: str) -> Result:
    nsub = check_loop(scenario)
    L = scenario.loop
    plant = scenario.plant
    D = design_of(scenario, controller)
    if L.torque_limit and len(L.torque_limit) != plant.n:
        raise ScenarioError(f"loop.torque_limit: needs {plant.n} entries (one per plant joint)")
    limit = np.asarray(L.torque_limit, float) if L.torque_limit else None
    check_memory(scenario, plant, D, nsub)  # refused with the number before any table is allocated
    LA = loop_arrays(scenario, plant, D, nsub, limit)
    DA = design_arrays(D)
    N, n, nc, nth, m = LA.N, plant.n, D.joints.shape[0], D.n_theta, D.model.m
    out = log_arrays(N, n, nc, nth, m)
    K = kernel_for(plant.model, D.model, engine)
    show = sys.stderr.isatty() if progress is None else progress
    t_wall = time.monotonic()
    try:
        done, code = K.run_loop(DA, LA, out)
    except Exception as exc:
        if not K.compiled or engine == "compiled" or not _is_numba_error(exc):
            raise
        note(f"the models {plant.model.name!r}/{D.model.name!r} do not compile with numba ({type(exc).__name__}); "
              "running the uncompiled loop")
        K = kernel_for(plant.model, D.model, "python")
        out = log_arrays(N, n, nc, nth, m)
        done, code = K.run_loop(DA, LA, out)
    if show:
        _progress(1.0, time.monotonic() - t_wall, end=True)
    status, message = _status(code, done, D.Ts, out, LA)
    times = np.arange(done) * D.Ts
    log = {k: getattr(out, k)[:done] for k in ("q", "dq", "q_meas", "dq_meas", "tau", "tau_cmd", "robust", "s",
                                                "theta", "phi_hat", "d_hat")}
    log["qd"] = LA.qd_tab[:done].copy()
    log["dqd"] = LA.dqd_tab[:done].copy()
    t0 = out.t0[:done]
    V = None
    if LA.view_mode:
        log["phi_true"] = out.phi_true[:done]
        log["d_true"] = out.d_true[:done]
        kinetic = out.V_kinetic[:done]
        V = functools.partial(lyapunov_function, D, plant, times, t0, log, kinetic=kinetic)  # computed when read
        warn_exceeded_bounds(D, log["phi_true"], log["d_true"])  # the declared c_p, c_r against the run
    return Result(scenario=scenario, controller=D.name, design=D, t=times, t0=t0,
                  V=V, status=status, message=message, complete=(done == N), **log)  # type: ignore[arg-type]  # V on demand


def _is_numba_error(exc: Exception) -> bool:
    try:
        from numba.core.errors import NumbaError
    except ImportError:  # pragma: no cover
        return False
    return isinstance(exc, NumbaError)


def _status(code: int, done: int, Tc: float, out, LA) -> tuple[str, str]:
    if code == kernel.OK:
        return "ok", ""
    t = (done - 1) * Tc
    if code == kernel.NONFINITE_TORQUE:
        return "diverged", f"non-finite torque or estimate at t = {t:.6g} s: tau = {out.tau[done - 1]}"
    if code == kernel.REFUSED:
        return "diverged", refused_message(t, out.q_meas[done - 1], out.dq_meas[done - 1])
    if code == kernel.REFLEX:
        return "reflex", reflex_message(done, Tc, out.tau_cmd, LA.torque_rate_limit)
    return "diverged", state_message(code, done, Tc, out.q_end, out.dq_end, LA)


def _progress(frac: float, elapsed: float, end: bool = False) -> None:
    bar = "#" * int(30 * frac)
    sys.stderr.write(f"\r  [{bar:<30}] {100 * frac:5.1f}%  {elapsed:6.1f} s")
    if end:
        sys.stderr.write("\n")
    sys.stderr.flush()

