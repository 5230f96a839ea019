"""Where the trials run: the sweep machinery's worker function on this process, a local pool, or Dask.

Every trial is :func:`tvadapt.experiments.sweep._execute.run_one` (validate, simulate, flatten the metrics),
exactly as a sweep's runs. Unlike a sweep, a tune hands its runs out in batches (one generation
of the optimiser at a time), so the pool or the Dask client is kept open across batches: a
compiled engine is loaded once per worker for the whole tune, not once per generation.
"""

from __future__ import annotations

from collections.abc import Iterator

from ..._errors import ScenarioError
from ..sweep import _execute as execute


class Evaluator:
    """``run(runs)`` yields ``(run_id, row)`` as runs finish; ``close()`` stops the workers.

    ``workers = 1`` and no scheduler: the runs are made in this process, one after another (no
    process start-up, which dominates a tiny tune); ``workers > 1``: a pool of warm worker
    processes that ignore Ctrl-C and exit if this process dies (the sweep's initializer);
    ``scheduler``: an existing Dask cluster, task keys the run ids.
    """

    def __init__(self, workers: int = 1, scheduler: str | None = None):
        if workers is not None and workers < 1:
            raise ScenarioError(f"--workers: must be >= 1, got {workers}")
        self.workers, self.scheduler = workers or 1, scheduler
        self._pool = self._client = None
        if scheduler:
            try:
                import distributed
            except ImportError:
                raise ScenarioError("--scheduler: needs the 'dask' extra: pip install 'tvadapt[dask]'") from None
            try:
                self._client = distributed.Client(scheduler, timeout="10s")
            except (OSError, TimeoutError) as exc:
                raise ScenarioError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
        elif self.workers > 1:
            from concurrent.futures import ProcessPoolExecutor
            self._pool = ProcessPoolExecutor(max_workers=self.workers, initializer=execute._worker_init)

    def where(self) -> str:
        if self.scheduler:
            return f"Dask cluster {self.scheduler}"
        return "this process" if self.workers == 1 else f"{self.workers} local worker processes"

    def run(self, runs) -> Iterator[tuple[str, dict]]:
        if self._client is not None:
            import distributed
            futures = [self._client.submit(execute.run_one, r.run_id, r.data, r.controller, key=f"tvadapt-run-{r.run_id}", pure=True)
                       for r in runs]
            for f in distributed.as_completed(futures):
                out = f.result()
                f.release()
                yield out
        elif self._pool is not None:
            from concurrent.futures import as_completed
            pending = [self._pool.submit(execute.run_one, r.run_id, r.data, r.controller) for r in runs]
            try:
                for done in as_completed(pending):
                    yield done.result()
            finally:
                for f in pending:
                    f.cancel()
        else:
            for r in runs:
                yield execute.run_one(r.run_id, r.data, r.controller)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        if self._client is not None:
            self._client.close()
            self._client = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
