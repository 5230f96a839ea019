"""The search spaces of the tuner, per controller, in one place (docs/tuning.md states and justifies them).

A search variable is one scenario entry: a gain of ``[controllers.NAME]`` (an entry of a
per-joint or per-coefficient list), or a ``[loop]`` key. Its range is stated relative to the
scenario's own value where the value sets the scale (a gain), and absolutely where physics sets
it (the interval in samples, the velocity filter's cutoff against the sampling rate):

- ``Kv[a]`` (all controllers), log, base x [1/10, 10]: Kv = 4 I w0 places the poles at -w0, so a
  decade either side of the designed w0.
- ``Lambda[a]`` (all), log, base x [1/5, 5]: the sliding-surface corner; 5x nears the sampling rate.
- ``gamma.KEY[i]`` (the adapting entries), log, base x [1e-2, 1e2]: pole placement scales the gain
  of order i as w0^(i+2), so a factor 2.2 in w0 moves l2's gain by 1e2 (a first range of 1e+-3 left
  255 of 400 trials infeasible on paper-two-link with delay).
- ``interval`` (taylor-adaptive), whole samples in [1, 16]: T from one sample to 16; the residue
  bound c T^p / p! grows as T^p.
- ``boundary_layer`` (taylor-adaptive, robust), log, [1e-5, 1e-1] rad/s: 1e-5 is sgn at the
  resolution of s, 0.1 the size of s itself.
- ``loop.velocity_cutoff`` (all, with differenced velocity), log, [10, 1000] Hz: 1000 Hz at 2 ms
  leaves alpha = 4e-6 (unfiltered); 10 Hz lags the 0.5 Hz trajectory by 3 degrees.
- ``lookahead`` (all, with ``loop.delay > 0``, where the version has the delay-aware law), whole
  samples in [0, delay + 1]: the law predicts the sample at which its torque is applied.
- ``prediction`` (all, with ``loop.delay > 0``; ``tvadapt design``'s search only), a choice of ``desired`` (L1) and
  ``model`` (L4): how the state is predicted over the lookahead (kinematically, or through the design model with
  the commands in flight).

The orders p and r are not searched: a changed order needs the derivative bound c_p (c_r) of
that order, which the scenario states for its own order only (the study, ``tvadapt study``,
maps p and r). A gain whose scenario value is 0 (nothing to scale) is not searched. The
scenario's own point (clamped into the ranges: a boundary layer of 0 becomes 1e-5, an unfiltered
velocity 1000 Hz) is the first member of the initial population, so a tune never reports a
point worse than the scenario's gains when those are feasible.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from ..._errors import ScenarioError
from ...controllers._build import build_design, control_period, effective_gains
from ...controllers._registry import family
from ...scenarios._scenario import Scenario
from ...scenarios._schema import Gains

KV_FACTOR = 10.0
LAMBDA_FACTOR = 5.0
GAMMA_FACTOR = 1e2
INTERVAL_SAMPLES = (1, 16)
BOUNDARY_LAYER = (1e-5, 1e-1)  # rad/s
VELOCITY_CUTOFF = (10.0, 1000.0)  # Hz
PREDICTIONS = ("desired", "model")  # the prediction over the lookahead: (L1), (L4)


@dataclass(frozen=True)
class Var:
    """One search variable: ``key`` a dotted scenario key, ``index`` the entry of a list value (None: a scalar).

    ``scale``: ``"log"`` (searched in log10), ``"linear"`` or ``"int"`` (whole numbers); ``unit``:
    the value set is ``unit * x`` (the interval: x samples of ``unit = Ts`` seconds).
    """

    name: str  # the trials table's column, e.g. "Kv[0]", "gamma.d1[1]", "interval_samples"
    key: str
    index: int | None
    lo: float
    hi: float
    scale: str
    unit: float = 1.0
    base: float | None = None  # the scenario's own value (in the variable's unit), clamped into [lo, hi]
    choices: tuple[str, ...] = ()  # scale "choice": the value is choices[x], x a whole number in [0, len - 1]

    def start(self) -> float:
        """The search coordinate of the scenario's own value (the first member of the initial population)."""
        b = self.lo if self.base is None else min(max(self.base, self.lo), self.hi)
        return self.to_search(b)

    def to_search(self, value: float) -> float:
        return math.log10(value) if self.scale == "log" else float(value)

    def bounds(self) -> tuple[float, float]:
        return self.to_search(self.lo), self.to_search(self.hi)

    def from_search(self, u: float):
        if self.scale == "log":
            return float(10.0 ** u)
        if self.scale in ("int", "choice"):
            return int(round(u))
        return float(u)

    @property
    def integral(self) -> bool:
        """Searched over whole numbers (an integer, or the index of a choice)."""
        return self.scale in ("int", "choice")


