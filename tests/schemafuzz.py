"""Helpers shared by tests/test_extremes.py and tests/test_fuzz.py: one case = a built-in scenario's data with
one key set to one value; its outcome must be a one-line ScenarioError naming the file, or a scenario that
validates (every controller's design built) and runs, shortened to two control periods on the uncompiled
loop, to a finite record."""

from __future__ import annotations

import dataclasses
import typing
import warnings

import numpy as np

import tvadapt
from tvadapt._errors import ScenarioError
from tvadapt.scenarios._io import _from_dict
from tvadapt.scenarios._validate import validate


def set_path(data, path, value):
    """data[path[0]][path[1]]... = value, making the tables (and, for an index, the lists of tables) on the way."""
    node = data
    for here, nxt in zip(path[:-1], path[1:], strict=True):
        if isinstance(here, int):
            while len(node) <= here:
                node.append({})
            if not isinstance(node[here], dict):
                node[here] = {}
            node = node[here]
            continue
        want = [] if isinstance(nxt, int) else {}
        if not isinstance(node.get(here), type(want)):
            node[here] = want
        node = node[here]
    last = path[-1]
    if isinstance(last, int):
        while len(node) <= last:
            node.append({} if not node or isinstance(node[0], dict) else 0.0)
    node[last] = value


def label(path) -> str:
    return ".".join(f"[{p}]" if isinstance(p, int) else p for p in path).replace(".[", "[")


def tree_copy(x):
    """A copy of TOML data (tables, lists, scalars): what ``copy.deepcopy`` gives for it, several times faster."""
    if isinstance(x, dict):
        return {k: tree_copy(v) for k, v in x.items()}
    if isinstance(x, list):
        return [tree_copy(v) for v in x]
    return x  # a number, a string, a bool, a date: immutable


def check(name: str, data: dict, path, value, allow_diverged: bool) -> str | None:
    """None when the case behaves; else what went wrong (one line)."""
    d = tree_copy(data)
    set_path(d, path, tree_copy(value))
    where = f"{name}.toml"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sc = _from_dict(d, where)
            validate(sc, where)
    except ScenarioError as exc:
        msg = str(exc)
        if "\n" in msg or not msg.startswith(f"{where}: ") or len(msg) > 500:
            return f"not a one-line error naming the file: {msg!r}"
        return None
    except Exception as exc:  # noqa: BLE001 - the point: no other exception
        return f"{type(exc).__name__}: {str(exc)[:200]}"
    return short_run(sc, allow_diverged)


def short_run(sc, allow_diverged: bool) -> str | None:
    from tvadapt.controllers._build import control_period
    Tc = control_period(sc)
    short = dataclasses.replace(sc, loop=dataclasses.replace(sc.loop, duration=min(sc.loop.duration, 2 * Tc)))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = tvadapt.simulate(short, progress=False, engine="python")
        r.metrics()
    except ScenarioError as exc:
        return f"valid, but the run refused it: {exc}"
    except Exception as exc:  # noqa: BLE001
        return f"valid, but the run raised {type(exc).__name__}: {str(exc)[:200]}"
    if r.status == "diverged" and allow_diverged and r.message and not r.complete:
        return None
    if r.status == "reflex" and sc.loop.torque_rate_limit and r.message:
        return None  # a valid torque-rate limit the law's commands exceed: the robot's reflex, stated in one line
    if r.status != "ok":
        return f"valid, but the run is {r.status}: {r.message[:200]}"
    if not all(np.all(np.isfinite(a)) for a in (r.q, r.dq, r.tau, r.theta)):
        return "valid, but the record is not finite"
    return None


# ---------------------------------------------------------------------------------------
# the schema as (path, leaf type) pairs: every table, every key
# ---------------------------------------------------------------------------------------

def _hints(cls):
    from tvadapt.scenarios import _schema as schema
    return schema._type_hints(cls)


def schema_keys(base: dict, model_names: dict):
    """Every key of the schema, as (path, type, owner) with owner = "Class.field", on a base scenario's data.

    Tables keyed by name (``plant.parameters``, ``gamma``, ``sets``...) get a valid name of the base's models
    (``model_names``: table -> names) and an unknown one (``zz``); arrays of tables get their first entry;
    ``[controllers.NAME]``: every controller's table, and each key of Gains under one of them in
    turn. A Signal or a ProjectionSet is a key itself (a number, an expression or a table) and a table of keys.
    """
    from tvadapt.controllers._registry import CONTROLLER_NAMES
    from tvadapt.scenarios import _schema as schema
    from tvadapt.scenarios._scenario import Scenario
    out = []
    turn = [0]

    def walk(cls, prefix):
        for f in dataclasses.fields(cls):
            walk_field(cls, f, prefix)

    def walk_field(cls, f, prefix):
        hints = _hints(cls)
        key = f.metadata.get("key", f.name)
        tp = hints[f.name]
        owner = f"{cls.__name__}.{f.name}"
        path = prefix + (key,)
        origin, args = typing.get_origin(tp), typing.get_args(tp)
        if f.name == "controllers":  # GainsOverride tables, read as Gains: each controller's table, and each key of
            names = CONTROLLER_NAMES  # Gains in one of them (in turn: every controller gets some)
            for c in names:
                out.append((path + (c,), dict, owner))
                out.append((path + (c, "zz"), float, owner))
            for g in dataclasses.fields(schema.Gains):
                c = names[turn[0] % len(names)]
                turn[0] += 1
                walk_field(schema.Gains, g, path + (c,))
            return
        if dataclasses.is_dataclass(tp):
            out.append((path, tp, owner))  # the table itself: a number, a string, a list where a table belongs
            walk(tp, path)
            return
        out.append((path, tp, owner))
        if origin is dict:
            vtp = args[1]
            names = model_names.get(f.name, ())
            for n in list(names[:1]) + ["zz"]:
                out.append((path + (n,), vtp, owner))
                if dataclasses.is_dataclass(vtp):
                    walk(vtp, path + (n,))
        elif origin is tuple and dataclasses.is_dataclass(args[0]):
            out.append((path + (0,), args[0], owner))
            walk(args[0], path + (0,))

    walk(Scenario, ())
    return out


# the value classes every key is fed: each kind a handful of values
KINDS = {
    "int": [0, 3, -1, 2**70],
    "float": [0.5, -0.5, 1e-300, 1e308, -1e308],
    "non-finite": [float("nan"), float("inf"), float("-inf")],
    "bool": [True],
    "string": ["", "sin(t)", "__import__('os')", "../../x", "hold"],
    "list": [[], [1.0], [0.5, 2.0, 3.0], ["x"], [[1.0]]],
    "table": [{}, {"zz": 1.0}, {"offset": 1.0}, {"centre": [0.0], "half_width": [1.0]}],
}
