"""``tvadapt robustness SCENARIO --margins``: the largest delay and the slowest slew limit each controller survives.

The fault matrix (``tvadapt.experiments._robustness``) runs fixed levels; this searches for the level where each
controller leaves the run envelope, so a user knows the margin before putting a design on hardware.
A run *survives* when it completes with status ``ok`` (it stayed inside the envelope of
``robustness.envelope``: ``|q| <= sup|q_d| + pi``, ``|dq| <= sup|dq_d| + 100`` on the controlled
joints) and nothing in it (``q, dq, tau, theta``) is non-finite. The tracking error at the margin is
reported beside it: surviving is not tracking well.

Designs searched, per controller (docs/reliability.md, "Margins"):

- ``own``: the scenario's gains, ``lookahead = 0``;
- ``lookahead``: the same gains, ``control.gains.lookahead = delay`` (every controller has it,
  docs/method.md (L1)-(L3));
- ``gains x f`` and ``lookahead, gains x f``: without and with lookahead, the loop re-tuned for a lower bandwidth,
  ``omega_0 -> f omega_0``: ``Kv`` and ``Lambda`` times ``f`` and the disturbance gains
  ``gamma.dX[j]`` times ``f^(j+2)`` (the pole placement of the built-in scenarios: ``Kv ~ omega_0``,
  ``G_l0 ~ omega_0^2``, ``G_l1 ~ omega_0^3``, ...), for each ``f`` of ``factors``.

Delay: every ``loop.delay`` in ``0..max_delay`` is run; the margin is the largest ``d`` such that
``0..d`` all survive. Slew: ``loop.rate_limit`` on the controlled joints is ``x`` times the
controller's own fault-free 99th percentile of ``|dtau/dt|`` per joint (the fault matrix's unit),
and ``x`` is bisected on a log scale between ``SLEW_LO`` and ``SLEW_HI``; the margin is the
smallest surviving ``x`` found, with the largest failing one beside it (the bisection assumes that
a faster slew survives whenever a slower one does; the report gives both ends so it can be checked).
"""

from __future__ import annotations

import json
import math
import re
import sys

import numpy as np

from .._errors import ScenarioError
from .._files import write_text_atomic
from .._paths import check_out, component, inside
from ..scenarios._io import with_settings
from ._robustness import scenario_and_controllers

MAX_DELAY = 8  # samples searched by default
DELAY_CAP = 200  # the largest --margins MAX_DELAY accepted
FACTORS = (0.5, 0.25, 0.125)  # bandwidth factors f of the lower-gain designs
SLEW_LO, SLEW_HI = 1e-3, 10.0  # rate limit as a fraction of the fault-free p99 torque rate
SLEW_STEPS = 12  # bisection steps on log(x): (log 1e4) / 2^12, a ratio of 1.002 between the ends
_DISTURBANCE = re.compile(r"d[0-9]+")


def parse_factors(text) -> tuple[float, ...]:
    """``--gain-factors 0.5,0.25``: each factor a number with 0 < f <= 1."""
    if isinstance(text, (list, tuple)):
        items = list(text)
    else:
        items = [s.strip() for s in str(text).split(",") if s.strip()]
    if not items:
        raise ScenarioError(f"--gain-factors: needs at least one factor 0 < f <= 1, got {text!r}")
    out = []
    for s in items:
        try:
            f = float(s)
        except (TypeError, ValueError):
            raise ScenarioError(f"--gain-factors: {s!r} is not a number (a comma-separated list of factors 0 < f <= 1)") from None
        if isinstance(s, bool) or not (0.0 < f <= 1.0):
            raise ScenarioError(f"--gain-factors: each factor must satisfy 0 < f <= 1, got {s!r}")
        out.append(f)
    return tuple(out)


