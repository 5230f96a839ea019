"""Sphinx configuration of tvadapt's documentation: the guides (docs/*.md, MyST) and the API reference (docs/api/, autodoc).

Built by ``make docs`` into build/docs, and by tests/test_docs_build.py (so by ``make test``), strict: every warning
is an error, and ``nitpicky`` makes every reference that does not resolve a warning. The test also checks that every
public name (the ``__all__`` of tvadapt and of its public packages) has a docstring and an entry in the reference.

Why Sphinx (with autodoc, MyST for the Markdown guides): autodoc documents the objects as Python imports them (the
re-exports of ``tvadapt.__all__`` under their public names, the signatures as ``inspect`` sees them), the docstrings
are already reST (````code````, ``:func:``, ``:mod:``), and ``-W`` with ``nitpicky`` makes a broken reference fail;
it is what the field's Python libraries publish with (python-control, SciPy, MuJoCo's Python docs).
"""

import tvadapt

project = "tvadapt"
author = "the tvadapt authors"
copyright = "the tvadapt authors (MIT licence)"
release = version = tvadapt.__version__

extensions = [
    "sphinx.ext.autodoc",   # the reference from the docstrings of the objects as Python imports them
    "myst_parser",          # the guides stay Markdown (GitHub renders the same files)
]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}  # the API pages are reST: autodoc writes reST
root_doc = "index"

myst_heading_anchors = 4  # `[text](models.md#your-robot-from-a-urdf)` resolves to the heading, as on GitHub

autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_preserve_defaults = True  # `budget=DEFAULT_BUDGET`, not its value

# strict: a reference that does not resolve is a warning (and make docs turns warnings into errors); the names of
# other projects are not resolved (that needs intersphinx, which fetches their inventories: the build stays offline)
nitpicky = True
# two broken references in the docstrings of packages another change is editing (tvadapt.controllers: ``.design.Design``
# for ``.Design``; tvadapt.export: ``.iosys`` for ``tvadapt.simulation._iosys``): to be fixed there, then removed here
nitpick_ignore: list = []
nitpick_ignore_regex = [
    ("py:.*", r"(.*\.)?_[A-Za-z].*"),  # a private module or class (see _resolve: named as text, not linked, by design)
    ("py:.*", r"(numpy|np|xarray|xr|pandas|pd|matplotlib|scipy|sympy|pinocchio|mujoco|control|numba|distributed|h5py)(\..*)?"),
    ("py:.*", r"(pathlib|os|io|typing|collections|collections\.abc|types|dataclasses|enum|datetime|concurrent\.futures)\..*"),
    ("py:.*", r"(Path|TextIO|Callable|Iterable|Iterator|Sequence|Mapping|Any|NDArray|ArrayLike|Self|Figure)"),
]

html_theme = "alabaster"
html_title = f"tvadapt {release}"
html_static_path: list[str] = []
html_theme_options = {"description": "Adaptive control of mechanical systems with time-varying parameters and disturbances",
                      "page_width": "1180px", "sidebar_width": "260px"}


# --- references to a re-exported object -------------------------------------------------------------------------------
# Annotations and docstrings name objects where they are defined (``tvadapt.scenarios._scenario.Scenario``, or
# ``:func:`design``` in its own package's docstring), but each is documented once, under its public name
# (``tvadapt.Scenario``). A reference that does not resolve as written is resolved to the documented name of the same
# object; one that names no documented object stays a warning (or, for a private name, text: nitpick_ignore_regex).
import importlib  # noqa: E402
import re  # noqa: E402
import sys  # noqa: E402


def _lookup(path: str):
    """The object a dotted path names, importing its module, or None."""
    parts = path.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        try:
            for name in parts[i:]:
                obj = getattr(obj, name)
        except AttributeError:
            return None
        return obj
    return None


def _documented(env) -> dict[int, str]:
    """id(object) -> its documented name, over every object of the py domain (built once per build)."""
    cache = getattr(env, "_tvadapt_documented", None)
    if cache is None:
        cache = {}
        for name, entry in env.get_domain("py").objects.items():
            if entry.objtype == "module" or entry.aliased:
                continue
            obj = _lookup(name)
            if obj is not None and not isinstance(obj, (int, float, str, bool, tuple)):
                cache.setdefault(id(obj), name)
        env._tvadapt_documented = cache
    return cache


def _resolve(app, env, node, contnode):
    if node.get("refdomain") != "py":
        return None
    target = node["reftarget"].lstrip("~.")
    here = node.get("py:module")
    # as written, in the module of the docstring, and among the argument types of tvadapt._types (the aliases that
    # annotations name, documented on the top-level page)
    for path in ([f"{here}.{target}"] if here else []) + [target, f"tvadapt._types.{target}"] + _defining(target):
        obj = _lookup(path)
        name = _documented(env).get(id(obj)) if obj is not None else None
        if name is not None:
            found = env.get_domain("py").resolve_any_xref(env, node["refdoc"], app.builder, name, node, contnode)
            return found[0][1] if found else None
        if obj is not None and _private(getattr(obj, "__module__", None) or ""):
            return contnode  # tvadapt's own private class (``Page`` in a return type): text, by design
    return None


def _defining(name: str) -> list[str]:
    """Where tvadapt's modules define a bare ``name`` (a dataclass's field types name their classes bare)."""
    if "." in name:
        return []
    return [f"{m}.{name}" for m, mod in list(sys.modules.items())
            if m.startswith("tvadapt.") and getattr(getattr(mod, name, None), "__module__", None) == m]


def _quoted_annotations(app, what, name, obj, options, signature, return_annotation):
    """A dataclass's generated ``__init__`` has its annotations as strings (``name: 'str'``): shown unquoted; a field's
    ``default_factory`` (``= <factory>``, which no signature parser reads) as ``= ...``."""
    if signature:
        signature = re.sub(r": '([^']*)'", r": \1", signature).replace("=<factory>", "=...").replace("= <factory>", "= ...")
    return signature, return_annotation


def _private(module: str) -> bool:
    return module.startswith("tvadapt.") and any(p.startswith("_") for p in module.split("."))


def _readme_links(app, docname, source):
    """The guides link to the README as GitHub shows it (``../README.md``); here the README is the index page."""
    source[0] = source[0].replace("](../README.md)", "](index.md)")


def setup(app):
    app.connect("missing-reference", _resolve)
    app.connect("autodoc-process-signature", _quoted_annotations)
    app.connect("source-read", _readme_links)
