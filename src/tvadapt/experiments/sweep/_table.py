"""The sweep's durable table: one CSV line per finished run, appended by the single driver process.

Durability: the header is written atomically when the table is created; each row is one
``write`` of a whole line, then ``flush`` and ``fsync``, so a row that was reported finished
survives a crash or a power cut. A process killed while writing can leave only a prefix of
the *last* line; opening the table drops such a trailing partial line (and tells). Each line
ends with ``crc32``, the CRC-32 of the rest of the line, so a damaged line is detected rather
than read as numbers: a damaged last line is dropped like a partial one (it cannot have been
reported), a damaged line before it is an error.

Cells: parameters (``param`` columns) are JSON (``0.5``, ``[500.0]``, ``"difference"``);
floats are written with ``repr`` (the shortest text that reads back to the same double), so
the table's metrics are bitwise those the worker computed; empty = missing (``null`` in
metrics.json, or a metric a run does not have).
"""

from __future__ import annotations

import csv
import io
import json
import os
import zlib
from pathlib import Path
from typing import TextIO

from ..._errors import ScenarioError
from ..._files import write_text_atomic

CRC = "crc32"


def encode(value, kind: str) -> str:
    if value is None:
        return ""
    if kind == "param":
        return json.dumps(value, allow_nan=False)
    if kind == "bool":
        return "true" if value else "false"
    if kind == "float":
        return repr(float(value))
    if kind == "int":
        return str(int(value))
    return " ".join(str(value).split())  # one physical line per record


def decode(cell: str, kind: str):
    if kind == "param":
        return json.loads(cell)
    if kind == "str":
        return cell
    if cell == "":
        return None
    if kind == "bool":
        return cell == "true"
    if kind == "float":
        return float(cell)
    if kind == "int":
        return int(cell)
    raise AssertionError(kind)  # pragma: no cover


def _csv(cells: list[str]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="").writerow(cells)
    return buf.getvalue()


def _line(cells: list[str]) -> str:
    body = _csv(cells)
    return f"{body},{zlib.crc32(body.encode()):08x}\n"


def header(names: list[str]) -> str:
    return _csv(list(names) + [CRC]) + "\n"


def _check(line: str) -> str | None:
    """The line's body if its checksum holds, else None."""
    body, sep, crc = line.rpartition(",")
    if not sep or len(crc) != 8:
        return None
    try:
        ok = int(crc, 16) == zlib.crc32(body.encode())
    except ValueError:
        return None
    return body if ok else None


def parse(raw: bytes, columns: list[tuple[str, str]], where) -> tuple[list[dict], int]:
    """The rows of a table's bytes and how many leading bytes to keep (the rest is a torn last line)."""
    names = [c for c, _ in columns]
    keep = raw.rfind(b"\n") + 1
    lines = raw[:keep].decode("utf-8", errors="replace").splitlines(keepends=True)
    if not lines or lines[0] != header(names):
        if lines and lines[0].rstrip("\n").endswith("," + CRC):
            raise ScenarioError(f"{where}: its columns differ from this sweep's; use another --out or delete the folder")
        raise ScenarioError(f"{where}: not a tvadapt sweep table (no valid header line); use another --out")
    rows, seen = [], set()
    for i, line in enumerate(lines[1:], 2):
        body = _check(line.rstrip("\n"))
        if body is None:
            if i == len(lines):  # the last line: torn by a crash, never reported finished
                keep -= len(line.encode("utf-8"))
                break
            raise ScenarioError(f"{where}: line {i} is damaged (checksum mismatch); the table cannot be trusted")
        cells = next(csv.reader([body]))
        if len(cells) != len(names):
            raise ScenarioError(f"{where}: line {i} has {len(cells)} cells, expected {len(names)}")
        row = {name: decode(c, kind) for (name, kind), c in zip(columns, cells, strict=True)}
        if row["run_id"] in seen:
            raise ScenarioError(f"{where}: line {i} records run {row['run_id']} a second time")
        seen.add(row["run_id"])
        rows.append(row)
    return rows, keep


class RunTable:
    """``runs.csv`` in a sweep folder: ``columns`` is a list of (name, kind), ``run_id`` first."""

    def __init__(self, path, columns: list[tuple[str, str]]):
        self.path = Path(path)
        self.columns = list(columns)
        self.names = [c for c, _ in self.columns]
        self._fh: TextIO | None = None
        if not self.path.exists():
            write_text_atomic(self.path, header(self.names))
        raw = self.path.read_bytes()
        self.rows, keep = parse(raw, self.columns, self.path)
        self.dropped = len(raw) - keep  # bytes of a trailing partial or damaged line, removed
        if self.dropped:
            with open(self.path, "r+b") as fh:
                fh.truncate(keep)
                os.fsync(fh.fileno())

    def ids(self) -> set[str]:
        return {r["run_id"] for r in self.rows}

    def append(self, row: dict) -> None:
        """Write one finished run durably (line, flush, fsync) before anything else is done with it."""
        unknown = set(row) - set(self.names)
        if unknown:
            raise ValueError(f"sweep table: row has columns not in the table: {sorted(unknown)}")
        if self._fh is None:
            self._fh = open(self.path, "a", encoding="utf-8", newline="")
        self._fh.write(_line([encode(row.get(name), kind) for name, kind in self.columns]))
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self.rows.append({name: row.get(name) for name in self.names})

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None
