"""A sweep's definition and its expansion into runs.

A sweep is a base scenario, grid axes (``KEY=V1,V2,...``: every combination), random axes
(``KEY=LO:HI``: ``samples`` Latin-hypercube points, seeded) and a list of controllers. The runs
are the product grid x samples x controllers, in that order. Each run is identified by the
SHA-256 of the scenario after its settings (canonical JSON of the whole scenario) and the
controller's name, so the id does not depend on how the settings were spelled, on the order of
the axes or on the worker that ran it: it is what the durable table uses to resume.

Why Latin hypercube rather than plain uniform sampling: with the few tens of samples a sweep of
closed-loop runs can afford, independent uniform draws leave gaps and clumps along each key;
a Latin hypercube puts exactly one sample in each of the ``samples`` equal strata of every key
(the strata paired at random), so every one-key figure is evenly covered at no extra cost.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field

import numpy as np

from ..._errors import ScenarioError
from ...controllers._registry import controller_names
from ...scenarios._io import set_path
from ...scenarios._scenario import Scenario
from ...scenarios._schema import from_dict, to_dict


@dataclass(frozen=True)
class RandomAxis:
    """``samples`` values in ``[lo, hi]``; ``log``: uniform in log(value); ``integer``: whole numbers."""

    lo: float
    hi: float
    log: bool = False
    integer: bool = False


@dataclass(frozen=True)
class Run:
    run_id: str
    controller: str
    params: dict  # swept key -> value (as set), in the definition's key order
    data: dict  # the whole scenario after the settings, as a plain dict (what the worker runs)


@dataclass
class SweepSpec:
    """What is swept: the definition stored in the manifest (workers and scheduler are not part of it)."""

    base: dict  # the base scenario, a plain dict
    grid: dict = field(default_factory=dict)  # key -> list of values
    random: dict = field(default_factory=dict)  # key -> RandomAxis
    samples: int = 0
    seed: int = 0
    controllers: tuple = (None,)  # None: the scenario's own (after the settings) controller
    # points: designs that set several keys together (each a dict key -> value, all with the same
    # keys), crossed with the grid and the random points; for keys that only make sense jointly,
    # e.g. an interval T and the gains designed for it (``tvadapt study``)
    points: list = field(default_factory=list)

    @property
    def point_keys(self) -> list[str]:
        """The keys that ``points`` set together (those of its first point; every point has the same)."""
        return list(self.points[0]) if self.points else []

    @property
    def keys(self) -> list[str]:
        """Every swept key, in the table's column order: the grid's, the points', the random ones'."""
        return list(self.grid) + self.point_keys + list(self.random)

    def definition(self) -> dict:
        """Plain JSON data; two sweeps with equal definitions have the same runs."""
        return {"base_scenario_sha256": _digest(self.base),
                "grid": {k: list(v) for k, v in self.grid.items()},
                "random": {k: {"lo": a.lo, "hi": a.hi, "log": a.log, "integer": a.integer} for k, a in self.random.items()},
                "samples": self.samples, "seed": self.seed,
                "controllers": [c or "(scenario)" for c in self.controllers],
                # only when used, so that the definition (and the manifest) of a sweep without points is unchanged
                **({"points": [dict(p) for p in self.points]} if self.points else {})}


# ---------------------------------------------------------------------------------------
# the command line's syntax
# ---------------------------------------------------------------------------------------

def _key(item: str, flag: str) -> tuple[str, str]:
    if "=" not in item:
        raise ScenarioError(f"{flag} {item!r}: expected KEY=..., e.g. {'loop.delay=0,1' if flag == '--grid' else 'control.gains.eps=0.05:0.2'}")
    key, raw = item.split("=", 1)
    key = ".".join(p for p in key.strip().split(".") if p)
    if not key:
        raise ScenarioError(f"{flag} {item!r}: empty key")
    return key, raw.strip()


def _split_top(raw: str) -> list[str]:
    """Split on commas outside brackets, braces and quotes."""
    out: list[str] = []
    cur: list[str] = []
    depth, quote = 0, None
    for ch in raw:
        if quote:
            quote = None if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            out.append("".join(cur).strip())
            cur = []
            continue
        cur.append(ch)
    out.append("".join(cur).strip())
    return out


def _value(raw: str):
    """A TOML value; a bare word is a string (as ``--set`` reads it)."""
    from ...scenarios._io import check_depth
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        return raw
    except RecursionError:
        raise ScenarioError(f"value {raw[:40]!r}...: lists nested too deeply") from None
    except ValueError as exc:  # more than 4300 digits
        raise ScenarioError(f"value {raw[:40]!r}...: {str(exc).split(';')[0]}") from None
    check_depth(value, f"value {raw[:40]!r}")
    return value


def parse_grid(item: str) -> tuple[str, list]:
    """``KEY=V1,V2,...``: values are TOML values separated by top-level commas.

    A list value is written in brackets: ``control.gains.Kv=[500.0],[800.0]`` is two values,
    ``[500.0]`` and ``[800.0]``; ``control.gains.Kv=[500.0, 1.0]`` one value of two entries.
    A bare word is a string: ``loop.velocity=measured,difference``.
    """
    key, raw = _key(item, "--grid")
    parts = _split_top(raw)
    if any(p == "" for p in parts):
        raise ScenarioError(f"--grid {key}: empty value in {raw!r}")
    return key, [_value(p) for p in parts]


def parse_random(item: str) -> tuple[str, RandomAxis]:
    """``KEY=LO:HI`` (uniform), ``KEY=LO:HI:log`` (log-uniform); integer LO and HI sample integers."""
    key, raw = _key(item, "--random")
    parts = [p.strip() for p in raw.split(":")]
    kind = parts.pop() if len(parts) == 3 else ""
    if len(parts) != 2 or kind not in ("", "log"):
        raise ScenarioError(f"--random {key}: expected LO:HI or LO:HI:log, got {raw!r}")
    vals = [_value(p) for p in parts]
    if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in vals):
        raise ScenarioError(f"--random {key}: LO and HI must be numbers, got {raw!r}")
    return key, make_axis(key, vals[0], vals[1], log=kind == "log")


def make_axis(key: str, lo, hi, log: bool = False) -> RandomAxis:
    integer = isinstance(lo, int) and isinstance(hi, int) and not isinstance(lo, bool) and not isinstance(hi, bool)
    lo_f, hi_f = float(lo), float(hi)
    if not (math.isfinite(lo_f) and math.isfinite(hi_f) and lo_f < hi_f):
        raise ScenarioError(f"--random {key}: needs finite LO < HI, got {lo!r}:{hi!r}")
    if log and lo_f <= 0:
        raise ScenarioError(f"--random {key}: a log range needs LO > 0, got {lo!r}")
    return RandomAxis(lo_f, hi_f, log, integer)


# ---------------------------------------------------------------------------------------
# expansion
# ---------------------------------------------------------------------------------------

def latin_hypercube(n: int, d: int, seed: int) -> np.ndarray:
    """``n`` points in [0, 1)^d, one in each of the n strata of every coordinate (numpy's PCG64 stream)."""
    rng = np.random.default_rng(seed)
    u = np.empty((n, d))
    for j in range(d):
        u[:, j] = (rng.permutation(n) + rng.random(n)) / n
    return u


def random_points(spec: SweepSpec) -> list[dict]:
    if not spec.random:
        return [{}]
    if spec.samples < 1:
        raise ScenarioError("--samples: a --random axis needs --samples N with N >= 1")
    u = latin_hypercube(spec.samples, len(spec.random), spec.seed)
    points = []
    for row in u:
        p: dict[str, float | int] = {}
        for x, (key, a) in zip(row, spec.random.items(), strict=True):
            if a.integer:  # the whole numbers lo..hi, each equally likely
                p[key] = int(min(a.hi, a.lo + math.floor(x * (a.hi - a.lo + 1))))
            elif a.log:
                p[key] = float(math.exp(math.log(a.lo) + x * (math.log(a.hi) - math.log(a.lo))))
            else:
                p[key] = float(a.lo + x * (a.hi - a.lo))
        points.append(p)
    return points


def apply_settings(data: dict, params: dict) -> dict:
    """``data`` (a plain scenario dict) with dotted keys set; no validation beyond the structure."""
    out = copy.deepcopy(data)
    for key, value in params.items():
        set_path(out, key.split("."), copy.deepcopy(value))
    return out


def normalise(data: dict, where: str) -> dict:
    """Types and key names checked by the schema (cheap), returned in canonical plain form."""
    return to_dict(from_dict(Scenario, data, where))


def _digest(data: dict) -> str:
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


def run_id(data: dict, controller: str) -> str:
    """16 hex digits of SHA-256 over the canonical scenario and the controller."""
    return _digest({"scenario": data, "controller": controller})[:16]


def expand(spec: SweepSpec) -> list[Run]:
    """Every run of the sweep, in definition order, each id once (duplicates, e.g. 1 and 1.0, are merged)."""
    for c in spec.controllers:
        if c is not None and c not in controller_names():
            raise ScenarioError(f"--controller: unknown name {c!r}; allowed: {', '.join(controller_names())}")
    for key, values in spec.grid.items():
        if not values:
            raise ScenarioError(f"--grid {key}: no values")
    grid_points = [dict(zip(spec.grid, combo, strict=True)) for combo in itertools.product(*spec.grid.values())]
    rnd = random_points(spec)
    runs, seen = [], set()
    for g in grid_points:
        for pt, r in itertools.product(spec.points or [{}], rnd):
            params = {**g, **pt, **r}
            try:
                data = normalise(apply_settings(spec.base, params), "scenario")
            except ScenarioError as exc:
                raise ScenarioError(f"sweep point {_show(params)}: {exc}") from None
            for c in spec.controllers:
                name = c or data["controller"]
                rid = run_id(data, name)
                if rid in seen:
                    continue
                seen.add(rid)
                runs.append(Run(rid, name, params, data))
    return runs


def _show(params: dict) -> str:
    return ", ".join(f"{k}={json.dumps(v)}" for k, v in params.items())


def check_values(spec: SweepSpec) -> None:
    """Validate each swept value on its own against the base scenario (one-line error naming the key).

    Every combination is validated again by the worker that runs it; a combination that is
    invalid only together (e.g. Ts and substep) is recorded with status ``invalid``.
    """
    from ...scenarios._io import with_settings
    from ...scenarios._schema import from_dict as fd

    base = fd(Scenario, spec.base, "scenario")
    probes = [(k, "--grid", v) for k, vs in spec.grid.items() for v in vs]
    for k, a in spec.random.items():
        lo, hi = (int(a.lo), int(a.hi)) if a.integer else (a.lo, a.hi)
        probes += [(k, "--random", lo), (k, "--random", hi)]
    # a point's keys are checked together: its values are only meaningful jointly
    probes += [(None, "--point", p) for p in spec.points]
    done = set()
    for key, flag, value in probes:
        tag = (key, json.dumps(value, sort_keys=True))
        if tag in done:
            continue
        done.add(tag)
        try:
            sc = with_settings(base, value if key is None else {key: value})
            for c in spec.controllers:
                if c is not None:
                    from ...controllers._build import build_design
                    build_design(sc, c, sc.plant)
        except ScenarioError as exc:
            msg = str(exc)
            for prefix in ("scenario: ", "--set: "):
                msg = msg.removeprefix(prefix)
            what = _show(value) if key is None else f"{key}={json.dumps(value)}"
            raise ScenarioError(f"{flag} {what}: {msg}") from None
