"""The types of the public API's arguments (for annotations only)."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, TypeAlias

if TYPE_CHECKING:
    from .scenarios._scenario import Scenario

PathLike: TypeAlias = "str | os.PathLike[str]"
ScenarioLike: TypeAlias = "Scenario | str | os.PathLike[str]"  # a Scenario, a built-in name or a TOML file's path
Settings: TypeAlias = "Sequence[str] | Mapping[str | tuple[str, ...], Any]"  # KEY=VALUE strings (as --set), or {dotted key or key path: value}
