"""Refinement within the budget: a scan of the gains rule, then the tuner's search, every design with its margin runs.

The budget counts *designs*: each is one run and its three margin runs (:mod:`._margin`).

1. **The rule's scan** (up to ``len(W0_FACTORS) x len(LAMBDA_RATIOS)`` designs): the rule's
   gains (:mod:`._rule`) at ``w0 = f w0_rule`` for each ``f`` of ``W0_FACTORS`` and
   ``Lambda = x w0`` for each ``x`` of ``LAMBDA_RATIOS``: the rule's one number chosen by
   measurement, delay and sensing included.
2. **The tuner's search** with what is left (whole generations of ``POPULATION``): the search
   space of ``tvadapt tune`` (:func:`tvadapt.experiments.tuning._space.space_for`: every gain a decade or two
   around the scan's best, the boundary layer, the velocity filter's cutoff with differenced
   velocity, the lookahead with delay; the interval fixed at the chosen T) and its optimiser
   (SciPy's differential evolution, the tuner's settings, the scan's best as the first member),
   with the design's energy (:func:`.margin.score`) instead of the tuner's, so that the margin
   runs are constraints of the search itself. Seeded: the same call gives the same design.
"""

from __future__ import annotations

import copy
import math
from typing import Any, NamedTuple

import numpy as np

from ._margin import MARGINS, evaluate, score

W0_FACTORS = (1.19, 1.0, 0.84, 0.71, 0.5)
LAMBDA_RATIOS = (0.25, 0.5, 1.0, 2.0)
POPULATION = 16


class Candidate(NamedTuple):
    """One design evaluated: its score (:func:`.margin.score`), the scenario it is and what it was made from."""
    energy: float  # the score: the error after settling, or a penalty if not accepted
    accepted: bool  # every constraint held
    why: str  # what failed ("" when accepted)
    data: dict  # the designed scenario (a plain dict)
    evaluation: dict  # :func:`.margin.evaluate`'s: the run's figures and the margin runs'
    values: Any  # (w0, Lambda / w0) of the rule's scan, or the search's {variable: value}


def best_of(candidates) -> Candidate:
    """The candidate of least energy (the first of equals)."""
    return min(candidates, key=lambda c: c.energy)


class Pool:
    """``map(jobs)`` of (data, controller, envelope) -> evaluations, in this process or a local process pool."""

    def __init__(self, workers: int, margins=MARGINS, tool: str | None = None):
        self.workers = int(workers)
        self.margins = tuple(margins)  # the margin runs every evaluation makes (none: the comparison without them)
        self.tool = tool  # a link whose position error scores each design (None: the joints' errors)
        self._pool = None
        if self.workers > 1:
            from concurrent.futures import ProcessPoolExecutor

            from ..sweep._execute import _worker_init
            self._pool = ProcessPoolExecutor(max_workers=self.workers, initializer=_worker_init)
        self.designs = 0
        self.runs = 0

    def map(self, jobs):
        jobs = [(*j, self.margins, self.tool) for j in jobs]
        if self._pool is None:
            out = [evaluate(*j) for j in jobs]
        else:
            out = list(self._pool.map(_evaluate, jobs))
        self.designs += len(jobs)
        self.runs += sum(1 + len(ev["margins"]) for ev in out)
        return out

    def close(self):
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _evaluate(job):
    return evaluate(*job)


def scan(make, controller: str, w0_rule: float, envelope: dict, limit, pool: Pool, budget: int):
    """The rule's scan: ``make(w0, lambda_ratio)`` -> scenario dict; returns a :class:`Candidate` per point (values
    ``(w0, ratio)``)."""
    points = [(f * w0_rule, x) for f in W0_FACTORS for x in LAMBDA_RATIOS][:max(1, budget)]
    datas = [make(w0, x) for w0, x in points]
    evs = pool.map((d, controller, envelope) for d in datas)
    out = []
    for p, d, ev in zip(points, datas, evs, strict=True):
        out.append(Candidate(*score(ev, limit), d, ev, p))
    return out


def search(data: dict, controller: str, envelope: dict, limit, pool: Pool, budget: int, seed: int = 0, log=None, fix=()):
    """The tuner's search around ``data`` with ``budget`` designs; returns a :class:`Candidate` per design (values: the
    search's variables)."""
    from scipy.optimize import differential_evolution

    from ...scenarios._io import set_path
    from ...scenarios._scenario import Scenario
    from ...scenarios._schema import from_dict
    from ...scenarios._validate import validate
    from ..sweep._spec import latin_hypercube
    from ..tuning._driver import OPTIMISER
    from ..tuning._space import space_for

    gens = budget // POPULATION
    if gens < 1:
        return []
    sc = from_dict(Scenario, data, "scenario")
    validate(sc, "scenario", only=(controller,))
    base = copy.deepcopy(data)
    names = {v.name for v in space_for(sc, copy.deepcopy(data), controller, prediction=True).vars}
    space = space_for(sc, base, controller, fix=[f for f in ["interval_samples", *fix] if f in names], prediction=True)
    bounds = [v.bounds() for v in space.vars]
    lo, hi = np.array([b[0] for b in bounds]), np.array([b[1] for b in bounds])
    init = lo + latin_hypercube(POPULATION, len(bounds), seed) * (hi - lo)
    init[0] = [v.start() for v in space.vars]
    integrality = np.array([v.integral for v in space.vars])
    found = []
    gen = [0]

    def batch(_f, xs):
        xs = [np.asarray(x, float) for x in xs]
        datas = []
        for x in xs:
            d = copy.deepcopy(base)
            for key, val in space.settings(x).items():
                set_path(d, key.split("."), val)
            datas.append(d)
        evs = pool.map((d, controller, envelope) for d in datas)
        energies = []
        for x, d, ev in zip(xs, datas, evs, strict=True):
            cand = Candidate(*score(ev, limit), d, ev, space.values(x))
            found.append(cand)
            energies.append(cand.energy)
        gen[0] += 1
        if log is not None:
            best = best_of(found)
            unit = "m" if pool.tool else "rad"
            log.write(f"    search generation {gen[0]}/{gens}: best {_fmt(best.energy, unit)}{'' if best.accepted else ' (not accepted)'}\n")
        return energies

    def _not_called(x):  # pragma: no cover - the map above evaluates every trial
        raise AssertionError("differential evolution called the objective outside its map")

    differential_evolution(_not_called, bounds, strategy=OPTIMISER["strategy"], maxiter=gens - 1, init=init, tol=0.0, atol=0.0,
                           mutation=tuple(OPTIMISER["mutation"]), recombination=OPTIMISER["recombination"],
                           rng=np.random.default_rng(seed), polish=False, updating="deferred", workers=batch,
                           integrality=integrality)
    return found


def _fmt(e: float, unit: str = "rad") -> str:
    return f"{e:.4g} {unit}" if math.isfinite(e) and e < 1e5 else "none accepted"
