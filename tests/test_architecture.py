"""The one-way rule of docs/architecture.md: every import of a tvadapt module by another (at module level or inside a
function) goes down the layers, and no chain of imports comes back to where it started.

The imports are read from the sources with :mod:`ast` (nothing is imported), so an import hidden in a function counts
as much as one at the top of a file. ``test_the_checks_fail_on_a_cycle_and_an_upward_import`` runs the same checks on
a small package written for the purpose with one cycle and one upward import, and sees both reported.
"""

from __future__ import annotations

import ast
from pathlib import Path

import tvadapt

SRC = Path(tvadapt.__file__).parent

# the layers, lowest first: a module belongs to the layer of its longest matching prefix (docs/architecture.md)
LAYERS = [
    ("base", ("tvadapt._errors", "tvadapt._paths", "tvadapt._cache", "tvadapt._files", "tvadapt._resources", "tvadapt._version", "tvadapt.assets",
              "tvadapt._palette")),
    ("equations", ("tvadapt.equations",)),
    ("models", ("tvadapt.models",)),
    ("engine", ("tvadapt.engine",)),
    ("scenarios", ("tvadapt.scenarios", "tvadapt._types")),  # _types: the API's argument types (a ScenarioLike names Scenario)
    ("controllers", ("tvadapt.controllers",)),
    ("export", ("tvadapt.export",)),  # a designed controller as C: its design, its model, the law in C
    ("figures", ("tvadapt.output",)),
    ("simulation", ("tvadapt.simulation",)),
    ("experiments", ("tvadapt.experiments",)),
    ("report", ("tvadapt.output.report",)),
    ("reproduce", ("tvadapt.experiments._reproduce",)),  # every run, the claims, the figures and the page of its folder
    ("interface", ("tvadapt", "tvadapt._cli")),
]
# the figures draw arrays they are given: they import base only, so that every layer above may call them and no
# numerical layer does (the one-way rule: numerics never import a result, a figure, the CLI or the report)
ONLY = {"figures": {"base", "figures"}}
# the imports that go up, each with its reason; an entry that no longer occurs fails the test too (the list only shrinks)
ALLOWED_UP = {
    # a scenario is valid only if each controller it names can be designed on its plant: validation asks the controllers
    ("tvadapt.scenarios._validate", "tvadapt.controllers._registry"),
    ("tvadapt.scenarios._validate", "tvadapt.controllers._build"),
    ("tvadapt.scenarios._validate", "tvadapt.controllers._lyapunov"),
    # a robot from its URDF is data (ctx) for one set of generic functions: called from Python, its M, C, g and Y run
    # those functions as the engine compiles them once for every robot (in a function, on the model's first call)
    ("tvadapt.models._urdf_chain", "tvadapt.engine._context"),
}
# module-level cycles left inside one package, each with its reason (the same rule: the list only shrinks)
ALLOWED_CYCLE_EDGES = {
    # model_functions is the one way to a model's functions: a model that is data (a URDF robot's ctx) goes, in a
    # function, to the generic functions of engine.context, which are compiled with engine.models' own machinery
    ("tvadapt.engine._models", "tvadapt.engine._context"),
}


def modules(root: Path, top: str = "tvadapt") -> dict[str, tuple[Path, bool]]:
    out = {}
    for p in root.rglob("*.py"):
        parts = [top, *p.relative_to(root).with_suffix("").parts]
        ispkg = parts[-1] == "__init__"
        out[".".join(parts[:-1] if ispkg else parts)] = (p, ispkg)
    return out


