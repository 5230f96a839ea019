"""``tvadapt robustness SCENARIO``: a fixed fault matrix, run per controller, reported.

The paper's controller is meant for hardware; how it behaves under noise, quantisation, delay,
lost samples and saturation is measured here, not assumed. Each fault is a set of scenario keys
(all seeded: the random ones draw from ``numpy.random.default_rng(scenario.seed)``), applied on
top of the scenario; a fault whose keys this installation's schema lacks is listed as skipped.
Levels are fixed (docs/reliability.md); the saturation and rate-limit levels are fractions of
the controller's own fault-free peak torque and (99th percentile) torque rate, so they bite for
every controller. Every run has an envelope on the controlled joints (``loop.position_limit``,
``loop.velocity_limit``, where the schema has them): a run that leaves it, or whose values turn
non-finite, stops with status ``diverged``, and the report says so; a blown-up run is never
reported as a finite success.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import sys
import warnings
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from .._errors import BoundExceededWarning, ScenarioError
from .._files import write_text_atomic
from .._paths import check_out, component, inside
from ..controllers._registry import CONTROLLER_NAMES
from ..scenarios import scenario as load_scenario
from ..scenarios._io import with_settings
from ..scenarios._schema import Loop, Signal, to_dict

SATURATION = 0.8  # torque limit = this x the fault-free peak |tau| per joint
RATE_LIMIT = 0.8  # slew limit = this x the fault-free 99th percentile of |dtau/dt| per joint (80 %, like the torque limit)
ENVELOPE_POSITION = math.pi  # rad beyond sup |q_d| on a controlled joint: the run has diverged
ENVELOPE_VELOCITY = 100.0  # rad/s beyond sup |dq_d| on a controlled joint: the run has diverged
JUMP = -0.1  # sudden change of every true parameter at mid-run, as a fraction of its mean (a payload dropped)


@dataclasses.dataclass(frozen=True)
class Fault:
    name: str
    description: str
    needs: tuple[str, ...] = ()  # [loop] keys, or "plant ramps", this fault needs in the schema


FAULTS = (
    Fault("none", "no fault (reference)"),
    Fault("position-noise", "white Gaussian noise on the measured positions, std 1e-4 rad", ("position_noise",)),
    Fault("quantisation", "encoder of 2^14 = 16384 counts per revolution (3.8e-4 rad steps)", ("counts_per_rev",)),
    Fault("velocity-difference", "velocity from the backward difference of the measured position, 100 Hz low-pass",
          ("velocity", "velocity_cutoff")),
    Fault("delay-1", "one sample of computation delay", ("delay",)),
    Fault("delay-2", "two samples of computation delay", ("delay",)),
    Fault("dropout", "5 % of the torque commands lost (the last torque held)", ("dropout_probability",)),
    Fault("saturation", f"actuator saturation at {SATURATION:g} x the fault-free peak torque", ("torque_limit",)),
    Fault("rate-limit", f"torque slew limit at {RATE_LIMIT:g} x the fault-free torque rate (99th percentile)", ("rate_limit",)),
    Fault("parameter-jump", f"every true parameter jumps by {JUMP:+.0%} of its mean at mid-run (payload dropped)", ("plant ramps",)),
    Fault("spikes", "sensor spikes: per sample and joint, probability 0.002 of a +-0.01 rad outlier",
          ("spike_probability", "spike_size")),
)


def available(fault: Fault) -> bool:
    loop_keys = {f.name for f in dataclasses.fields(Loop)}
    for k in fault.needs:
        if k == "plant ramps":
            if "ramps" not in {f.name for f in dataclasses.fields(Signal)}:
                return False
        elif k not in loop_keys:
            return False
    return True


def fault_settings(fault: Fault, sc, reference: dict | None) -> dict:
    """The scenario keys of ``fault``; ``reference`` is the fault-free run's figures (levels relative to it)."""
    name = fault.name
    if name == "none":
        return {}
    if name == "position-noise":
        return {"loop.position_noise": 1e-4}
    if name == "quantisation":
        return {"loop.counts_per_rev": 2**14}
    if name == "velocity-difference":
        return {"loop.velocity": "difference", "loop.velocity_cutoff": 100.0}
    if name == "delay-1":
        return {"loop.delay": 1}
    if name == "delay-2":
        return {"loop.delay": 2}
    if name == "dropout":
        return {"loop.dropout_probability": 0.05}
    if name in ("saturation", "rate-limit"):
        assert reference is not None  # these faults are set from the reference run
        # on the controlled joints only: an open-loop joint's torque is the scenario's, not the controller's
        controlled = set(_controlled(sc))
        n = len(reference["peak_torque"])
        if name == "saturation":
            old = list(sc.loop.torque_limit) or [1e300] * n
            return {"loop.torque_limit": [max(SATURATION * reference["peak_torque"][j], 1e-6) if j in controlled else old[j]
                                          for j in range(n)]}
        return {"loop.rate_limit": [max(RATE_LIMIT * reference["torque_rate_p99"][j], 1e-6) if j in controlled else 1e300
                                    for j in range(n)]}
    if name == "spikes":
        return {"loop.spike_probability": 0.002, "loop.spike_size": 0.01}
    if name == "parameter-jump":
        t_jump = 0.5 * sc.loop.duration
        params = {}
        for k, s in sc.plant_spec.parameters.items():
            d = to_dict(s)
            mean = s.offset if not s.expression else _mean(s, sc.loop.duration)
            d["ramps"] = list(d.get("ramps", [])) + [{"start": t_jump, "duration": 0.0, "change": JUMP * abs(mean)}]
            params[k] = d
        return {"plant.parameters": params}
    raise AssertionError(name)  # pragma: no cover


