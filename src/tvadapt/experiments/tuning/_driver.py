"""The tune driver: SciPy's differential evolution over a controller's search space, trials on the sweep machinery.

Folder layout (``DIR``, one controller): ``tune.json`` (the manifest: the definition, the
optimiser, then the best gains and metrics), ``trials.csv`` (every distinct trial, appended
durably with a CRC per line: the sweep's table format, :mod:`tvadapt.experiments.sweep._table`), ``best.toml``
(the scenario with the best gains: ``tvadapt run DIR/best.toml`` reproduces the best trial),
``summary.md``, ``figures/*.png``, and ``.lock`` while a driver writes.

Resume: the optimiser is seeded and deterministic given the energies, and a trial is identified
by the sweep's run id (SHA-256 of the scenario after its settings, and the controller). A tune
started again replays the optimiser; each trial already in ``trials.csv`` is read back (its
metrics stored bitwise) instead of run, so the replay follows the same path and only the trials
lost with the killed process run again.
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..._errors import ScenarioError
from ..._files import write_text_atomic
from ..._paths import check_out, inside
from ..._version import __version__
from ..sweep import _execute as execute
from ..sweep._driver import folder_lock
from ..sweep._spec import Run, _digest, apply_settings, latin_hypercube, normalise, run_id
from ..sweep._table import RunTable
from ._objective import objective_column, score
from ._space import Space

MANIFEST = "tune.json"
TABLE = "trials.csv"
POPULATION = 16  # individuals per generation, whatever the dimension (the budget buys generations)
OPTIMISER: dict[str, Any] = {"name": "scipy.optimize.differential_evolution", "strategy": "best1bin", "mutation": [0.5, 1.0],
             "recombination": 0.7, "init": "latin hypercube (tvadapt.experiments.sweep._spec.latin_hypercube), first member the scenario's own gains",
             "polish": False, "updating": "deferred", "tol": 0.0}


@dataclass
class Trial:
    index: int
    generation: int
    run_id: str
    energy: float
    feasible: bool
    why: str
    values: dict  # variable column -> value
    x: list  # the search point (log10 for log variables): the best's settings are rebuilt from it bitwise


@dataclass
class TuneOutcome:
    controller: str
    out: Path
    trials: list[Trial] = field(default_factory=list)
    best: Trial | None = None
    best_row: dict | None = None
    manifest: dict | None = None


def generations(budget: int, population: int) -> int:
    """Whole generations the budget buys (the first is the initial population)."""
    return budget // population


def columns(space: Space, data: dict) -> list[tuple[str, str]]:
    cols = [("run_id", "str"), ("controller", "str"), ("trial", "int"), ("generation", "int")]
    cols += [(v.name, "param") for v in space.vars]
    cols += [("energy", "float"), ("feasible", "bool"), ("infeasible", "str")]
    cols += [c for c in execute.metric_columns(data) if c[0] not in ("message", "warnings")]
    return cols + [("message", "str"), ("warnings", "str")]


def definition(space: Space, objective: str, budget: int, population: int, seed: int) -> dict:
    return {"base_scenario_sha256": _digest(space.base), "controller": space.controller, "objective": objective,
            "budget": budget, "population": population, "seed": seed, "space": space.describe(),
            "optimiser": OPTIMISER}


def _check_manifest(out: Path, want: dict) -> None:
    path = inside(out, MANIFEST)
    if path.exists():
        try:
            have = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise ScenarioError(f"{path}: unreadable tune manifest ({exc}); use another --out") from None
        old = have.get("definition") or {}
        if old != want:
            diff = sorted(k for k in set(old) | set(want) if old.get(k) != want.get(k))
            diff = ["the base scenario (its file or --set)" if k == "base_scenario_sha256" else k for k in diff]
            raise ScenarioError(f"--out {out}: holds a different tune (differs in: {', '.join(diff) or 'kind'}); "
                                f"use another --out, or delete the folder to start again")
    elif inside(out, TABLE).exists():
        raise ScenarioError(f"--out {out}: has a {TABLE} but no {MANIFEST}; use another --out")


def tune_controller(space: Space, objective: str, budget: int, out, evaluator, seed: int = 0,
                    population: int = POPULATION, log=None, figures: bool = True) -> TuneOutcome:
    """Tune one controller into ``out`` (or resume); return the trials and the best one (progress to ``log``,
    sys.stderr as it is at the call when None)."""
    log = sys.stderr if log is None else log
    try:
        from scipy.optimize import differential_evolution
    except ImportError:
        raise ScenarioError("tvadapt tune: needs SciPy: pip install 'tvadapt[tune]'") from None

    out = Path(out)
    population = int(population)
    if population < 5:
        raise ScenarioError(f"--population: must be >= 5 (differential evolution mixes 3 others into each), got {population}")
    if budget < population:
        raise ScenarioError(f"--budget: must be >= the population ({population}), got {budget}")
    if not space.vars:
        raise ScenarioError(f"tune: {space.controller} has nothing to tune on this scenario")
    base_data = normalise(space.base, "scenario")
    controlled, n = execute.joints_of(base_data)
    column = objective_column(objective, controlled, n)
    limit = list(base_data["loop"]["torque_limit"]) or None
    gens = generations(budget, population)
    want = definition(space, objective, budget, population, seed)
    cols = columns(space, base_data)
    check_out(out)
    out.mkdir(parents=True, exist_ok=True)
    lock = folder_lock(out, "tune")
    outcome = TuneOutcome(space.controller, out)
    try:
        _check_manifest(out, want)
        if not inside(out, MANIFEST).exists():
            write_text_atomic(inside(out, MANIFEST), json.dumps({"tvadapt_tune": 1, "definition": want, "state": "running",
                                                          "tvadapt_version": __version__}, indent=2) + "\n")
        table = RunTable(inside(out, TABLE), cols)
        if table.dropped:
            log.write(f"tvadapt tune: dropped a partial last line ({table.dropped} bytes) of {out / TABLE}\n")
        rows = {r["run_id"]: r for r in table.rows}
        resumed = len(rows)
        log.write(f"tvadapt tune {space.controller}: {len(space.vars)} variables, budget {budget} = {gens} generations x "
                  f"{population}, objective {column}; {resumed} trial(s) already in {out / TABLE}; runs on {evaluator.where()}\n")
        bounds = [v.bounds() for v in space.vars]
        lo, hi = np.array([b[0] for b in bounds]), np.array([b[1] for b in bounds])
        init = lo + latin_hypercube(population, len(bounds), seed) * (hi - lo)
        init[0] = [v.start() for v in space.vars]  # the scenario's own gains compete from the start
        integrality = np.array([v.integral for v in space.vars])
        gen = [0]

        def batch(_func, xs):
            """Differential evolution's map: one generation, its new trials run together on the evaluator."""
            xs = [np.asarray(x, float) for x in xs]
            runs, ids = [], []
            for x in xs:
                data = normalise(apply_settings(space.base, space.settings(x)), "scenario")
                rid = run_id(data, space.controller)
                ids.append(rid)
                if rid not in rows and all(r.run_id != rid for r in runs):
                    runs.append(Run(rid, space.controller, space.values(x), data))
            first = len(outcome.trials)
            index = {rid: first + ids.index(rid) for rid in ids}
            for rid, metrics in evaluator.run(runs):
                r = next(r for r in runs if r.run_id == rid)
                e, ok, why = score(metrics, column, controlled, limit)
                row = {"run_id": rid, "controller": space.controller, "trial": index[rid], "generation": gen[0],
                       **r.params, "energy": e, "feasible": ok, "infeasible": why, **metrics}
                table.append(row)
                rows[rid] = table.rows[-1]
            energies = []
            for x, rid in zip(xs, ids, strict=True):
                e, ok, why = score(rows[rid], column, controlled, limit)
                outcome.trials.append(Trial(len(outcome.trials), gen[0], rid, e, ok, why, space.values(x), [float(u) for u in x]))
                energies.append(e)
            done = len(outcome.trials)
            best = min(outcome.trials, key=lambda t: t.energy)
            log.write(f"  generation {gen[0] + 1}/{gens}: {done} trials, best {column} = "
                      f"{best.energy:.4g}{'' if best.feasible else ' (infeasible)'}\n")
            gen[0] += 1
            return energies

        def _not_called(x):  # pragma: no cover - the map above evaluates every trial
            raise AssertionError("differential evolution called the objective outside its map")

        try:
            differential_evolution(_not_called, bounds, strategy=OPTIMISER["strategy"], maxiter=gens - 1, init=init,
                                   tol=0.0, atol=0.0, mutation=tuple(OPTIMISER["mutation"]),
                                   recombination=OPTIMISER["recombination"], rng=np.random.default_rng(seed), polish=False,
                                   updating="deferred", workers=batch, integrality=integrality)
        finally:
            table.close()
        outcome.best = min(outcome.trials, key=lambda t: t.energy)
        outcome.best_row = rows[outcome.best.run_id]
        best_settings = space.settings(outcome.best.x)
        best_data = normalise(apply_settings(space.base, best_settings), "scenario")
        if run_id(best_data, space.controller) != outcome.best.run_id:  # pragma: no cover - the same point, the same id
            raise AssertionError("the best trial's scenario does not rebuild to the same run")
        write_best(inside(out, "best.toml"), best_data, space, objective, outcome)
        outcome.manifest = {"tvadapt_tune": 1, "definition": want, "state": "done", "tvadapt_version": __version__,
                            "objective_column": column, "generations": gens, "trials": len(outcome.trials),
                            "distinct_runs": len(rows), "feasible_trials": sum(t.feasible for t in outcome.trials),
                            "best": {"trial": outcome.best.index, "run_id": outcome.best.run_id, "energy": outcome.best.energy,
                                     "feasible": outcome.best.feasible, "infeasible": outcome.best.why,
                                     "values": outcome.best.values, "settings": best_settings,
                                     "metrics": {k: v for k, v in outcome.best_row.items() if k not in ("run_id",)}},
                            "history": [[t.index, t.generation, t.energy, t.feasible] for t in outcome.trials]}
        write_text_atomic(inside(out, MANIFEST), json.dumps(outcome.manifest, indent=2, allow_nan=False) + "\n")
    finally:
        lock.close()
    from ._report import single_figures, single_summary
    made = single_figures(outcome, space, column, inside(out, "figures"), log) if figures else []
    write_text_atomic(inside(out, "summary.md"), single_summary(outcome, space, column, made))
    b = outcome.best
    log.write(f"tvadapt tune {space.controller}: best {column} = {b.energy:.4g}{'' if b.feasible else ' (INFEASIBLE: ' + b.why + ')'} "
              f"at trial {b.index} of {len(outcome.trials)}; {out / 'best.toml'}\n")
    return outcome


def write_best(path: Path, data: dict, space: Space, objective: str, outcome: TuneOutcome) -> None:
    from ...scenarios._io import dumps
    from ...scenarios._scenario import Scenario
    from ...scenarios._schema import from_dict

    d = dict(data)
    d["controller"] = space.controller
    b = outcome.best
    assert b is not None  # a tuning writes best.toml after its trials
    state = "feasible" if b.feasible else f"INFEASIBLE ({b.why})"
    head = (f"# Written by `tvadapt tune` (tvadapt {__version__}): the best of {len(outcome.trials)} trials of "
            f"{space.controller}, objective {objective} = {b.energy!r} ({state}).\n"
            f"# `tvadapt run {path.name}` reproduces that trial; the tuned gains are in [controllers.{space.controller}]"
            + (" and [loop]" if any(v.key.startswith("loop.") for v in space.vars) else "") + ".\n")
    write_text_atomic(path, head + dumps(from_dict(Scenario, d, "scenario")))


def read_tune(out) -> dict:
    """An existing tune folder's manifest (``tune.json``)."""
    path = Path(out) / MANIFEST
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ScenarioError(f"{path}: cannot read the tune manifest: {exc}") from None


def finite(x) -> bool:
    return x is not None and math.isfinite(x)
