"""The sweep driver: one process that expands the definition, hands runs out and writes the table.

Folder layout (``DIR``): ``sweep.json`` (the manifest: the definition, written atomically, so a
rerun with another definition is refused), ``runs.csv`` (the durable table, see
:mod:`._table`), ``summary.md`` and ``figures/*.png`` (redrawn at the end of every call), and
``.lock`` (held while a driver writes, so two drivers never write one table).
"""

from __future__ import annotations

import fcntl
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

from ..._errors import ScenarioError
from ..._files import write_text_atomic
from ..._paths import check_out, inside
from ..._version import __version__
from . import _execute as execute
from ._spec import SweepSpec, check_values, expand
from ._table import RunTable

MANIFEST = "sweep.json"
TABLE = "runs.csv"


def columns(spec: SweepSpec, runs) -> list[tuple[str, str]]:
    """The table's columns: id, controller, the swept keys, then the union of the runs' metric columns."""
    cols = [("run_id", "str"), ("controller", "str")] + [(k, "param") for k in spec.keys]
    seen = {c for c, _ in cols}
    for r in runs:
        for c in execute.metric_columns(r.data):
            if c[0] not in seen:
                seen.add(c[0])
                cols.append(c)
    # the message and warnings last, whatever the joints
    tail = [c for c in cols if c[0] in ("message", "warnings")]
    return [c for c in cols if c not in tail] + tail


def folder_lock(out: Path, command: str = "sweep"):
    """An exclusive lock on ``out`` (held while the file handle lives): one writer per folder."""
    fh = open(inside(out, ".lock"), "w")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fh.close()
        raise ScenarioError(f"--out {out}: another tvadapt {command} is writing to this folder") from None
    return fh


def _manifest(out: Path, spec: SweepSpec, runs, cols) -> None:
    want: dict[str, Any] = {"tvadapt_sweep": 1, "definition": spec.definition(), "runs": len(runs),
            "columns": [list(c) for c in cols]}
    path = inside(out, MANIFEST)
    if path.exists():
        try:
            have = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise ScenarioError(f"{path}: unreadable sweep manifest ({exc}); use another --out") from None
        if have.get("definition") != want["definition"] or have.get("columns") != want["columns"]:
            old, new = have.get("definition") or {}, want["definition"]
            diff = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k)) or ["columns"]
            diff = ["the base scenario (its file or --set)" if k == "base_scenario_sha256" else k for k in diff]
            raise ScenarioError(f"--out {out}: holds a different sweep (differs in: {', '.join(diff)}); "
                                f"use another --out, or delete the folder to start again")
        return
    if (out / TABLE).exists():
        raise ScenarioError(f"--out {out}: has a {TABLE} but no {MANIFEST}; use another --out")
    write_text_atomic(path, json.dumps({**want, "tvadapt_version": __version__}, indent=2, allow_nan=False) + "\n")


class _Progress:
    """A one-line bar on a terminal; nothing otherwise (the table is the record)."""

    def __init__(self, total: int, done: int, stream, show: bool | None):
        self.total, self.done, self.stream = total, done, stream
        self.show = stream.isatty() if show is None else show
        self.t0, self.new = time.monotonic(), 0

    def step(self) -> None:
        self.done += 1
        self.new += 1
        if not self.show:
            return
        el = time.monotonic() - self.t0
        left = self.total - self.done
        eta = f"eta {el / self.new * left:5.0f} s" if self.new else ""
        bar = "#" * int(30 * self.done / max(self.total, 1))
        self.stream.write(f"\r  [{bar:<30}] {self.done}/{self.total} runs  {el:6.1f} s  {eta}")
        self.stream.flush()

    def close(self) -> None:
        if self.show and self.new:
            self.stream.write("\n")
            self.stream.flush()


def run_sweep(spec: SweepSpec, out, workers: int | None = None, scheduler: str | None = None,
              progress: bool | None = None, figures: bool = True, log=None):
    """Run (or resume) the sweep into ``out``; return the table as a pandas DataFrame in definition order (progress
    to ``log``, sys.stderr as it is at the call when None)."""
    log = sys.stderr if log is None else log
    out = Path(out)
    check_values(spec)
    runs = expand(spec)
    cols = columns(spec, runs)
    check_out(out)
    out.mkdir(parents=True, exist_ok=True)
    lock = folder_lock(out)
    try:
        _manifest(out, spec, runs, cols)
        table = RunTable(inside(out, TABLE), cols)
        if table.dropped:
            log.write(f"tvadapt sweep: dropped a partial last line ({table.dropped} bytes) of {out / TABLE} "
                      f"left by an interrupted sweep\n")
        ids = {r.run_id for r in runs}
        stray = table.ids() - ids
        if stray:
            raise ScenarioError(f"{out / TABLE}: holds {len(stray)} run(s) not in this sweep; use another --out")
        todo = [r for r in runs if r.run_id not in table.ids()]
        where = f"Dask cluster {scheduler}" if scheduler else f"{workers or _default_workers()} local worker(s)"
        log.write(f"tvadapt sweep: {len(runs)} runs, {len(runs) - len(todo)} already done, {len(todo)} to run on {where}\n")
        by_id = {r.run_id: r for r in runs}
        bar = _Progress(len(runs), len(runs) - len(todo), log, progress)
        try:
            if todo:
                results = execute.dask(todo, scheduler) if scheduler else execute.local(todo, workers or _default_workers())
                for rid, metrics in results:
                    r = by_id[rid]
                    # a projection group the columns did not foresee (execute.excursion_groups) stays in estimate_excursion_max
                    metrics = {k: v for k, v in metrics.items() if k in table.names or not k.startswith("estimate_excursion_")}
                    table.append({"run_id": rid, "controller": r.controller, **r.params, **metrics})
                    bar.step()
        finally:
            bar.close()
            table.close()
        frame = to_frame(table.rows, cols, runs)
        frame.attrs["title"] = spec.base.get("name", "sweep")
    finally:
        lock.close()
    from ...output._sweep import figures as draw
    from ...output._sweep import summary
    text = summary(frame, spec)
    write_text_atomic(inside(out, "summary.md"), text)
    made = draw(frame, spec, inside(out, "figures"), log) if figures else []
    bad = frame[~frame["status"].isin(["ok"])]
    log.write(f"tvadapt sweep: {len(frame)} runs in {out / TABLE}: {int((frame['status'] == 'ok').sum())} ok"
              + (f", {len(bad)} not ok ({', '.join(f'{k} {v}' for k, v in bad['status'].value_counts().items())})" if len(bad) else "")
              + f"; {out / 'summary.md'}" + (f", {len(made)} figure(s) in {out / 'figures'}" if made else "") + "\n")
    return frame


def _default_workers() -> int:
    return min(2, os.cpu_count() or 1)


def to_frame(rows, cols, runs):
    """The table as a DataFrame, one row per run in definition order (not completion order)."""
    import pandas as pd

    order = {r.run_id: i for i, r in enumerate(runs)}
    rows = sorted(rows, key=lambda r: order[r["run_id"]])
    return pd.DataFrame(rows, columns=[c for c, _ in cols])


def read_table(out):
    """An existing sweep folder's table as a DataFrame (in the file's order), read only."""
    import pandas as pd

    from ._table import parse

    out = Path(out)
    try:
        man = json.loads((out / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ScenarioError(f"{out / MANIFEST}: cannot read the sweep manifest: {exc}") from None
    cols = [tuple(c) for c in man["columns"]]
    rows, _ = parse((out / TABLE).read_bytes(), cols, out / TABLE)
    return pd.DataFrame(rows, columns=[c for c, _ in cols])