def _controlled(sc) -> list[int]:
    return [int(j) for j in (sc.control.joints or range(sc.plant.n))]


def envelope(sc) -> dict:
    """Position and velocity limits around the trajectory on the controlled joints (none on the others)."""
    names = {f.name for f in dataclasses.fields(Loop)}
    if not {"position_limit", "velocity_limit"} <= names:
        return {}
    from ..controllers._build import build_design
    D = build_design(sc)
    H = sc.loop.duration
    n = sc.plant.n
    pos, vel = [1e300] * n, [1e300] * n  # never reached: the joints the controller does not close
    for a, j in enumerate(D.joints):
        pos[int(j)] = float(D.desired.derivative_bound(0, H)[a]) + ENVELOPE_POSITION
        vel[int(j)] = float(D.desired.derivative_bound(1, H)[a]) + ENVELOPE_VELOCITY
    return {"loop.position_limit": pos, "loop.velocity_limit": vel}


def _mean(s: Signal, horizon: float) -> float:
    from ..scenarios._signals import SineBank
    return float(SineBank([s]).values(np.linspace(0.0, horizon, 1001))[:, 0].mean())


def _figures(result) -> dict:
    """What the report shows of one run (and what the relative fault levels need)."""
    m = result.metrics()
    arrays = [result.q, result.dq, result.tau, result.theta]
    finite = bool(all(np.all(np.isfinite(a)) for a in arrays))
    steps = np.abs(np.diff(result.tau, axis=0)) / result.design.Ts if result.tau.shape[0] > 1 else np.zeros((1, result.tau.shape[1]))
    return {
        "status": result.status,
        "complete": bool(result.complete),
        "finite": finite,
        "message": result.message,
        "stopped_at": float(result.t[-1]) if result.t.shape[0] else 0.0,
        "peak_error": m["peak_error"],
        "peak_error_settled": m["peak_error_settled"],
        "rms_error_settled": m["rms_error_settled"],
        "peak_torque": m["peak_torque"],
        "peak_torque_rate": [float(x) for x in steps.max(axis=0)],
        "torque_rate_p99": [float(x) for x in np.percentile(steps, 99, axis=0)],
        "torque_variation_per_s": m["torque_variation_per_s"],
        "estimates_within_sets": m["estimates_within_sets"],
    }


def _job(args):
    scenario_text, controller, fault_name, settings = args
    from ..scenarios._io import loads
    from ..simulation._loop import simulate
    sc = loads(scenario_text, "robustness")
    if settings:
        sc = with_settings(sc, {tuple(k.split(".")): v for k, v in settings.items()})
    # a fault violates the law's assumptions on purpose (a parameter jump has no bounded derivative, sensor spikes
    # and delay make the torque jump): the declared c_p, c_r are exceeded by design, so that check stays quiet here
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BoundExceededWarning)
        return controller, fault_name, _figures(simulate(sc, controller, progress=False))


def scenario_and_controllers(scenario, controllers=None, settings=()):
    """The scenario (a name or path, with ``settings`` applied) and the controllers to run (default: all), each checked."""
    sc = load_scenario(scenario)
    if settings:
        sc = with_settings(sc, list(settings))
    controllers = list(controllers or CONTROLLER_NAMES)
    for c in controllers:
        if c not in CONTROLLER_NAMES:
            raise ScenarioError(f"--controller: unknown controller {c!r}; allowed: {', '.join(CONTROLLER_NAMES)}")
    return sc, controllers


