"""Parameter sweeps: many runs of one scenario, on a local pool or a Dask cluster, into a durable table.

``tvadapt sweep`` on the command line, :func:`sweep` from Python; docs/sweeps.md for users.
Modules: :mod:`._spec` (the definition, its syntax and expansion into runs with stable ids),
:mod:`._table` (the append-only CSV), :mod:`._execute` (the worker function, the local pool and
Dask), :mod:`._driver` (manifest, resume, progress), :mod:`.report` (summary and figures).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, TextIO

if TYPE_CHECKING:
    import pandas as pd

    from ..._types import PathLike, ScenarioLike, Settings

from ..._errors import ScenarioError
from ._spec import SweepSpec, make_axis, parse_grid, parse_random


def sweep(scenario: ScenarioLike, grid: dict | None = None, random: dict | None = None, samples: int = 0, seed: int = 0,
          controllers: str | Sequence[str] | None = None, workers: int | None = None, scheduler: str | None = None,
          out: PathLike = "sweep", settings: Settings = (), progress: bool | None = None, figures: bool = True,
          log: TextIO | None = None, points: Sequence[Mapping[str, Any]] | None = None) -> pd.DataFrame:
    """Run (or resume) a sweep of ``scenario`` into the folder ``out``; return its table (a pandas DataFrame).

    ``grid``: ``{key: [values]}``, every combination; ``random``: ``{key: (lo, hi)}`` or
    ``(lo, hi, "log")``, ``samples`` Latin-hypercube points drawn with ``seed``; ``controllers``:
    a name or a list (default: the scenario's); ``points``: a list of dicts that each set
    several keys together (all with the same keys), crossed with the grid. Keys are dotted scenario keys as for ``--set``
    (``"control.gains.Kv": [[500.0], [800.0]]``). ``settings`` (``KEY=VALUE`` strings or a dict)
    change the base scenario first. ``workers`` local processes (default 2 or the cores), or
    ``scheduler``: the address of a running Dask scheduler. One row per run, in definition
    order; running the same call again resumes, skipping finished runs.
    """
    import sys

    from ...scenarios import scenario as load_scenario
    from ...scenarios._io import with_settings
    from ...scenarios._schema import to_dict
    from ._driver import run_sweep

    sc = load_scenario(scenario)
    if settings:
        sc = with_settings(sc, settings)
    if isinstance(controllers, str):
        controllers = [controllers]
    rnd = {}
    for key, r in (random or {}).items():
        if not isinstance(r, (list, tuple)) or len(r) not in (2, 3) or (len(r) == 3 and r[2] != "log"):
            raise ScenarioError(f"random {key}: expected (lo, hi) or (lo, hi, 'log'), got {r!r}")
        rnd[key] = make_axis(key, r[0], r[1], log=len(r) == 3)
    g = {}
    for key, values in (grid or {}).items():
        if not isinstance(values, (list, tuple)):
            raise ScenarioError(f"grid {key}: expected a list of values, got {values!r}")
        g[key] = list(values)
    if "controller" in g or "controller" in rnd:
        raise ScenarioError("--grid controller: sweep controllers with --controller NAME1,NAME2 (the table's controller column)")
    if samples and not rnd:
        raise ScenarioError("--samples: needs at least one --random KEY=LO:HI axis")
    pts = [dict(p) for p in (points or [])]
    for i, p in enumerate(pts):
        if not p or set(p) != set(pts[0]):
            raise ScenarioError(f"points[{i}]: every point must set the same, non-empty keys ({', '.join(pts[0]) or 'none'})")
        clash = set(p) & (set(g) | set(rnd))
        if clash:
            raise ScenarioError(f"points[{i}]: {', '.join(sorted(clash))} is also a grid or random key")
    dup = set(g) & set(rnd)
    if dup:
        raise ScenarioError(f"sweep: {', '.join(sorted(dup))} is both a grid and a random key")
    if workers is not None and workers < 1:
        raise ScenarioError(f"--workers: must be >= 1, got {workers}")
    spec = SweepSpec(base=to_dict(sc), grid=g, random=rnd, samples=int(samples or 0), seed=int(seed),
                     controllers=tuple(controllers) if controllers else (None,), points=pts)
    return run_sweep(spec, out, workers=workers, scheduler=scheduler, progress=progress, figures=figures,
                     log=log or sys.stderr)


__all__ = ["sweep", "SweepSpec", "parse_grid", "parse_random"]
