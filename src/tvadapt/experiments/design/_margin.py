"""One design's evaluation: its run and its margin runs, and the energy the refinement minimises.

A design is accepted when (docs/design.md, "Constraints"):

1. its run finishes (status ok, complete), its estimates stay in their sets (P <= 1 (13) at
   every sample) and every controlled joint's **command** stays within ``loop.torque_limit``
   before saturation (``peak_torque_command``, as ``tvadapt tune``);
2. each **margin run** still runs: ``delay + 1`` (one more sample of computation delay than the
   scenario states, the design unchanged), ``centres -30%`` and ``centres +30%`` (every
   estimated parameter's set centre, its initial estimate with it, and the nominal values of the
   controllers that use them, scaled by 0.7 and 1.3). "Still runs" is: finishes inside the
   envelope of ``tvadapt robustness`` (|q| <= sup|q_d| + pi, |dq| <= sup|dq_d| + 100 on the
   controlled joints), nothing non-finite, the command within the torque limit, and a peak error
   after settling at most ``MARGIN_FACTOR`` times the design's own (a loop that the extra delay
   makes unstable shows as a command at the limit or an error that grows by decades; a torque
   limit alone would hide it by clipping).

Energy: the largest peak error after settling over the controlled joints (rad) when all of that
holds (with a **tool** link, ``tvadapt design --tool LINK`` on a URDF chain: the peak position error of that link
after settling, |p(q) - p(q_d)| in m by the chain's forward kinematics, instead; the margin runs' 10x bound on it
too), else ``PENALTY (1 + violation)`` with the violation graded (how far the commands exceed
the limits, how far the margin errors exceed their bound), so the search is pulled back.
"""

from __future__ import annotations

import copy
import math
import time

PENALTY = 1e6
FAILED = 1e3
MARGIN_FACTOR = 10.0
CENTRE_FACTORS = (0.7, 1.3)
MARGINS = ("delay + 1", "centres -30%", "centres +30%")


def margin_data(data: dict, controller: str, which: str, envelope: dict) -> dict:
    """The scenario (plain dict) of one margin run of ``controller``."""
    d = copy.deepcopy(data)
    from ...scenarios._io import set_path
    for k, v in envelope.items():
        set_path(d, k.split("."), v)
    if which == "delay + 1":
        d["loop"]["delay"] = int(d["loop"].get("delay", 0)) + 1
        return d
    f = CENTRE_FACTORS[0] if which == "centres -30%" else CENTRE_FACTORS[1]
    own = d.setdefault("controllers", {}).setdefault(controller, {})
    shared = d.get("control", {}).get("gains", {})
    params = list((own.get("nominal") or shared.get("nominal") or {}).keys())
    sets = own.get("sets") or shared.get("sets") or {}
    initial = own.get("initial") or {}
    new_sets = copy.deepcopy(sets)
    for k in params:
        if k in new_sets:
            new_sets[k]["centre"][0] *= f
        if k in initial and initial[k]:
            initial[k][0] *= f
    if sets:
        own["sets"] = new_sets
    nominal = dict(own.get("nominal") or shared.get("nominal") or {})
    own["nominal"] = {k: v * f for k, v in nominal.items()}
    return d


def tool_error(result, tool: str) -> tuple[float, float]:
    """(peak, RMS) after settling of |p_tool(q) - p_tool(q_d)| (m): the tool link's position error by forward kinematics."""
    import numpy as np
    model = result.scenario.plant.model
    sel = result.t >= result.scenario.loop.settle_time
    if not sel.any():
        return math.nan, math.nan
    with np.errstate(all="ignore"):
        e = np.linalg.norm(model.link_position(result.q[sel], tool) - model.link_position(result.qd[sel], tool), axis=1)
    if not np.all(np.isfinite(e)):
        return math.inf, math.inf
    return float(e.max()), float(np.sqrt(np.mean(e ** 2)))


