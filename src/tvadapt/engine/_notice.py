"""One line on stderr when something compiles for longer than a second: what, why, where it is cached."""

from __future__ import annotations

import contextlib
import os
import sys
import threading
import time

# after this many seconds of compiling, the line appears (a cache load, or a small model, stays silent)
AFTER = 1.0


@contextlib.contextmanager
def compiling(what: str, where, fresh: bool):
    """Around a compile (or a cache load) of ``what``: if it lasts longer than :data:`AFTER` seconds, one line
    ``tvadapt: compiling WHAT (first use; cached in WHERE) ...`` and, when done, its time.

    ``fresh``: nothing of it is in numba's cache yet (then the line says "first use"; otherwise the cache is
    being loaded or revalidated). ``TVADAPT_QUIET=1`` silences it."""
    if os.environ.get("TVADAPT_QUIET"):
        yield
        return
    t0 = time.monotonic()
    shown = threading.Event()
    lock = threading.Lock()

    def show():
        with lock:
            if not done:
                why = "first use" if fresh else "the cache is being checked"
                sys.stderr.write(f"tvadapt: compiling {what} ({why}; cached in {where}) ...")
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