def imports(root: Path, top: str = "tvadapt") -> dict[str, set[str]]:
    """Each module's tvadapt imports (module-level and in functions), each resolved to the module it names."""
    mods = modules(root, top)

    def resolve(name: str) -> str:
        while name and name not in mods:
            name = name.rpartition(".")[0]
        return name

    graph: dict[str, set[str]] = {}
    for m, (p, ispkg) in mods.items():
        pkg = m if ispkg else m.rpartition(".")[0]
        out = set()
        for node in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = pkg.split(".")
                    base = base[: len(base) - (node.level - 1)]
                    full = ".".join(base) + ("." + node.module if node.module else "")
                else:
                    full = node.module or ""
                targets = [full + "." + a.name if full + "." + a.name in mods else full for a in node.names]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                continue
            out |= {resolve(t) for t in targets if t == top or t.startswith(top + ".")} - {m, ""}
        graph[m] = out
    return graph


def layer(module: str, layers=LAYERS) -> int:
    best, rank = -1, None
    for i, (_, prefixes) in enumerate(layers):
        for pre in prefixes:
            if (module == pre or module.startswith(pre + ".")) and len(pre) > best:
                best, rank = len(pre), i
    assert rank is not None, f"{module}: in no layer of docs/architecture.md (add it to LAYERS)"
    return rank


def upward(graph, layers=LAYERS, only=ONLY) -> set[tuple[str, str]]:
    """The imports that go to a higher layer, or out of a layer's ``only`` set."""
    names = [n for n, _ in layers]
    bad = set()
    for a, targets in graph.items():
        for b in targets:
            la, lb = layer(a, layers), layer(b, layers)
            if lb > la or (names[la] in only and names[lb] not in only[names[la]]):
                bad.add((a, b))
    return bad


def cycles(graph) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def without(graph, edges):
    return {a: {b for b in bs if (a, b) not in edges} for a, bs in graph.items()}


def test_no_import_goes_up_the_layers():
    found = upward(imports(SRC))
    assert found - ALLOWED_UP == set(), "imports that go up the layers (docs/architecture.md): " + ", ".join(
        f"{a} -> {b}" for a, b in sorted(found - ALLOWED_UP))
    assert ALLOWED_UP - found == set(), f"no longer needed, remove from ALLOWED_UP: {sorted(ALLOWED_UP - found)}"


def test_no_import_cycle():
    graph = imports(SRC)
    found = cycles(without(graph, ALLOWED_UP | ALLOWED_CYCLE_EDGES))
    assert found == [], f"import cycles: {found}"
    stale = {(a, b) for a, b in ALLOWED_CYCLE_EDGES if b not in graph.get(a, ())}
    assert not stale, f"no longer needed, remove from ALLOWED_CYCLE_EDGES: {sorted(stale)}"


def test_every_module_is_in_a_layer():
    for m in modules(SRC):
        layer(m)


def test_the_checks_fail_on_a_cycle_and_an_upward_import(tmp_path):
    """A package ``toy`` with layers low < high: ``low.a`` imports ``high.b`` in a function (upward), ``high.b``
    and ``high.c`` import each other (a cycle); ``high.c -> low.d`` is downward and neither."""
    (tmp_path / "low").mkdir()
    (tmp_path / "high").mkdir()
    (tmp_path / "__init__.py").write_text("")
    (tmp_path / "low" / "__init__.py").write_text("")
    (tmp_path / "high" / "__init__.py").write_text("")
    (tmp_path / "low" / "a.py").write_text("def f():\n    from ..high import b\n    return b\n")
    (tmp_path / "high" / "b.py").write_text("from . import c\n")
    (tmp_path / "low" / "d.py").write_text("x = 1\n")
    (tmp_path / "high" / "c.py").write_text("from .b import x\nfrom ..low.d import x as y\n")
    graph = imports(tmp_path, "toy")
    toy = [("low", ("toy.low",)), ("high", ("toy", "toy.high"))]
    assert upward(graph, toy, {}) == {("toy.low.a", "toy.high.b")}
    assert cycles(graph) == [["toy.high.b", "toy.high.c"]]
    assert ("toy.high.c", "toy.low.d") in {(a, b) for a, bs in graph.items() for b in bs}
