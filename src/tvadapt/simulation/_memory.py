"""A run's memory, estimated before it starts and refused with the number when it would not fit.

A run keeps everything in memory (the loop's log for every sample, the signal tables at every RK4 stage), so its
size follows from the scenario before anything is allocated (float64, 8 bytes a number):

* the tables (:func:`tvadapt.engine._pack.loop_arrays`): for a time-varying plant, the stage times (``3 N nsub``
  rows) with ``phi``, ``dphi/dt`` (m each) and the disturbance (n); the desired trajectory and its two derivatives at
  the samples (``N + lookahead`` rows, nc each); while a table is computed, its bank's ``(rows, components, sines)``
  temporaries (about three of them, :meth:`tvadapt.scenarios._signals.SineBank.values`) and the stage times' own four;
* the fault draws (noise, spikes: ``N x n`` each, the dropouts ``N`` bytes);
* the log (:func:`tvadapt.engine._pack.log_arrays`): ``N (6 n + 4 nc + n_theta + 2 m + 2)`` numbers, counted twice
  (the Result's derived series and a result file's copy are about as large again).

:func:`check_memory` refuses a run whose estimate exceeds :data:`SHARE` of the memory available now
(``MemAvailable`` of ``/proc/meminfo``, and a cgroup's limit when one is set), in one line with both numbers, in the
time validation takes (no array is allocated).
"""

from __future__ import annotations

import os
from pathlib import Path

from .._errors import ScenarioError

SHARE = 0.8  # of the available memory: the rest for Python, numba, the figures and the other processes
F = 8  # bytes of a float64


def _sines(bank) -> int:
    """The most sines (or ramps) of one component of ``bank``: the third axis of its temporaries."""
    inner = getattr(bank, "physical", bank)  # an AffineBank evaluates its physical SineBank
    A, r = getattr(inner, "A", None), getattr(inner, "r_start", None)
    return max(1, 0 if A is None else A.shape[-1], 0 if r is None else r.shape[-1])


def estimate(scenario, plant, D, nsub: int) -> dict[str, int]:
    """Bytes a run of ``scenario`` with design ``D`` needs, by part (``tables``, ``faults``, ``log``, ``peak``)."""
    L = scenario.loop
    n_samples = int(round(L.duration / D.Ts))
    n, nc, n_theta, m = plant.n, int(D.joints.shape[0]), int(D.n_theta), int(D.model.m)
    varying = not (getattr(plant.phi, "constant", False) and getattr(plant.dist, "constant", False))
    stages = 3 * n_samples * nsub if varying else 1
    tables = stages * 5 * F  # the stage times and stage_times' four temporaries
    temporaries = 0
    for bank, comps, count in ((plant.phi, m, 2), (plant.dist, n, 1)):
        rows = 1 if getattr(bank, "constant", False) else stages
        tables += count * rows * comps * F
        inner = getattr(bank, "physical", None)
        width = len(inner) if inner is not None else comps
        temporaries = max(temporaries, 3 * rows * width * _sines(bank) * F + rows * comps * F)
    grid = n_samples + int(D.lookahead)
    tables += 3 * grid * nc * F + grid * F
    temporaries = max(temporaries, 3 * grid * nc * _sines(D.desired) * F)
    faults = 2 * n_samples * n * F + n_samples
    log = n_samples * (6 * n + 4 * nc + n_theta + 2 * m + 2) * F
    peak = tables + temporaries + faults + 2 * log
    return {"samples": n_samples, "tables": tables, "temporaries": temporaries, "faults": faults, "log": log, "peak": peak}


def available() -> int | None:
    """Bytes of memory available to this process now (None where the system does not say)."""
    got = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                got = int(line.split()[1]) * 1024
                break
    except (OSError, ValueError, IndexError):
        pass
    if got is None:
        try:
            got = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (AttributeError, ValueError, OSError):  # pragma: no cover - no sysconf (Windows)
            return None
    try:  # a cgroup v2 limit (a container): what is left of it
        limit = Path("/sys/fs/cgroup/memory.max").read_text().strip()
        if limit != "max":
            used = int(Path("/sys/fs/cgroup/memory.current").read_text().strip())
            got = min(got, max(0, int(limit) - used))
    except (OSError, ValueError):
        pass
    return got


def _gib(b: float) -> str:
    return f"{b / 2**30:.3g} GiB" if b >= 2**30 else f"{b / 2**20:.3g} MiB"


def check_memory(scenario, plant, D, nsub: int, free: int | None = None) -> dict[str, int]:
    """:func:`estimate`, or a one-line ScenarioError when it exceeds :data:`SHARE` of :func:`available` (``free``)."""
    need = estimate(scenario, plant, D, nsub)
    free = available() if free is None else free
    if free is not None and need["peak"] > SHARE * free:
        L = scenario.loop
        raise ScenarioError(
            f"loop.duration: the run would need about {_gib(need['peak'])} of memory ({need['samples']:.3g} samples of "
            f"{need['log'] // max(need['samples'], 1)} bytes of record, twice, and {_gib(need['tables'])} of signal tables "
            f"at {nsub} RK4 substep(s) per sample); {_gib(free)} is available and a run may take {SHARE:.0%} of it: "
            f"shorten loop.duration ({L.duration:g} s) or lengthen loop.Ts / loop.substep")
    return need
