"""The compiled closed loop (docs/engine.md): the kernel of :mod:`._kernel` specialised on a model
pair by :mod:`._build`, compiled with numba when it is importable, else run by Python."""

from ._build import NotCompilable, cache_dir, engine_for, numba_available

__all__ = ["NotCompilable", "cache_dir", "engine_for", "numba_available"]
