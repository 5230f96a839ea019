"""The curated public API: what ``tvadapt.__all__`` and each package's ``__all__`` list is there and public, and the
README and docs/ teach no name that no ``__all__`` lists (so a user never learns an internal)."""

from __future__ import annotations

import importlib
import pkgutil
import re
from pathlib import Path

import tvadapt

ROOT = Path(__file__).resolve().parents[1]


def packages() -> list[str]:
    return ["tvadapt"] + [m.name for m in pkgutil.walk_packages(tvadapt.__path__, "tvadapt.") if m.ispkg]


def test_every_package_says_what_a_user_may_import():
    for name in packages():
        mod = importlib.import_module(name)
        assert hasattr(mod, "__all__"), f"{name}: no __all__"
        for public in mod.__all__:
            assert hasattr(mod, public), f"{name}.__all__ lists {public!r}, which it does not have"
            assert not public.startswith("_") or public == "__version__", f"{name}.__all__ lists the private {public!r}"


def test_every_module_is_private_by_name():
    """Packages are the public surface; each module inside one is ``_name`` (docs/architecture.md)."""
    public = [m.name for m in pkgutil.walk_packages(tvadapt.__path__, "tvadapt.")
              if not m.ispkg and not m.name.rsplit(".", 1)[1].startswith("_")]
    assert not public, f"modules with a public name (make them _name, tools/privatise-modules): {public}"


def test_the_top_level_api_is_what_the_readme_uses():
    assert {"scenario", "simulate", "make_controller", "Controller", "Scenario", "ScenarioError", "Result", "load_result",
            "CONTROLLER_NAMES", "builtin_names", "scenario_for", "sweep", "report", "tune", "design", "__version__"} == set(tvadapt.__all__)


def documented_imports():
    """(module, name) of every ``from tvadapt... import a, b`` in the README's and docs' code."""
    for path in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for line in path.read_text(encoding="utf-8").splitlines():
            m = re.match(r"\s*from (tvadapt[\w.]*) import (.+)$", line)
            if m:
                for name in m.group(2).split("#")[0].replace("(", "").replace(")", "").split(","):
                    if name.strip():
                        yield path.name, m.group(1), name.split(" as ")[0].strip()


def test_the_docs_import_only_public_names():
    found = list(documented_imports())
    assert len(found) >= 10
    for where, module, name in found:
        assert not any(part.startswith("_") for part in module.split(".")), f"{where}: from {module} import: a private module"
        mod = importlib.import_module(module)
        listed = getattr(mod, "__all__", None)
        assert listed is not None and name in listed, f"{where}: from {module} import {name}: not in {module}.__all__"
