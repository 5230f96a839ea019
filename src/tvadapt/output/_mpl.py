"""The one matplotlib guard: matplotlib is the optional ``plot`` extra, and every figure of tvadapt comes through here.

:func:`missing` is how a writer of many figures (a sweep, a study, a tuning, the separation) skips them with one
line on its log; :func:`pyplot` and :func:`require` are how a caller that must draw gets matplotlib or one
ImportError that says how to install it.
"""

from __future__ import annotations

import importlib.util

INSTALL = "pip install 'tvadapt[plot]'"


def available() -> bool:
    """True when matplotlib can be imported (nothing is imported)."""
    return importlib.util.find_spec("matplotlib") is not None


def missing(log, who: str, what: str = "figures skipped") -> bool:
    """True, with ``"tvadapt WHO: WHAT: matplotlib is not installed (pip install ...)"`` on ``log``, when matplotlib
    is missing; False when it is there."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        log.write(f"tvadapt {who}: {what}: matplotlib is not installed ({INSTALL})\n")
        return True
    return False


def require(what: str) -> None:
    """Raise ``ImportError("WHAT needs matplotlib: pip install ...")`` when matplotlib is missing."""
    try:
        import matplotlib  # noqa: F401
    except ImportError as exc:
        raise ImportError(f"{what} needs matplotlib: {INSTALL}") from exc


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (files only, no window)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt
