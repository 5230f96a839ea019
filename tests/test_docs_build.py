"""The documentation builds strict, and every public name has a docstring and an entry in the API reference.

The build is the one of ``make docs`` (Sphinx, docs/conf.py: the guides of docs/*.md and the API reference of
docs/api/ from the docstrings), with every warning an error (``-W``: a reference that resolves to nothing, a
docstring that is not valid reST), into a temporary folder; about 7 s. The public names are found here, not in
docs/conf.py: the ``__all__`` of tvadapt and of each of its packages whose path has no ``_`` part, and the
methods and properties that their classes define. Each must appear in the built inventory (``objects.inv``)
under a name that imports as the same object; autodoc leaves out a member without a docstring, so a name
without one is missing there too.
"""

from __future__ import annotations

import importlib
import inspect
import os
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

import tvadapt

ROOT = Path(__file__).resolve().parents[1]

# public names without a docstring, in packages that another change is editing now: documented there, then taken off
# this list (the test fails when one of them is documented, so the list only shrinks)
PENDING: set[str] = set()  # public names known to lack a docstring (none: the list may only shrink)


def _sphinx():
    try:
        import myst_parser  # noqa: F401
        import sphinx  # noqa: F401
    except ImportError as exc:
        reason = f"the documentation needs the 'docs' extra ({exc.name} is not installed: pip install -e '.[docs]')"
        if os.environ.get("CI"):
            pytest.fail(f"CI is set and the documentation cannot be built: {reason}")
        pytest.skip(reason)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    _sphinx()
    out = tmp_path_factory.mktemp("docs")
    run = subprocess.run([sys.executable, "-m", "sphinx", "-E", "-W", "--keep-going", "-q", "-b", "html",
                          "-d", str(out / "doctrees"), str(ROOT / "docs"), str(out / "html")],
                         capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert run.returncode == 0, f"make docs fails (exit {run.returncode}):\n{run.stderr[-6000:]}"
    assert run.stderr.strip() == "", run.stderr[-6000:]
    return out / "html"


def inventory(html: Path) -> set[str]:
    """Every object name of the py domain in the build's objects.inv."""
    from sphinx.util.inventory import InventoryFile
    with open(html / "objects.inv", "rb") as f:
        inv = InventoryFile.load(f, "", lambda base, uri: uri)
    return {name for kind, entries in inv.items() if kind.startswith("py:") for name in entries}


def _lookup(path: str):
    parts = path.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        try:
            for p in parts[i:]:
                obj = getattr(obj, p)
        except AttributeError:
            return None
        return obj
    return None


def public_packages() -> list[str]:
    """tvadapt and every package under it whose dotted path has no part starting with ``_``."""
    found = [m.name for m in pkgutil.walk_packages(tvadapt.__path__, "tvadapt.")
             if m.ispkg and not any(p.startswith("_") for p in m.name.split("."))]
    return ["tvadapt", *sorted(found)]


def undocumented(names: set[str]) -> set[str]:
    """The public names with no entry in ``names`` (an inventory): per package, its ``__all__``; per class, the
    methods and properties it defines (plain data attributes, dataclass fields among them, are described in the
    class's docstring and are not counted)."""
    public_first = sorted(names, key=lambda n: (any(p.startswith("_") for p in n.split(".")), n))
    where: dict[int, str] = {}  # id(object) -> the name it is documented under (a public one where there are two)
    for n in public_first:
        obj = _lookup(n)
        if obj is not None:
            where.setdefault(id(obj), n)
    missing = set()
    for pkg in public_packages():
        module = importlib.import_module(pkg)
        for attr in getattr(module, "__all__", ()):
            if attr.startswith("__"):  # __version__
                continue
            obj = getattr(module, attr)
            name = f"{pkg}.{attr}"
            documented = name if name in names else where.get(id(obj))
            if documented is None:
                missing.add(name)
                continue
            if inspect.isclass(obj) and obj.__module__.startswith("tvadapt"):
                for member, value in vars(obj).items():
                    if member.startswith("_"):
                        continue
                    if isinstance(value, (staticmethod, classmethod)):
                        value = value.__func__
                    if (inspect.isfunction(value) or isinstance(value, property)) and f"{documented}.{member}" not in names:
                        missing.add(f"{documented}.{member}")
    return missing


def test_docs_build_strict_with_every_public_name(built):
    missing = undocumented(inventory(built))
    assert missing - PENDING == set(), f"public names without a docstring or a page in docs/api/: {sorted(missing - PENDING)}"
    assert PENDING - missing == set(), f"documented now: take them off PENDING: {sorted(PENDING - missing)}"
    # the front page is the README, its figure included; the guides and the reference are pages of their own
    index = (built / "index.html").read_text(encoding="utf-8")
    assert "readme_comparison.png" in index and (built / "_images" / "readme_comparison.png").is_file()
    for page in ("usage.html", "models.html", "measurements.html", "api/index.html", "api/tvadapt.html", "api/models.html"):
        assert (built / page).is_file(), page
    api = (built / "api" / "tvadapt.html").read_text(encoding="utf-8")
    assert 'id="tvadapt.simulate"' in api and 'id="tvadapt.Result.metrics"' in api


def test_the_check_finds_an_undocumented_name(built, monkeypatch):
    """The check above can fail: a name taken out of the inventory, or a method added without a docstring, is reported."""
    names = inventory(built)
    assert "tvadapt.simulate" in undocumented(names - {"tvadapt.simulate"})
    assert "tvadapt.models.get_model" in undocumented(names - {"tvadapt.models.get_model"})

    def recalibrate(self):  # no docstring: autodoc would leave it out of the reference
        return self

    monkeypatch.setattr(tvadapt.Controller, "recalibrate", recalibrate, raising=False)
    assert undocumented(names) - PENDING == {"tvadapt.Controller.recalibrate"}