def robustness(scenario, controllers=None, out="robustness", workers: int | None = None, settings=(), log=None) -> dict:
    """Run the fault matrix for ``scenario`` and each of ``controllers``; write ``out/<name>.json`` and ``.md``
    (progress to ``log``, default ``sys.stderr`` as it is when called)."""
    log = log or sys.stderr
    from ..scenarios import dumps
    sc, controllers = scenario_and_controllers(scenario, controllers, settings)
    out = check_out(out)
    component(sc.name, "name")  # the report's file names, checked before anything runs
    json_path, md_path = inside(out, f"{sc.name}.json"), inside(out, f"{sc.name}.md")
    faults = [f for f in FAULTS if available(f)]
    skipped = [f for f in FAULTS if not available(f)]
    env = envelope(sc)
    if env:
        sc = with_settings(sc, {tuple(k.split(".")): v for k, v in env.items()})
    text = dumps(sc)
    workers = workers or min(2, os.cpu_count() or 1)
    runs: dict = {}
    log.write(f"tvadapt robustness: {sc.name}, {len(faults)} faults x {len(controllers)} controllers on {workers} worker(s)\n")
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for c, f, fig in pool.map(_job, [(text, c, "none", {}) for c in controllers]):
            runs[(f, c)] = fig
        todo = []
        for fault in faults[1:]:
            for c in controllers:
                s = fault_settings(fault, sc, runs[("none", c)])
                todo.append((text, c, fault.name, s))
        settings_of = {(a[2], a[1]): a[3] for a in todo}
        for i, (c, f, fig) in enumerate(pool.map(_job, todo), 1):
            runs[(f, c)] = fig
            pe = fig["peak_error_settled"] or fig["peak_error"]
            log.write(f"  [{i:3d}/{len(todo)}] {f:<20} {c:<16} peak|e| settled {_fmt(pe)} rad, in sets {fig['estimates_within_sets']}, "
                      f"{fig['status']}{'' if fig['finite'] else ', NON-FINITE'}\n")
    report = {
        "scenario": sc.name,
        "duration": sc.loop.duration,
        "seed": sc.seed,
        "controllers": controllers,
        "envelope": env,
        "faults": [{"name": f.name, "description": f.description} for f in faults],
        "skipped_faults": [{"name": f.name, "description": f.description, "needs": list(f.needs)} for f in skipped],
        "runs": [{"fault": f.name, "controller": c, "settings": settings_of.get((f.name, c), {}), **runs[(f.name, c)]}
                 for f in faults for c in controllers],
    }
    report["all_within_sets"] = all(r["estimates_within_sets"] for r in report["runs"])
    report["all_finite"] = all(r["finite"] for r in report["runs"])
    report["all_ok"] = all(r["status"] == "ok" and r["complete"] for r in report["runs"])
    report["diverged"] = [f"{r['fault']} / {r['controller']}" for r in report["runs"] if r["status"] != "ok"]
    write_text_atomic(json_path, json.dumps(_clean(report), indent=2, allow_nan=False) + "\n")
    write_text_atomic(md_path, to_markdown(report))
    log.write(f"  every estimate in its set: {report['all_within_sets']}; nothing non-finite: {report['all_finite']}; "
              f"all runs ok: {report['all_ok']} -> {out}/{sc.name}.md, {out}/{sc.name}.json\n")
    return report


def _envelope_text(env: dict) -> str:
    if not env:
        return "No run envelope (this installation's schema has no loop.position_limit / velocity_limit)."
    pos = [f"{x:.3g}" for x in env["loop.position_limit"] if x < 1e299]
    vel = [f"{x:.3g}" for x in env["loop.velocity_limit"] if x < 1e299]
    return (f"Run envelope on the controlled joints: |q| <= {', '.join(pos)} rad (sup|q_d| + pi), |dq| <= {', '.join(vel)} rad/s "
            f"(sup|dq_d| + 100); leaving it stops the run as diverged.")


def _clean(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    return x


def _fmt(v) -> str:
    if v is None:
        return "-"
    return ", ".join("-" if x is None else f"{x:.2e}" for x in v)


def to_markdown(report: dict) -> str:
    lines = [f"# Fault matrix: {report['scenario']}", "",
             f"{len(report['runs'])} runs of {report['duration']:g} s, seed {report['seed']}. "
             f"Every estimate in its set: **{report['all_within_sets']}**; nothing non-finite: **{report['all_finite']}**; "
             f"every run complete with status ok: **{report['all_ok']}**"
             + (f" (diverged: {', '.join(report['diverged'])})" if report["diverged"] else "") + ".", "",
             _envelope_text(report["envelope"]), "",
             "| fault | controller | peak e (rad) | peak e settled (rad) | rms e settled (rad) | peak torque (N m) | in sets | finite | status |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in report["runs"]:
        stop = "" if r["complete"] else f" at t = {r['stopped_at']:.3g} s"
        lines.append(f"| {r['fault']} | {r['controller']} | {_fmt(r['peak_error'])} | {_fmt(r['peak_error_settled'])} | "
                     f"{_fmt(r['rms_error_settled'])} | "
                     f"{', '.join('-' if x is None else f'{x:.1f}' for x in r['peak_torque'])} | {r['estimates_within_sets']} | "
                     f"{r['finite']} | {r['status']}{stop} |")
    lines += ["", "## Faults", ""] + [f"- **{f['name']}**: {f['description']}" for f in report["faults"]]
    if report["skipped_faults"]:
        lines += ["", "## Not run (this installation's scenario schema lacks the keys)", ""]
        lines += [f"- **{f['name']}**: {f['description']} (needs {', '.join(f['needs'])})" for f in report["skipped_faults"]]
    return "\n".join(lines) + "\n"
