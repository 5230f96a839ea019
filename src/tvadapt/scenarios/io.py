"""Scenarios to and from TOML. Reading never evaluates anything: TOML is data."""

from __future__ import annotations

import tomllib
from pathlib import Path

import tomli_w

from ..errors import ScenarioError
from .schema import Scenario, from_dict, to_dict


def loads(text: str, where: str = "scenario") -> Scenario:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{where}: not valid TOML: {exc}") from None
    from .validate import validate
    sc = from_dict(Scenario, data, where)
    validate(sc, where)
    return sc


def load(path) -> Scenario:
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read: {exc.strerror}") from None
    return loads(text, str(path))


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
