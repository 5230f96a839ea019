"""Where the runs go: a local pool of warm worker processes, or an existing Dask cluster.

Both call :func:`run_one` (a plain module-level function, so it pickles by reference) and
yield ``(run_id, metrics row)`` as runs finish; only the driver writes the table. Workers are
kept for the whole sweep, so a compiled engine compiles (or loads its on-disk cache) once per
worker, not once per run. No scheduler of our own: ``concurrent.futures`` locally,
``distributed.Client.submit`` / ``as_completed`` on a cluster.
"""

from __future__ import annotations

import os
import signal
import threading
import time
import warnings
from collections.abc import Iterator

from ..._errors import ScenarioError

PER_CONTROLLED = ("peak_error", "rms_error", "peak_error_settled", "rms_error_settled", "peak_robust_term")
PER_JOINT = ("peak_torque", "rms_torque", "torque_variation_per_s", "peak_torque_command", "saturated_fraction")
LYAPUNOV = (("V_initial", "float"), ("V_final", "float"), ("V_max", "float"), ("boundaries", "int"),
            ("largest_jump", "float"), ("positive_jump_fraction", "float"))
HEAD = (("status", "str"), ("complete", "bool"), ("estimates_within_sets", "bool"))
TAIL = (("message", "str"), ("warnings", "str"))


def joints_of(data: dict) -> tuple[list[int], int]:
    """(controlled plant joints, number of plant joints) of a scenario dict, without building it."""
    from ...scenarios._robot import plant_model
    from ...scenarios._schema import Plant, from_dict
    plant = data.get("plant")
    n = plant_model(from_dict(Plant, plant if isinstance(plant, dict) else {}, "plant")).n
    return list(data["control"]["joints"] or range(n)), n


def metric_columns(data: dict) -> list[tuple[str, str]]:
    controlled, n = joints_of(data)
    cols = list(HEAD)
    cols += [(f"{m}_joint{j + 1}", "float") for m in PER_CONTROLLED for j in controlled]
    cols += [(f"{m}_joint{j + 1}", "float") for m in PER_JOINT for j in range(n)]
    cols += [(f"lyapunov_{k}", kind) for k, kind in LYAPUNOV]
    cols += [("estimate_excursion_max", "float")] + [(f"estimate_excursion_{g}", "float") for g in excursion_groups(data)]
    return cols + list(TAIL)


def excursion_groups(data: dict) -> list[str]:
    """The projection groups a controller of this scenario can have (keys of the metrics' estimate_excursion):
    k0..k(P-1) for the highest order P, friction, l0..l(R-1) for the highest disturbance order R."""
    tables = [data["control"]["gains"]] + [t for t in (data.get("controllers") or {}).values() if isinstance(t, dict)]
    P = max([1] + [int(p) for t in tables for p in (t.get("order") or {}).values() if isinstance(p, (int, float))])
    R = max([1] + [int(t["disturbance_order"]) for t in tables if isinstance(t.get("disturbance_order"), (int, float))])
    return [f"k{i}" for i in range(P)] + ["friction"] + [f"l{j}" for j in range(R)]


def flatten(metrics: dict, controlled, n: int) -> dict:
    """metrics.json (:func:`tvadapt.simulation._metrics.compute_metrics`) as scalar columns, joints numbered from 1."""
    row = {"status": metrics["status"], "complete": metrics["complete"], "estimates_within_sets": metrics["estimates_within_sets"]}
    for m in PER_CONTROLLED:
        vals = metrics[m] or [None] * len(controlled)
        row.update({f"{m}_joint{j + 1}": v for j, v in zip(controlled, vals, strict=True)})
    for m in PER_JOINT:
        vals = metrics.get(m) or [None] * n
        row.update({f"{m}_joint{j + 1}": v for j, v in zip(range(n), vals, strict=True)})
    for k, _ in LYAPUNOV:
        if "lyapunov" in metrics:
            row[f"lyapunov_{k}"] = metrics["lyapunov"][k]
    if metrics.get("estimate_excursion_max") is not None:  # none for a controller that adapts nothing
        row["estimate_excursion_max"] = metrics["estimate_excursion_max"]
    for g, v in (metrics.get("estimate_excursion") or {}).items():
        row[f"estimate_excursion_{g}"] = v
    return row


def run_one(run_id: str, data: dict, controller: str) -> tuple[str, dict]:
    """Validate and simulate one run; return its flattened metrics (never raises for a bad scenario).

    A combination the scenario checks reject is recorded with status ``invalid`` and the
    check's message; an unexpected exception with status ``error`` and its type and text.
    Warnings (e.g. a true parameter outside a projection set) go to the ``warnings`` column.
    """
    from ...scenarios._scenario import Scenario
    from ...scenarios._schema import from_dict
    from ...scenarios._validate import validate
    from ...simulation._loop import simulate

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            sc = from_dict(Scenario, data, "scenario")
            validate(sc, "scenario", only=(controller or sc.controller,))  # the one controller this run runs
            result = simulate(sc, controller, progress=False)
            controlled, n = [int(j) for j in result.design.joints], result.q.shape[1]
            row = flatten(result.metrics(), controlled, n)
            row["message"] = result.message
        except ScenarioError as exc:
            row = {"status": "invalid", "complete": False, "message": str(exc)}
        except Exception as exc:  # noqa: BLE001 - one bad run must not lose the sweep; it is recorded
            row = {"status": "error", "complete": False, "message": f"{type(exc).__name__}: {exc}"}
    msgs = list(dict.fromkeys(str(w.message) for w in caught))
    row["warnings"] = "; ".join(msgs)
    return run_id, row


# ---------------------------------------------------------------------------------------
# local pool
# ---------------------------------------------------------------------------------------

def _worker_init() -> None:
    """Leave Ctrl-C to the driver, and exit if the parent (the driver, or a forkserver) dies, even by SIGKILL."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = os.getppid()

    def watch():
        while True:
            if os.getppid() != parent:
                os._exit(1)
            time.sleep(0.2)

    threading.Thread(target=watch, daemon=True).start()


def local(runs, workers: int) -> Iterator[tuple[str, dict]]:
    from concurrent.futures import ProcessPoolExecutor, as_completed

    pool = ProcessPoolExecutor(max_workers=workers, initializer=_worker_init)
    try:
        futures = [pool.submit(run_one, r.run_id, r.data, r.controller) for r in runs]
        for f in as_completed(futures):
            yield f.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


# ---------------------------------------------------------------------------------------
# Dask
# ---------------------------------------------------------------------------------------

def dask(runs, address: str) -> Iterator[tuple[str, dict]]:
    try:
        import distributed
    except ImportError:
        raise ScenarioError("--scheduler: needs the 'dask' extra: pip install 'tvadapt[dask]'") from None
    try:
        client = distributed.Client(address, timeout="10s")
    except (OSError, TimeoutError) as exc:
        raise ScenarioError(f"--scheduler {address}: cannot connect: {exc}") from None
    try:
        # the key is the run id: the run is a pure function of it, so a resubmitted key is the same run
        futures = [client.submit(run_one, r.run_id, r.data, r.controller, key=f"tvadapt-run-{r.run_id}", pure=True)
                   for r in runs]
        for f in distributed.as_completed(futures):
            out = f.result()
            f.release()
            yield out
    finally:
        client.close()
