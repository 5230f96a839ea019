"""Every numeric key of every built-in scenario, fed every extreme value: a one-line error or a run that is ok.

The values: -1e308, -1, 0, 1e-300, 1e308, nan, inf, -inf, true, "x", [], {} (nan and the infinities are not
TOML, so they go in as a Python dict through the same conversion a file takes). Each goes in for the
whole key and, for a list, for its first entry. Whatever comes in: a :class:`ScenarioError` of one line
starting with the file and the key (the CLI prints it as one line and exits 2; see
test_cli_gives_one_line below) or a scenario that validates (every controller's design built) and
runs, shortened to two control periods on the uncompiled loop, with status ok and finite records;
never another exception. The range check comes before any arithmetic, so ``interval = -1e308`` is
``control.gains.interval: must be > 0``, not an OverflowError.
"""

import dataclasses
import math
import time
import tomllib

import pytest

from schemafuzz import check, label
from tvadapt._errors import ScenarioError
from tvadapt.scenarios import builtin_names, builtin_text

VALUES = [-1e308, -1, 0, 1e-300, 1e308, math.nan, math.inf, -math.inf, True, "x", [], {}]


def _numeric(v):
    return (isinstance(v, (int, float)) and not isinstance(v, bool)) or (
        isinstance(v, list) and bool(v) and all(_numeric(x) for x in v))


def numeric_leaves(d, prefix=()):
    """(path, value) of every numeric key or numeric list of a TOML table, arrays of tables included."""
    for k, v in d.items():
        p = prefix + (k,)
        if isinstance(v, dict):
            yield from numeric_leaves(v, p)
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for i, x in enumerate(v):
                yield from numeric_leaves(x, p + (i,))
        elif _numeric(v):
            yield p, v


def cases(data):
    """(path, value): each value for the whole key and, for a list, for its first entry; a case that gives the
    same file as one before (a number for a one-entry list is that list) is not repeated."""
    import json
    seen = set()
    for path, old in numeric_leaves(data):
        if not _representative(data, path):  # the Panda's tables have hundreds of keys
            continue
        for v in VALUES:
            for p in (path, path + (0,)) if isinstance(old, list) else (path,):
                # a case changes the file only at ``path``: the file is the same as another case's when the value
                # there is (no copy of the whole file per case: it was most of this test's time)
                if p == path:
                    here = [v] if isinstance(old, list) and isinstance(v, (int, float)) and not isinstance(v, bool) else v
                else:  # the list's first entry
                    here = [v] + list(old[1:])  # what the schema makes of a bare number for a list
                text = json.dumps(here, sort_keys=True, default=repr)
                key = "the file itself" if text == json.dumps(old, sort_keys=True, default=repr) else (path, text)
                if key not in seen:
                    seen.add(key)
                    yield p, v


COUNTS = {}
BIG_TABLE = 20  # a per-coefficient table this long (the Panda's 58 estimates) is represented by its first 3 keys
MANY_JOINTS = 4  # the joints' tables of an arm with more joints ([[control.desired]]) by their first 2


def _representative(data, path) -> bool:
    """False for a key of a per-coefficient table with more than BIG_TABLE keys beyond its first three, for a
    joint's table of [[control.desired]] beyond the second of more than MANY_JOINTS, and in a designed
    controller's own per-coefficient tables ([controllers.NAME.gamma], .sets, .nominal, ...) for every
    coefficient but the first (each controller's scalar keys all stay, and [control.gains] is tested whole): the
    schema treats all of them alike, and every case of the Panda's would take minutes on the uncompiled loop."""
    node = data
    for i, p in enumerate(path):
        if path[0] == "controllers" and i == 3 and isinstance(node, dict):
            return p == next(iter(node))
        if isinstance(node, dict) and len(node) > BIG_TABLE and i > 0:
            return p in list(node)[:3]
        if isinstance(node, list) and len(node) > MANY_JOINTS and all(isinstance(x, dict) for x in node):
            return p < 2
        node = node[p]
    return True



@pytest.mark.parametrize("name", builtin_names())
def test_every_numeric_key_with_every_extreme_value(name):
    if name.startswith("sep-filling") or name == "filling-arm":
        pytest.importorskip("sympy")
    data = tomllib.loads(builtin_text(name))
    t0 = time.monotonic()
    bad, n = [], 0
    for path, value in cases(data):  # the representative keys only (cases skips the others)
        n += 1
        why = check(name, data, path, value, allow_diverged=False)
        if why is not None:
            bad.append(f"{label(path)} = {value!r}: {why}")
    COUNTS[name] = (n, time.monotonic() - t0)
    assert n > 100
    assert not bad, f"{len(bad)} of {n} cases misbehave:\n" + "\n".join(bad[:40])


