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


def loads(text: str, where: str = "scenario", controller: str | None = None, base: PathLike | None = None) -> Scenario:
    """The scenario of TOML ``text`` (``where`` names it in messages), validated; ``controller`` replaces its
    ``controller`` key first (see :func:`tvadapt.scenarios.scenario`); ``base``: the folder the URDF paths in it
    are relative to (the file's; default the current folder)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{where}: not valid TOML: {exc}") from None
    if not isinstance(data, dict):  # pragma: no cover - tomllib always gives a table
        raise ScenarioError(f"{where}: not a table")
    if controller is not None:
        data["controller"] = controller
    if base is not None:
        from ._robot import resolve_paths
        resolve_paths(data, Path(base))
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
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise ScenarioError(f"{path}: not a text file (scenario files are UTF-8 TOML)") from None
    return loads(text, str(path), controller=controller, base=path.parent)


def dumps(scenario: Scenario) -> str:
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
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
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


def set_path(data: dict, path, value, label: str = "") -> None:
    """Set ``data[path[0]][path[1]]... = value`` in a plain scenario dict, creating tables on the way."""
    node = data
    for p in path[:-1]:
        nxt = node.get(p)
        if nxt is None:
            nxt = node[p] = {}
        if not isinstance(nxt, dict):
            raise ScenarioError(f"{label}{'.'.join(path)}: {p!r} is not a table")
        node = nxt
    node[path[-1]] = value
