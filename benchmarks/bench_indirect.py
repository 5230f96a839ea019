"""What an indirect call to a model function costs inside the compiled kernel (docs/engine.md).

    .venv/bin/python benchmarks/bench_indirect.py

The kernel reaches the models through C function addresses (tvadapt.engine._fnptr), so LLVM cannot inline a
model function into it. This times one million evaluations of the two-link arm's mass matrix (30) in a
compiled loop: through the address, as the kernel calls it, against the same ``_into`` function called
directly (compiled into the loop, which LLVM may inline), in the same process, best of 7. Nothing is asserted.
"""

from __future__ import annotations

import os
import time

import numba
import numpy as np

from tvadapt.engine import _fnptr as fnptr
from tvadapt.engine._build import engine_for
from tvadapt.models import TwoLink

N = 1_000_000


def main() -> None:
    fnptr.register()
    model = TwoLink()
    addr = engine_for(model, model, True).fns[fnptr.PM_MASS]
    direct = numba.njit(fastmath=False, error_model="numpy")(engine_for(model, model, False).fns[fnptr.PM_MASS])

    @numba.njit
    def through_address(f, q, phi, M, n):
        acc = 0.0
        for i in range(n):
            q[1] = i * 1e-6
            fnptr.call3(f, q, phi, M)
            acc += M[0, 0]
        return acc

    @numba.njit
    def inlined(q, phi, M, n):
        acc = 0.0
        for i in range(n):
            q[1] = i * 1e-6
            direct(q, phi, M)
            acc += M[0, 0]
        return acc

    q, phi, M = np.zeros(2), np.array([3.4, 0.4, 0.3]), np.empty((2, 2))
    a = through_address(addr, q, phi, M, 10)
    b = inlined(q, phi, M, 10)
    assert a == b  # the same function, the same bits

    def best(f):
        out = []
        for _ in range(7):
            t = time.perf_counter()
            f()
            out.append(time.perf_counter() - t)
        return min(out)
    t_ind = best(lambda: through_address(addr, q, phi, M, N))
    t_dir = best(lambda: inlined(q, phi, M, N))
    print(f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}; two-link mass matrix (one cos, four entries), {N} calls:")
    print(f"  through its C address (the kernel's call): {1e9 * t_ind / N:.1f} ns per call")
    print(f"  compiled into the caller (LLVM may inline): {1e9 * t_dir / N:.1f} ns per call")
    print(f"  the indirect call costs {1e9 * (t_ind - t_dir) / N:.1f} ns more per call")


if __name__ == "__main__":
    main()