def test_the_issue_case_interval(capsys, tmp_path):
    """interval = -1e308: the one-line error of the CLI (exit 2), not an OverflowError traceback."""
    from tvadapt._cli import main
    f = tmp_path / "s.toml"
    f.write_text(builtin_text("paper-single-link").replace("interval = 0.002", "interval = -1e308"))
    assert main(["run", str(f)]) == 2
    err = capsys.readouterr().err
    assert err == f"tvadapt: error: {f}: control.gains.interval: must be > 0, got -1e+308\n"


def test_cli_gives_one_line(capsys, tmp_path):
    """The same path through the command line: a few of the values, each a one-line error and exit 2."""
    from tvadapt._cli import main
    for raw in ("-1e308", "1e308", "nan", "inf", "true", '"x"', "[]", "{}"):
        code = main(["run", "paper-two-link", "--set", f"control.gains.Kv={raw}", "--set", "loop.duration=0.004"])
        err = capsys.readouterr().err
        assert code == 2 and err.count("\n") == 1 and err.startswith("tvadapt: error: --set: control.gains.Kv"), (raw, err)


def _schema_classes():
    from tvadapt.scenarios import _schema as schema
    from tvadapt.scenarios._scenario import Scenario
    seen, todo = [], [Scenario]
    while todo:
        cls = todo.pop()
        if cls in seen:
            continue
        seen.append(cls)
        for tp in schema._type_hints(cls).values():
            todo += [a for a in _leaf_types(tp) if dataclasses.is_dataclass(a)]
    return seen


def _leaf_types(tp):
    import typing
    args = typing.get_args(tp)
    if not args:
        return [tp]
    return [x for a in args if a is not Ellipsis for x in _leaf_types(a)]


def test_every_numeric_field_of_the_schema_has_a_range():
    """The class closed, not the case: a numeric key added to the schema without a range fails here, and every
    default lies in its range. (The range is what the file is checked against before any arithmetic.)"""
    from tvadapt.scenarios import _schema as schema
    classes = _schema_classes()
    assert {c.__name__ for c in classes} >= {"Scenario", "Plant", "Loop", "Control", "Gains", "Signal", "Ramp", "ProjectionSet"}
    checked = 0
    for cls in classes:
        hints = schema._type_hints(cls)
        for f in dataclasses.fields(cls):
            numeric = [t for t in _leaf_types(hints[f.name]) if t in (int, float)]
            if not numeric:  # strings, tables of strings, the raw [controllers.NAME] tables (checked as Gains)
                continue
            lim = f.metadata.get("limits")
            assert isinstance(lim, schema.Limits), f"{cls.__name__}.{f.name}: a numeric field without limits(...)"
            assert lim.lo < lim.hi and math.isfinite(lim.lo) and math.isfinite(lim.hi)
            default = f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default
            for v in _numbers(default):
                lim.check(v, f"{cls.__name__}.{f.name}", isinstance(v, int))
            checked += 1
    assert checked >= 45


def _numbers(v):
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        yield v
    elif isinstance(v, (list, tuple)):
        for x in v:
            yield from _numbers(x)
    elif isinstance(v, dict):
        for x in v.values():
            yield from _numbers(x)


def test_limits_messages():
    from tvadapt.scenarios._schema import Limits
    with pytest.raises(ScenarioError, match=r"^k: must be an integer >= 1, got 0$"):
        Limits(1, 20).check(0, "k", True)
    with pytest.raises(ScenarioError, match=r"^k: must be <= 1e\+06, got 1e\+308$"):
        Limits(0.0, 1e6).check(1e308, "k", False)
    with pytest.raises(ScenarioError, match=r"^k: must be > 0 \(why\), got -1$"):
        Limits(0.0, 1.0, lo_open=True, why="why").check(-1, "k", False)
    with pytest.raises(ScenarioError, match=r"^k: must satisfy 0 < eps < 1, got 1.0$"):
        Limits(0.0, 1.0, True, True, text="must satisfy 0 < eps < 1").check(1.0, "k", False)
    Limits(0.0, 1.0).check(1.0, "k", False)  # inclusive
