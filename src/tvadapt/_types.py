"""The types of the public API's arguments (for annotations only)."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, TypeAlias

if TYPE_CHECKING:
    from .scenarios._scenario import Scenario

#: A file's path: a string or a :class:`pathlib.Path`.
PathLike: TypeAlias = "str | os.PathLike[str]"
#: A scenario: a :class:`~tvadapt.Scenario`, a built-in scenario's name or the path of a scenario TOML file.
ScenarioLike: TypeAlias = "Scenario | str | os.PathLike[str]"
#: Scenario keys to change: ``KEY=VALUE`` strings (as ``--set`` takes them) or ``{dotted key or key path: value}``.
Settings: TypeAlias = "Sequence[str] | Mapping[str | tuple[str, ...], Any]"
