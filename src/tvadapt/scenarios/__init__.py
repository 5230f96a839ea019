"""Scenarios: the schema, TOML input and output, validation, and the built-in ones."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .._types import ScenarioLike

from importlib import resources
from pathlib import Path

from .._errors import ScenarioError
from ._for_model import gains_by_rule, scenario_for
from ._io import dumps, load, loads, with_settings
from ._motion import Planner
from ._scenario import Scenario


def builtin_names() -> list[str]:
    """The names of the built-in scenarios, sorted (``tvadapt list`` prints them)."""
    files = resources.files(__package__).joinpath("builtin")
    return sorted(p.name[:-5] for p in files.iterdir() if p.name.endswith(".toml"))


def builtin_text(name: str) -> str:
    """The TOML text of the built-in scenario ``name`` (``tvadapt scenario show NAME``); an unknown name is a
    :class:`~tvadapt.ScenarioError` naming the closest one."""
    if name not in builtin_names():
        import difflib
        near = difflib.get_close_matches(name, builtin_names(), n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise ScenarioError(f"scenario: no built-in scenario {name!r}{hint}; built-in: {', '.join(builtin_names())}")
    return resources.files(__package__).joinpath("builtin", f"{name}.toml").read_text(encoding="utf-8")


def scenario(name_or_path: ScenarioLike, controller: str | None = None) -> Scenario:
    """A built-in scenario by name, or a scenario TOML file by path; a Scenario built in Python is
    validated like a file (the same one-line ScenarioErrors), then returned as is.

    ``controller``: the scenario as it runs that controller (its ``controller`` key replaced before it is
    validated): that one's gains must be complete, the others' may be missing (``tvadapt run FILE --controller pd-ff``
    on a file with a baseline's gains only)."""
    if isinstance(name_or_path, Scenario):
        from ._validate import validate
        if controller is not None and controller != name_or_path.controller:
            import dataclasses
            name_or_path = dataclasses.replace(name_or_path, controller=controller)
        validate(name_or_path, "scenario")
        return name_or_path
    s = str(name_or_path)
    if s in builtin_names():
        return loads(builtin_text(s), s, controller=controller)
    if s.endswith(".toml") or Path(s).exists():
        return load(s, controller=controller)
    return loads(builtin_text(s), s)  # raises with the list of names


__all__ = ["Scenario", "scenario", "builtin_names", "builtin_text", "load", "loads", "dumps", "with_settings",
           "scenario_for", "gains_by_rule", "Planner"]
