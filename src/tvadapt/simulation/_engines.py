"""Which kernel runs a loop: compiled when numba is importable and the models compile (``engine = "auto"``)."""

from __future__ import annotations

import sys

from ..engine._build import NotCompilable, engine_for, numba_available


def kernel_for(plant_model, design_model, engine: str = "auto"):
    """The loop's kernel for a model pair: compiled when possible (``engine = "auto"``)."""
    if engine == "python" or (engine == "auto" and not numba_available()):
        return engine_for(plant_model, design_model, compiled=False)
    try:
        return engine_for(plant_model, design_model, compiled=True)
    except NotCompilable as exc:
        if engine == "compiled":
            raise
        note(f"{exc}; running the uncompiled loop")
        return engine_for(plant_model, design_model, compiled=False)


def note(text: str) -> None:
    sys.stderr.write(f"tvadapt: {text}\n")
