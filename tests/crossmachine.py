"""Comparing numbers computed on two machines: a shipped file against what the code computes here.

Floats written on one CPU and recomputed on another may differ in their last bits: NumPy picks its vector kernels at
run time (AVX-512, AVX2 or SSE, each summing in its own order), glibc's libm its FMA or non-FMA variants, numba the host
CPU's instructions. Such comparisons go through :func:`mismatches` with a tolerance stated and justified where it is
used; comparisons within one process stay bitwise (``==``, ``tobytes``).
"""

from __future__ import annotations

import math


def mismatches(expected, actual, rtol: float, path: str = "") -> list[str]:
    """Where two nested structures (dicts, lists, scalars: what TOML and JSON hold) differ: keys, lengths, types, strings,
    integers and booleans exactly; floats within ``rtol`` relative (of the larger magnitude; two zeros are equal).
    Returns one line per difference, empty when they agree."""
    out: list[str] = []
    if isinstance(expected, dict) and isinstance(actual, dict):
        if set(expected) != set(actual):
            out.append(f"{path or '.'}: keys differ: {sorted(set(expected) ^ set(actual))}")
        for k in sorted(set(expected) & set(actual)):
            out += mismatches(expected[k], actual[k], rtol, f"{path}.{k}")
    elif isinstance(expected, list) and isinstance(actual, list):
        if len(expected) != len(actual):
            out.append(f"{path}: {len(expected)} items against {len(actual)}")
        for i, (a, b) in enumerate(zip(expected, actual, strict=False)):
            out += mismatches(a, b, rtol, f"{path}[{i}]")
    elif isinstance(expected, float) and isinstance(actual, float):
        if not math.isclose(expected, actual, rel_tol=rtol, abs_tol=0.0):
            out.append(f"{path}: {expected!r} against {actual!r} (relative {abs(expected - actual) / max(abs(expected), abs(actual)):.2e})")
    elif type(expected) is not type(actual) or expected != actual:
        out.append(f"{path}: {expected!r} against {actual!r}")
    return out
