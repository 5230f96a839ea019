"""How a model's compile time grows with its size: planar chains of 2 to 6 links, each in a new process.

    .venv/bin/python benchmarks/bench_model_compile.py [N ...]     (default: 2 3 4 6)

Each model is derived from its Lagrangian (SymPy, ``tvadapt.models.symbolic.planar_chain``) into an empty
cache, then compiled by the engine as its five C functions (``tvadapt.engine._models``); printed:
the derivation's time, the generated module's length in lines and the compile's time. The generic
kernel is not compiled here (it serves every model). Nothing is asserted.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile

CODE = """
import inspect, sys, time
from tvadapt.engine._models import model_functions
from tvadapt.models.symbolic import planar_chain
from tvadapt.models.symbolic._chain import Link
n = {n}
t = time.perf_counter()
m = planar_chain("bench-chain-{n}", [Link(length=0.5, mass=1.0, com=0.25, inertia=0.02) for _ in range(n)])
t1 = time.perf_counter()
lines = len(inspect.getsource(sys.modules[type(m).__module__]).splitlines())
model_functions(m, True)
print(t1 - t, lines, time.perf_counter() - t1)
"""


def main(sizes) -> None:
    print(f"{os.cpu_count()} cores; load average {os.getloadavg()[0]:.2f}")
    for n in sizes:
        with tempfile.TemporaryDirectory() as d:
            env = dict(os.environ, TVADAPT_CACHE_DIR=d, TVADAPT_QUIET="1")
            res = subprocess.run([sys.executable, "-c", CODE.format(n=n)], env=env, capture_output=True, text=True)
            if res.returncode != 0:
                raise SystemExit(res.stderr[-2000:])
            derive, lines, comp = res.stdout.split()
            print(f"  {n} links: derivation {float(derive):.1f} s, module {lines} lines, compile {float(comp):.1f} s")
    print(f"load average {os.getloadavg()[0]:.2f} after")


if __name__ == "__main__":
    main([int(a) for a in sys.argv[1:]] or [2, 3, 4, 6])
