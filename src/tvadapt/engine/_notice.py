"""One line on stderr when something compiles for longer than a second: what, why, where it is cached.

Only a compile says so. A cache load (a warm run) says nothing, however long it takes on a loaded machine; if numba
finds the cache out of date and compiles again instead, that is said once it is done (the cache folder then holds
files written during the load), with its time.
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
import time
from pathlib import Path

# after this many seconds of compiling, the line appears (a small model stays silent)
AFTER = 1.0
CACHE_FILES = ("*.nbi", "*.nbc")  # numba's cache: the index and the compiled code of each function


def _newest(where) -> float:
    """The newest modification time among numba's cache files under ``where`` (its ``__pycache__``), 0 if none."""
    newest = 0.0
    for d in (Path(where), Path(where) / "__pycache__"):
        for pattern in CACHE_FILES:
            try:
                for f in d.glob(pattern):
                    newest = max(newest, f.stat().st_mtime)
            except OSError:  # a file replaced while listed: numba writes atomically
                continue
    return newest


@contextlib.contextmanager
def compiling(what: str, where, fresh: bool):
    """Around a compile (or a cache load) of ``what``, cached in the folder ``where``.

    ``fresh``: nothing of it is in numba's cache yet, so it compiles: if that lasts longer than :data:`AFTER`
    seconds, one line ``tvadapt: compiling WHAT (first use; cached in WHERE) ...`` and, when done, its time.
    Otherwise it is a load and silent; only if it lasted longer than :data:`AFTER` seconds and numba wrote to the
    cache meanwhile (it compiled again: the cache was out of date), one line says so afterwards.
    ``TVADAPT_QUIET=1`` silences both."""
    if os.environ.get("TVADAPT_QUIET"):
        yield
        return
    t0 = time.monotonic()
    if not fresh:
        newest = _newest(where)
        yield
        seconds = time.monotonic() - t0
        if seconds > AFTER and _newest(where) > newest:
            sys.stderr.write(f"tvadapt: compiled {what} again (its cache in {where} was out of date) in {seconds:.1f} s\n")
            sys.stderr.flush()
        return
    shown = threading.Event()
    lock = threading.Lock()

    def show():
        with lock:
            if not done:
                sys.stderr.write(f"tvadapt: compiling {what} (first use; cached in {where}) ...")
                sys.stderr.flush()
                shown.set()

    done = False
    timer = threading.Timer(AFTER, show)
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        with lock:
            done = True
        timer.cancel()
        if shown.is_set():
            sys.stderr.write(f" {time.monotonic() - t0:.1f} s\n")
            sys.stderr.flush()