def check_max_delay(max_delay) -> int:
    if isinstance(max_delay, bool) or not isinstance(max_delay, (int, np.integer)) or not 0 <= max_delay <= DELAY_CAP:
        raise ScenarioError(f"--margins: the largest delay to search must be an integer 0 <= MAX_DELAY <= {DELAY_CAP} (samples), "
                            f"got {max_delay!r}")
    return int(max_delay)


def scaled_gains(sc, controller: str, factor: float) -> dict:
    """``[controllers.NAME]`` settings re-tuning ``controller``'s design for ``omega_0 -> factor omega_0``."""
    from ..controllers._build import effective_gains
    if factor == 1.0:
        return {}
    g = effective_gains(sc, controller)
    key = f"controllers.{controller}"
    s = {}
    if g.Kv:
        s[f"{key}.Kv"] = [float(k) * factor for k in g.Kv]
    if g.Lambda:
        s[f"{key}.Lambda"] = [float(k) * factor for k in g.Lambda]
    for name, vals in (g.gamma or {}).items():
        if _DISTURBANCE.fullmatch(name) and isinstance(vals, (list, tuple)):
            s[f"{key}.gamma.{name}"] = [float(v) * factor ** (j + 2) for j, v in enumerate(vals)]
    return s


def survives(fig: dict, tolerance: float | None = None) -> bool:
    """Complete, status ok (inside the envelope), finite; and, with ``tolerance`` (rad), peak settled error <= it on every joint."""
    if not (fig["status"] == "ok" and bool(fig["complete"]) and bool(fig["finite"])):
        return False
    if tolerance is None:
        return True
    e = _err(fig)
    return bool(e) and all(x is not None and x <= tolerance for x in e)


def check_tolerance(tolerance) -> float | None:
    if tolerance is None:
        return None
    if isinstance(tolerance, bool) or not isinstance(tolerance, (int, float)) or not (0.0 < tolerance < 1e3):
        raise ScenarioError(f"--tolerance: must be a number of radians, 0 < tolerance < 1000, got {tolerance!r}")
    return float(tolerance)


class Runner:
    """Runs of one scenario (with the robustness envelope) and controller, memoised by their settings."""

    def __init__(self, sc, controller: str, tolerance: float | None = None):
        from ._robustness import envelope
        env = envelope(sc)
        self.sc = with_settings(sc, env) if env else sc
        self.envelope = env
        self.controller = controller
        self.tolerance = tolerance
        self.runs = 0
        self._memo: dict = {}

    def figures(self, settings: dict) -> dict:
        from ..simulation._loop import simulate
        from ._robustness import _figures
        key = json.dumps(settings, sort_keys=True)
        if key not in self._memo:
            sc = with_settings(self.sc, dict(settings)) if settings else self.sc
            self._memo[key] = _figures(simulate(sc, self.controller, progress=False))
            self.runs += 1
        return self._memo[key]

    def delay_settings(self, delay: int, lookahead: bool, factor: float) -> dict:
        s = {"loop.delay": int(delay)}
        if lookahead:
            s["control.gains.lookahead"] = int(delay)
            s[f"controllers.{self.controller}.lookahead"] = int(delay)  # a per-controller lookahead would win otherwise
        s.update(scaled_gains(self.sc, self.controller, factor))
        return s

    def slew_settings(self, x: float, reference: dict, factor: float) -> dict:
        from ._robustness import _controlled
        controlled = set(_controlled(self.sc))
        n = len(reference["torque_rate_p99"])
        s = {"loop.rate_limit": [max(x * reference["torque_rate_p99"][j], 1e-6) if j in controlled else 1e300 for j in range(n)]}
        s.update(scaled_gains(self.sc, self.controller, factor))
        return s


def _err(fig: dict):
    v = fig["peak_error_settled"] or fig["peak_error"]
    return None if v is None else [None if (x is None or not math.isfinite(x)) else float(x) for x in v]


