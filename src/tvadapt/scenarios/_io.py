"""Scenarios to and from TOML. Reading never evaluates anything: TOML is data."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .._types import PathLike, Settings

import tomllib
from collections.abc import Mapping
from pathlib import Path

import tomli_w

from .._errors import ScenarioError
from ._scenario import Scenario
from ._schema import from_dict, to_dict

MAX_BYTES = 16 * 2**20  # a scenario file is kilobytes; more is not a scenario (and /dev/zero never ends)
MAX_DEPTH = 16  # tables and lists inside one another: a scenario needs 6 (controllers.NAME.sets.I.centre[0])


def read_text(path, limit: int | None = None) -> str:
    """A scenario file's text: a regular file of at most ``limit`` bytes (:data:`MAX_BYTES`), UTF-8 (else a one-line
    ScenarioError)."""
    from .._files import read_limited
    data = read_limited(path, "scenario file", MAX_BYTES if limit is None else limit)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise ScenarioError(f"{path}: not a text file (scenario files are UTF-8 TOML)") from None


def toml_loads(text: str, where: str) -> dict:
    """TOML text as a dict, with the parser's limits as one-line errors: syntax, an integer of more than 4300 digits,
    nesting deeper than :data:`MAX_DEPTH` (the parser recurses: thousands of levels were a RecursionError)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{where}: not valid TOML: {exc}") from None
    except RecursionError:
        raise ScenarioError(f"{where}: tables or lists nested too deeply (at most {MAX_DEPTH} levels)") from None
    except ValueError as exc:  # int('9' * 5000): Python's limit on integer digits
        raise ScenarioError(f"{where}: {str(exc).split(';')[0]} (no scenario key takes such a number)") from None
    check_depth(data, where)
    return data


def check_depth(value, where: str, limit: int = MAX_DEPTH) -> None:
    """Refuse tables and lists nested more than ``limit`` levels deep (walked with an explicit stack)."""
    stack = [(value, 0)]
    while stack:
        v, depth = stack.pop()
        if isinstance(v, dict | list | tuple):
            if depth >= limit:
                raise ScenarioError(f"{where}: tables or lists nested too deeply (at most {limit} levels)")
            stack.extend((x, depth + 1) for x in (v.values() if isinstance(v, dict) else v))


def loads(text: str, where: str = "scenario", controller: str | None = None, base: PathLike | None = None) -> Scenario:
    """The scenario of TOML ``text`` (``where`` names it in messages), validated; ``controller`` replaces its
    ``controller`` key first (see :func:`tvadapt.scenarios.scenario`); ``base``: the folder the URDF paths in it
    are relative to (the file's; default the current folder)."""
    data = toml_loads(text, where)
    if controller is not None:
        data["controller"] = controller
    if base is not None:
        from ._robot import resolve_paths
        resolve_paths(data, Path(base))
    check_joints_given(data, where)
    from ._validate import validate
    sc = _from_dict(data, where)
    validate(sc, where)
    return sc


def _from_dict(data: dict, where: str) -> Scenario:
    """The Scenario of ``data``; errors start with ``where`` (the file name) then the key."""
    try:
        return from_dict(Scenario, data)
    except ScenarioError as exc:
        raise ScenarioError(f"{where}: {exc}") from None


def load(path: PathLike, controller: str | None = None) -> Scenario:
    """The scenario file at ``path``, validated (``controller``: see :func:`loads`)."""
    path = Path(path)
    return loads(read_text(path), str(path), controller=controller, base=path.parent)


def dumps(scenario: Scenario) -> str:
    """The scenario as TOML text that :func:`loads` reads back to an equal scenario (empty tables left out)."""
    return tomli_w.dumps(_drop_empty(to_dict(scenario)))


def _drop_empty(d: dict) -> dict:
    """Empty lists and tables mean 'default'; leave them out of the file."""
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            v = _drop_empty(v)
            if not v:
                continue
        elif isinstance(v, list):
            if not v:
                continue
            v = [_drop_empty(x) if isinstance(x, dict) else x for x in v]
        out[k] = v
    return out


def parse_set(item: str) -> tuple[list[str], object]:
    """``KEY=VALUE`` from the command line: KEY a dotted path, VALUE a TOML value (a bare word is a string)."""
    if "=" not in item:
        raise ScenarioError(f"--set {item!r}: expected KEY=VALUE, e.g. loop.delay=1")
    key, raw = item.split("=", 1)
    path = [p for p in key.strip().split(".") if p]
    if not path:
        raise ScenarioError(f"--set {item!r}: empty key")
    if len(raw) > MAX_BYTES:
        raise ScenarioError(f"--set {'.'.join(path)}: a value of {len(raw)} characters; at most {MAX_BYTES}")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    except RecursionError:
        raise ScenarioError(f"--set {'.'.join(path)}: lists or tables nested too deeply (at most {MAX_DEPTH} levels)") from None
    except ValueError as exc:  # more than 4300 digits
        raise ScenarioError(f"--set {'.'.join(path)}: {str(exc).split(';')[0]} (no scenario key takes such a number)") from None
    check_depth(value, f"--set {'.'.join(path)}")
    return path, value


def with_settings(scenario: Scenario, settings: Settings) -> Scenario:
    """A copy of ``scenario`` with dotted-key settings applied, validated like a file."""
    data = to_dict(scenario)
    items = settings.items() if isinstance(settings, Mapping) else [parse_set(s) for s in settings]
    for path, value in items:
        set_path(data, path.split(".") if isinstance(path, str) else path, value, "--set ")
    from ._validate import validate
    where = "--set" if not isinstance(settings, Mapping) else "scenario"
    sc = _from_dict(data, where)
    validate(sc, where)
    return sc


def check_joints_given(data: dict, where: str) -> None:
    """``control.joints = []`` is refused: an empty list would silently mean every joint (leave the key out for that)."""
    control = data.get("control")
    if isinstance(control, dict) and isinstance(control.get("joints"), list) and not control["joints"]:
        raise ScenarioError(f"{where}: control.joints: must name at least one joint (leave it out to control every joint)")


def set_path(data: dict, path, value, label: str = "") -> None:
    """Set ``data[path[0]][path[1]]... = value`` in a plain scenario dict, creating tables on the way."""
    if list(path) == ["control", "joints"] and isinstance(value, list | tuple) and not value:
        raise ScenarioError(f"{label}control.joints: must name at least one joint (leave it out to control every joint)")
    check_depth(value, f"{label}{'.'.join(path)}")
    node = data
    for p in path[:-1]:
        nxt = node.get(p)
        if nxt is None:
            nxt = node[p] = {}
        if not isinstance(nxt, dict):
            raise ScenarioError(f"{label}{'.'.join(path)}: {p!r} is not a table")
        node = nxt
    node[path[-1]] = value