@dataclass(frozen=True)
class Space:
    controller: str
    base: dict  # the base scenario (plain dict) the variables change
    vars: tuple[Var, ...]

    def settings(self, x) -> dict:
        """Dotted scenario key -> value for the search point ``x`` (one value per variable, search coordinates)."""
        out: dict = {}
        for v, u in zip(self.vars, x, strict=True):
            val = v.from_search(float(u))
            val = val * v.unit if v.unit != 1.0 else val
            if v.scale == "choice":
                val = v.choices[int(val)]
            if v.index is None:
                out[v.key] = val
            else:
                lst = out.get(v.key)
                if lst is None:
                    lst = out[v.key] = list(_get(self.base, v.key))
                lst[v.index] = float(val)
        return out

    def values(self, x) -> dict:
        """Column name -> the variable's value (in its own unit: samples for the interval)."""
        return {v.name: v.from_search(float(u)) for v, u in zip(self.vars, x, strict=True)}

    def describe(self) -> list[dict]:
        return [{"name": v.name, "key": v.key, "index": v.index, "lo": v.lo, "hi": v.hi, "scale": v.scale,
                 "unit": v.unit, "base": v.base} for v in self.vars]


def _get(data: dict, key: str):
    node = data
    for p in key.split("."):
        node = node[p]
    return node


def has_lookahead() -> bool:
    """Whether the delay-aware law (``[control.gains] lookahead``) exists in this version."""
    return any(f.name == "lookahead" for f in dataclasses.fields(Gains))


def has_prediction() -> bool:
    """Whether the law's prediction over the lookahead can be chosen (``[control.gains] prediction``) in this version."""
    return any(f.name == "prediction" for f in dataclasses.fields(Gains))


def space_for(sc: Scenario, base: dict, controller: str, fix=(), prediction: bool = False) -> Space:
    """The search space of ``controller`` on scenario ``sc`` (``base`` its plain dict): the table above.

    ``fix``: variable names or glob patterns (``lookahead``, ``gamma.fv*``) kept at the scenario's value.
    ``prediction``: search the prediction over the lookahead too (``tvadapt design``'s search; ``tvadapt tune`` keeps
    the scenario's, so that the tunes recorded in docs/tuning.md reproduce).

    Gains are written to ``controllers.NAME.*`` (the controller's own override table), so the
    best point is a scenario file whose other controllers keep their settings.
    """
    try:
        g = effective_gains(sc, controller)
        D = build_design(sc, controller, sc.plant)
    except ScenarioError as exc:
        raise ScenarioError(f"tune --controller {controller}: the scenario does not build this controller: {exc}") from None
    pre = f"controllers.{controller}"
    over = base.setdefault("controllers", {}).setdefault(controller, {})
    vs: list[Var] = []

    def add_list(field: str, values, factor: float, label: str):
        over[field] = [float(x) for x in values]
        for i, b in enumerate(values):
            if b > 0:
                vs.append(Var(f"{label}[{i}]", f"{pre}.{field}", i, b / factor, b * factor, "log", base=b))

    add_list("Kv", g.Kv, KV_FACTOR, "Kv")
    add_list("Lambda", g.Lambda, LAMBDA_FACTOR, "Lambda")
    # the adapting entries: gamma.KEY[i] of every estimated coefficient (names as the design's theta)
    adapting: dict[str, set[int]] = {}
    for name, gm in zip(D.theta_names, D.gamma, strict=True):
        if gm <= 0:
            continue
        head, key = name[:-1].split("[", 1)
        i = 0 if head == "friction" else int(head[1:])
        adapting.setdefault(key, set()).add(i)
    if adapting:
        gam = over.setdefault("gamma", {})
        for key in sorted(adapting):
            vals = [float(x) for x in g.gamma[key]]
            gam[key] = vals
            for i in sorted(adapting[key]):
                if vals[i] > 0:
                    vs.append(Var(f"gamma.{key}[{i}]", f"{pre}.gamma.{key}", i, vals[i] / GAMMA_FACTOR, vals[i] * GAMMA_FACTOR, "log",
                                  base=vals[i]))
    Ts = control_period(sc)
    fam = family(controller)
    if fam.intervals:  # its estimates restart on intervals T: T is searched
        vs.append(Var("interval_samples", f"{pre}.interval", None, *INTERVAL_SAMPLES, "int", unit=Ts,
                      base=round(g.interval / Ts)))
    if fam.has_robust_term and g.robust != "off":  # a robust term: its boundary layer is searched
        vs.append(Var("boundary_layer", f"{pre}.boundary_layer", None, *BOUNDARY_LAYER, "log", base=g.boundary_layer))
    if sc.loop.velocity == "difference" and sc.loop.mode == "sampled":
        vs.append(Var("velocity_cutoff", "loop.velocity_cutoff", None, *VELOCITY_CUTOFF, "log",
                      base=sc.loop.velocity_cutoff if sc.loop.velocity_cutoff > 0 else VELOCITY_CUTOFF[1]))
    if sc.loop.delay > 0 and has_lookahead():
        vs.append(Var("lookahead", f"{pre}.lookahead", None, 0, sc.loop.delay + 1, "int", base=getattr(g, "lookahead", 0)))
        if prediction and has_prediction():
            vs.append(Var("prediction", f"{pre}.prediction", None, 0, len(PREDICTIONS) - 1, "choice",
                          base=PREDICTIONS.index(g.prediction), choices=PREDICTIONS))
    if fix:
        import fnmatch
        names = [v.name for v in vs]
        for pat in fix:
            if not any(fnmatch.fnmatchcase(n, pat) for n in names):
                raise ScenarioError(f"--fix {pat}: matches no variable of {controller}; its variables: {', '.join(names)}")
        vs = [v for v in vs if not any(fnmatch.fnmatchcase(v.name, pat) for pat in fix)]
    return Space(controller, base, tuple(vs))