def delay_margin(runner: Runner, max_delay: int, lookahead: bool, factor: float) -> dict:
    """Every delay 0..max_delay; the margin is the largest d with 0..d all surviving (-1: none)."""
    ok = []
    figs = {}
    for d in range(max_delay + 1):
        figs[d] = runner.figures(runner.delay_settings(d, lookahead and d > 0, factor))
        ok.append(survives(figs[d], runner.tolerance))
    margin = -1
    while margin + 1 <= max_delay and ok[margin + 1]:
        margin += 1
    first_fail = margin + 1 if margin < max_delay else None
    return {
        "lookahead": lookahead, "factor": factor,
        "largest_delay": margin,
        "beyond_search": margin == max_delay,  # survived every delay searched: the margin is at least max_delay
        "first_failing_delay": first_fail,
        "fails_at": None if first_fail is None else figs[first_fail]["stopped_at"],
        "surviving_delays": [d for d in range(max_delay + 1) if ok[d]],
        "error_at_margin": None if margin < 0 else _err(figs[margin]),
    }


def slew_margin(runner: Runner, factor: float, lo: float = SLEW_LO, hi: float = SLEW_HI, steps: int = SLEW_STEPS) -> dict:
    """The smallest rate limit (fraction of the fault-free p99 torque rate) that survives, by log bisection."""
    reference = runner.figures(scaled_gains(runner.sc, runner.controller, factor))
    out = {"factor": factor, "reference_survives": survives(reference, runner.tolerance),
           "torque_rate_p99": reference["torque_rate_p99"], "search": [lo, hi]}
    if not out["reference_survives"]:
        return {**out, "smallest_surviving": None, "largest_failing": None, "note": "the fault-free run does not survive"}

    def ok(x):
        return survives(runner.figures(runner.slew_settings(x, reference, factor)), runner.tolerance)

    if not ok(hi):
        return {**out, "smallest_surviving": None, "largest_failing": hi, "note": f"fails even at {hi:g} x the p99 rate"}
    if ok(lo):
        return {**out, "smallest_surviving": lo, "largest_failing": None, "note": f"survives down to {lo:g} x the p99 rate"}
    a, b = math.log(lo), math.log(hi)  # fails at a, survives at b
    for _ in range(steps):
        m = 0.5 * (a + b)
        if ok(math.exp(m)):
            b = m
        else:
            a = m
    x_ok, x_fail = math.exp(b), math.exp(a)
    fig = runner.figures(runner.slew_settings(x_ok, reference, factor))
    return {**out, "smallest_surviving": x_ok, "largest_failing": x_fail,
            "rate_limit": runner.slew_settings(x_ok, reference, factor)["loop.rate_limit"],
            "error_at_margin": _err(fig), "note": ""}


