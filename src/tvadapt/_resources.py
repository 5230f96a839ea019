"""What the machine has, and what tvadapt may take of it: worker processes capped at the cores this process may use,
and search budgets at :data:`MAX_BUDGET` (a budget of 10^7 runs for days: no command should start that by a typo)."""

from __future__ import annotations

import os
import sys

MAX_BUDGET = 100_000  # designs (tvadapt design) or trials (tvadapt tune) per controller


def cores() -> int:
    """The cores this process may run on (its CPU affinity where the system says, else the machine's count)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - macOS, Windows
        return max(1, os.cpu_count() or 1)


def cap_workers(workers: int | None, option: str = "--workers", log=None) -> int | None:
    """``workers`` capped at :func:`cores` (more processes than cores only share them, each with its own memory),
    saying so in one line on ``log`` (stderr); None stays None (the caller's default)."""
    if workers is None:
        return None
    n = cores()
    if workers > n:
        print(f"tvadapt: {option} {workers}: capped at this machine's {n} core(s)", file=log or sys.stderr)
        return n
    return workers