def figures(result, seconds: float, metrics: dict | None = None, tool: str | None = None) -> dict:
    """What the design (and ``tvadapt run``'s table) reports of one run (per controlled joint); ``metrics`` if already computed;
    with ``tool``, also that link's position error after settling (:func:`tool_error`)."""
    import numpy as np
    m = metrics
    if m is None:
        with np.errstate(all="ignore"):  # a diverged run's metrics overflow on the way; its status says so
            m = result.metrics()
    idx = [int(j) for j in result.design.joints]
    finite = bool(all(np.all(np.isfinite(a)) for a in (result.q, result.dq, result.tau, result.theta)))

    def pick(key, per_joint):
        v = m.get(key)
        if v is None:
            return None
        return [v[j] for j in idx] if per_joint else list(v)

    out = {"status": result.status, "complete": bool(result.complete), "finite": finite, "message": result.message,
            "peak_error_settled": pick("peak_error_settled", False), "rms_error_settled": pick("rms_error_settled", False),
            "peak_torque": pick("peak_torque", True), "torque_variation_per_s": pick("torque_variation_per_s", True),
            "peak_torque_command": pick("peak_torque_command", True), "saturated_fraction": pick("saturated_fraction", True),
            "peak_robust_term": pick("peak_robust_term", False),
            "estimates_within_sets": bool(m["estimates_within_sets"]), "estimate_excursion": m.get("estimate_excursion") or {},
            "seconds": seconds}
    if tool is not None:
        out["tool"] = tool
        out["peak_tool_error_settled"], out["rms_tool_error_settled"] = tool_error(result, tool)
    return out


def run_figures(data: dict, controller: str, tool: str | None = None) -> dict:
    """Validate (this controller only) and run ``data``; an invalid scenario is a figures dict with status ``invalid``."""
    import warnings

    from ..._errors import ScenarioError
    from ...scenarios._scenario import Scenario
    from ...scenarios._schema import from_dict
    from ...scenarios._validate import validate
    from ...simulation._loop import simulate
    t = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sc = from_dict(Scenario, data, "scenario")
            validate(sc, "scenario", only=(controller,))
            result = simulate(sc, controller, progress=False)
    except ScenarioError as exc:
        return {"status": "invalid", "complete": False, "finite": False, "message": str(exc), "seconds": time.perf_counter() - t}
    return figures(result, time.perf_counter() - t, tool=tool)


def evaluate(data: dict, controller: str, envelope: dict, margins=MARGINS, tool: str | None = None) -> dict:
    """The design's run and its margin runs (``margins``, a subset of :data:`MARGINS`): {"run": figures, "margins": {name: figures}};
    ``tool``: a link whose position error after settling is the energy (:func:`score`)."""
    run = run_figures(data, controller, tool)
    out = {"run": run, "margins": {}}
    if not _finished(run):
        return out  # no margins for a design that does not run itself
    for which in margins:
        out["margins"][which] = run_figures(margin_data(data, controller, which, envelope), controller, tool)
    return out


def _finished(f: dict) -> bool:
    return f.get("status") == "ok" and bool(f.get("complete")) and bool(f.get("finite"))


def error_of(f: dict) -> float:
    """The error a design is scored by: the tool's peak position error (m) when a tool is given, else the largest peak
    error after settling over the controlled joints (rad); inf when there is none."""
    if "peak_tool_error_settled" in f:
        e = f["peak_tool_error_settled"]
        return e if e is not None and math.isfinite(e) else math.inf
    return _worst(f.get("peak_error_settled") or [])


def _worst(v) -> float:
    if not v or any(x is None or not math.isfinite(x) for x in v):
        return math.inf
    return max(v)


def _command_excess(f: dict, limit) -> float:
    if not limit:
        return 0.0
    cmd = f.get("peak_torque_command") or []
    return sum(max(0.0, c / lim - 1.0) for c, lim in zip(cmd, limit, strict=False))


def score(ev: dict, limit) -> tuple[float, bool, str]:
    """(energy, accepted, why not) of an :func:`evaluate` result; ``limit`` the torque limits of the controlled joints."""
    run = ev["run"]
    if not _finished(run):
        return PENALTY * (1.0 + 2 * FAILED), False, f"run {run.get('status')}: {run.get('message', '')}"[:160]
    why, violation = [], 0.0
    err = error_of(run)
    if not math.isfinite(err):
        return PENALTY * (1.0 + 2 * FAILED), False, "no error after settling"
    if not run["estimates_within_sets"]:
        why.append("estimates left their sets")
        violation += 1.0
    x = _command_excess(run, limit)
    if x > 0:
        why.append(f"command {max(run['peak_torque_command']):.4g} N m over the limit")
        violation += x
    for name, f in ev["margins"].items():
        if not _finished(f):
            why.append(f"{name}: {f.get('status')}")
            violation += FAILED
            continue
        x = _command_excess(f, limit)
        if x > 0:
            why.append(f"{name}: command over the limit")
            violation += x
        e = error_of(f)
        if not e <= MARGIN_FACTOR * err:
            why.append(f"{name}: error {e:.3g} > {MARGIN_FACTOR:g} x {err:.3g}")
            violation += math.log10(e / (MARGIN_FACTOR * err)) if math.isfinite(e) and e > 0 else FAILED
    if why:
        return PENALTY * (1.0 + violation), False, "; ".join(why)
    return err, True, ""