def margins(scenario, controllers=None, max_delay: int = MAX_DELAY, factors=FACTORS, settings=(), out=None,
            tolerance: float | None = None, log=None) -> dict:
    """The delay and slew margins of each controller (module docstring); written to ``out/<name>-margins.{json,md}`` if ``out``."""
    log = log or sys.stderr
    max_delay = check_max_delay(max_delay)
    factors = parse_factors(factors)
    tolerance = check_tolerance(tolerance)
    sc, controllers = scenario_and_controllers(scenario, controllers, settings)
    if out is not None:
        out = check_out(out)
        component(sc.name, "name")
        json_path, md_path = inside(out, f"{sc.name}-margins.json"), inside(out, f"{sc.name}-margins.md")
    log.write(f"tvadapt robustness --margins: {sc.name}, delay 0..{max_delay}, gain factors {', '.join(f'{f:g}' for f in factors)}, "
              f"{len(controllers)} controller(s)"
              + (f", peak settled error <= {tolerance:g} rad" if tolerance is not None else "") + "\n")
    rows = []
    env = {}
    for c in controllers:
        r = Runner(sc, c, tolerance)
        env = r.envelope
        delays = [delay_margin(r, max_delay, False, 1.0), delay_margin(r, max_delay, True, 1.0)]
        for f in factors:
            if f != 1.0:
                delays += [delay_margin(r, max_delay, False, f), delay_margin(r, max_delay, True, f)]
        slews = [slew_margin(r, 1.0)] + [slew_margin(r, f) for f in factors if f != 1.0]
        rows.append({"controller": c, "delay": delays, "slew": slews, "runs": r.runs})
        log.write(f"  {c:<22} largest delay: own {_d(delays[0])}, lookahead {_d(delays[1])}"
                  + "".join(f", {'lookahead ' if d['lookahead'] else ''}x{d['factor']:g} {_d(d)}" for d in delays[2:])
                  + f"; slowest slew (x p99 rate): own {_x(slews[0]['smallest_surviving'])}"
                  + "".join(f", x{s['factor']:g} {_x(s['smallest_surviving'])}" for s in slews[1:])
                  + f" ({r.runs} runs)\n")
    report = {"scenario": sc.name, "duration": sc.loop.duration, "Ts": sc.loop.Ts, "seed": sc.seed, "max_delay": max_delay,
              "tolerance": tolerance, "factors": list(factors), "envelope": env, "slew_search": [SLEW_LO, SLEW_HI, SLEW_STEPS], "controllers": rows}
    if out is not None:
        from ._robustness import _clean
        write_text_atomic(json_path, json.dumps(_clean(report), indent=2, allow_nan=False) + "\n")
        write_text_atomic(md_path, to_markdown(report))
        log.write(f"  -> {md_path}, {json_path}\n")
    return report


def _d(d: dict) -> str:
    if d["largest_delay"] < 0:
        return "none"
    return f">= {d['largest_delay']}" if d["beyond_search"] else str(d["largest_delay"])


def _x(x) -> str:
    return "-" if x is None else f"{x:.3g}"


def _e(v) -> str:
    return "-" if not v else ", ".join("-" if x is None else f"{x:.1e}" for x in v)


def to_markdown(report: dict) -> str:
    fs = [f for f in report["factors"] if f != 1.0]
    head = "| controller | own | lookahead | " + " | ".join(f"gains x{f:g} | lookahead, gains x{f:g}" for f in fs) + " |"
    lines = [f"# Margins: {report['scenario']}", "",
             f"{report['duration']:g} s runs, Ts = {report['Ts']:g} s, seed {report['seed']}. A run survives when it completes "
             "with status ok (inside the robustness envelope) and nothing is non-finite"
             + (f", and its peak tracking error after settling is at most {report['tolerance']:g} rad" if report.get("tolerance") else "")
             + "; the peak tracking error after settling at the margin is in brackets (rad).", "",
             f"## Largest delay survived (samples, 0..{report['max_delay']} searched; every smaller delay survives too)", "",
             head, "|---|---|---|" + "---|---|" * len(fs)]
    for row in report["controllers"]:
        lines.append(f"| {row['controller']} | " + " | ".join(f"{_d(d)} ({_e(d['error_at_margin'])})" for d in row["delay"]) + " |")
    lines += ["", "## Slowest slew limit survived (x the controller's fault-free 99th percentile torque rate; N m/s per joint)", "",
              "| controller | own design | " + " | ".join(f"gains x{f:g}" for f in fs) + " |", "|---|---|" + "---|" * len(fs)]
    for row in report["controllers"]:
        cells = []
        for s in row["slew"]:
            if s["smallest_surviving"] is None or s.get("rate_limit") is None:
                cells.append(s["note"] or "-")
            else:
                lim = ", ".join(f"{v:.3g}" for v in s["rate_limit"] if v < 1e299)
                cells.append(f"{s['smallest_surviving']:.3g} ({lim} N m/s; fails at {s['largest_failing']:.3g}; "
                             f"e {_e(s['error_at_margin'])})")
        lines.append(f"| {row['controller']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
