"""The compiled closed loop (docs/engine.md): the kernel of :mod:`.kernel` specialised on a model
pair by :mod:`.build`, compiled with numba when it is importable, else run by Python."""

from .build import NotCompilable, cache_dir, engine_for, numba_available

__all__ = ["NotCompilable", "cache_dir", "engine_for", "numba_available"]
