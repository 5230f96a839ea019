"""Compile tvadapt's kernel and the built-in models into the cache now, instead of on first use.

``tvadapt compile`` (and ``python -m tvadapt.simulation._warm``) runs each compiled entry point of the generic
kernel once on a two-sample run of a built-in scenario (``run_loop``) and one step of its controller
(``realtime_step_flat``): numba compiles them for the types every scenario uses and files them in
its on-disk cache; the built-in models (``single-link``, ``two-link``) and, with SymPy, the derived
models of the built-in scenarios are compiled or derived too. A second call only loads the cache.

The first compile of a process with an empty cache starts this module in a second process for the
entry points it does not need itself (``tvadapt.engine._build``), so that on a machine with two cores
both compile at once and a later ``make_controller`` finds its step compiled.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time

import numpy as np

from .._errors import ScenarioError
from ..engine._build import ENTRIES, engine_for, numba_available, wait_beside
from ..scenarios import builtin_names, scenario
from ..scenarios._robot import plant_model
from ._loop import simulate
from ._realtime import make_controller

SCENARIO = "paper-single-link"


def compile_entry(name: str) -> None:
    """Compile (or load) one entry point of the generic kernel by running it on a tiny case."""
    sc = scenario(SCENARIO)
    if name == "run_loop":
        sc = dataclasses.replace(sc, loop=dataclasses.replace(sc.loop, duration=2 * sc.loop.Ts, settle_time=0.0))
        simulate(sc, engine="compiled")
    elif name == "law_c":
        from ..engine._build import generic_kernel
        generic_kernel(True).law_address()
    elif name.startswith("apart_"):
        from ..engine._build import generic_kernel
        generic_kernel(True).apart_addresses()
    elif name == "realtime_step_flat":
        c = make_controller(sc)
        n = c.design.open_loop.shape[0]
        c.step(0.0, np.zeros(n), np.zeros(n))
    else:
        raise ValueError(f"unknown entry point {name!r}; allowed: {', '.join(ENTRIES)}")


def compile_models(log=None) -> list[str]:
    """Compile the models of the built-in scenarios (deriving the symbolic ones first, with SymPy); their names
    (progress to ``log``, sys.stderr as it is at the call when None)."""
    log = sys.stderr if log is None else log
    names: list[str] = []
    skipped: dict[str, list[str]] = {}
    for sc_name in builtin_names():
        try:
            spec = scenario(sc_name).plant_spec
            if spec.simulator != "builtin":
                continue
            model = plant_model(spec)
        except (ImportError, ScenarioError) as exc:  # a derived model without the symbolic extra
            skipped.setdefault(str(exc).split(": ", 1)[-1], []).append(sc_name)
            continue
        if model.name not in names:
            engine_for(model, model, True)
            names.append(model.name)
    for reason, scenarios in skipped.items():
        log.write(f"tvadapt compile: skipped the models of {', '.join(scenarios)} ({reason})\n")
    return names


def warm(entries=ENTRIES, models: bool = True, log=None) -> dict:
    """Compile ``entries`` and (``models``) the built-in models; returns the seconds the kernel and the models took
    (progress to ``log``, sys.stderr as it is at the call when None)."""
    log = sys.stderr if log is None else log
    if not numba_available():
        log.write("tvadapt compile: numba is not installed (the 'fast' extra) or TVADAPT_NO_COMPILE is set: nothing to compile\n")
        return {}
    took = {}
    t = time.monotonic()
    for name in entries:
        compile_entry(name)
        wait_beside()  # a first compile may have started the other entry points in a second process: load, not redo
    if entries:  # one figure: the entry points compile at the same time, in two processes
        took["tvadapt's kernel (" + ", ".join(entries) + ")"] = time.monotonic() - t
    if models:
        t = time.monotonic()
        names = compile_models(log)
        took["models: " + ", ".join(names)] = time.monotonic() - t
    return took


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m tvadapt.simulation._warm", description=__doc__.splitlines()[0])
    p.add_argument("--entries", default=",".join(ENTRIES), help=f"comma-separated entry points (default: {','.join(ENTRIES)})")
    p.add_argument("--no-models", action="store_true", help="only the kernel's entry points")
    a = p.parse_args(argv)
    took = warm([e for e in a.entries.split(",") if e], models=not a.no_models)
    for k, v in took.items():
        print(f"  {k}: {v:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
