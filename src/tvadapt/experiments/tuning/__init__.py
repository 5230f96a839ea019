"""Automatic tuning: ``tvadapt tune`` on the command line, :func:`tune` from Python; docs/tuning.md for users.

Modules: :mod:`._space` (the search space of each controller, in one place), :mod:`._objective`
(the metric, the constraints, the penalty), :mod:`._evaluate` (the trials on the sweep
machinery: this process, a local pool, Dask), :mod:`._driver` (differential evolution, the
durable trials table, resume, ``best.toml``), :mod:`._report` (summary and figures).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, TextIO

if TYPE_CHECKING:
    from ..._types import PathLike, ScenarioLike, Settings

import json
import sys
from pathlib import Path

from ..._errors import ScenarioError
from ...scenarios._scenario import DEFAULT_CONTROLLER

#: What ``tvadapt tune`` minimises unless ``--objective`` says otherwise: the peak error after settling of the first
#: controlled joint (a metric name of :meth:`tvadapt.Result.metrics`, ``[j]`` picking a joint).
DEFAULT_OBJECTIVE = "peak_error_settled[0]"


def controllers_of(spec) -> list[str]:
    """``"all"``, a name, ``"a,b"`` or a list -> the controller names (checked)."""
    from ...controllers._registry import controller_names
    known = controller_names()
    if isinstance(spec, str):
        spec = [spec]
    names = [c.strip() for item in spec for c in str(item).split(",") if c.strip()]
    if names == ["all"]:
        return list(known)
    if not names:
        raise ScenarioError("--controller: give a name, several separated by commas, or all")
    for c in names:
        if c not in known:
            import difflib
            near = difflib.get_close_matches(c, known, n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            raise ScenarioError(f"--controller: unknown controller {c!r}{hint}; allowed: {', '.join(known)}, or all")
    if len(set(names)) != len(names):
        raise ScenarioError(f"--controller: a name is given twice in {','.join(names)}")
    return names


def tune(scenario: ScenarioLike, controller: str | Sequence[str] = DEFAULT_CONTROLLER, objective: str = DEFAULT_OBJECTIVE,
         budget: int = 200, workers: int = 1, scheduler: str | None = None, settings: Settings = (), seed: int = 0,
         population: int | None = None, out: PathLike = "tune", figures: bool = True, fix: Sequence[str] = (),
         log: TextIO | None = None) -> dict:
    """Tune ``controller`` (a name, a list, ``"a,b"`` or ``"all"``) on ``scenario``; return the manifest.

    Minimises ``objective`` (``peak_error_settled[0]``: link 1's peak error after settle_time)
    over the controller's search space (:mod:`tvadapt.experiments.tuning._space`) with ``budget`` trials,
    subject to the torque command staying within ``loop.torque_limit``, the estimates in their
    sets and the run finishing. One controller: ``out`` is its tune folder (``tune.json``,
    ``trials.csv``, ``best.toml``, ``summary.md``, ``figures/``). Several: each gets
    ``out/<name>/`` with the same budget and seed, and ``out`` holds the comparison
    (``tune.json`` with ``"compare"``, ``summary.md``, ``figures/compare.png``). Running the same
    call again resumes from the trials already recorded. ``fix``: variable names or glob
    patterns kept at the scenario's values (e.g. ``["lookahead"]`` with ``control.gains.lookahead``
    set for every controller alike); a pattern that matches none of a controller's variables is an error.
    """
    from ..._files import write_text_atomic
    from ..._paths import inside
    from ...scenarios import scenario as load_scenario
    from ...scenarios._io import with_settings
    from ...scenarios._schema import to_dict
    from ._driver import POPULATION, tune_controller
    from ._evaluate import Evaluator
    from ._objective import objective_column
    from ._space import space_for

    log = log or sys.stderr
    sc = load_scenario(scenario)
    if settings:
        sc = with_settings(sc, settings)
    names = controllers_of(controller)
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
        raise ScenarioError(f"--budget: must be an integer >= 1, got {budget!r}")
    from ..._resources import MAX_BUDGET
    if budget > MAX_BUDGET:
        raise ScenarioError(f"--budget: at most {MAX_BUDGET} trials per controller, got {budget}")
    population = POPULATION if population is None else population
    from ..sweep._execute import joints_of
    controlled, n = joints_of(to_dict(sc))
    column = objective_column(objective, controlled, n)
    fix = [fix] if isinstance(fix, str) else [p.strip() for item in fix for p in item.split(",") if p.strip()]
    spaces = [space_for(sc, to_dict(sc), c, fix) for c in names]  # every space checked before anything runs
    out = Path(out)
    results = {}
    with Evaluator(workers, scheduler) as ev:
        for sp in spaces:
            folder = out if len(names) == 1 else inside(out, sp.controller, field="--controller")
            results[sp.controller] = tune_controller(sp, objective, budget, folder, ev, seed=seed, population=population,
                                                     log=log, figures=figures)
    if len(names) == 1:
        return _manifest_of(results[names[0]])
    from ._report import compare_figures, compare_summary
    manifest = {"tvadapt_tune": 1, "compare": names, "scenario": sc.name, "objective": objective, "objective_column": column,
                "budget": budget, "seed": seed, "settings": list(settings) if not isinstance(settings, dict) else settings,
                "results": {c: _compared(c, o, column) for c, o in results.items()}}
    write_text_atomic(inside(out, "tune.json"), json.dumps(manifest, indent=2, allow_nan=False) + "\n")
    made = compare_figures(results, column, inside(out, "figures"), log) if figures else []
    write_text_atomic(inside(out, "summary.md"), compare_summary(results, sc.name, column, objective, budget, made))
    return manifest


__all__ = ["tune", "controllers_of", "DEFAULT_OBJECTIVE"]


def _manifest_of(o) -> dict:
    assert o.manifest is not None  # tune_controller returns a finished outcome
    return o.manifest


def _compared(c: str, o, column: str) -> dict:
    """One controller's line of a comparison's manifest."""
    assert o.best is not None and o.best_row is not None and o.manifest is not None  # a finished outcome
    return {"folder": c, "best_energy": o.best.energy, "feasible": o.best.feasible, "infeasible": o.best.why,
            "objective": o.best_row.get(column), "trials": o.manifest["trials"], "best": o.manifest["best"]}

