"""The import structure of the package: no import circles and no import up the floors.

Every module of ``src/dfl`` is parsed with :mod:`ast` (nothing is imported); its imports of
``dfl`` modules, at module level or inside functions alike (a lazy import is still an
import), make the graph. Imports under ``if TYPE_CHECKING:`` are left out: they never run
and only name types for annotations.
"""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "dfl"

#: The floors, read from the code (a package imports only from its own floor or below). The
#: model layer and the design layer do not import each other; the control laws use both
#: (the discretized PD, the gains); the simulation uses the control laws; the study builds
#: models, designs and trajectories and runs simulations; reproduce/report takes a study;
#: the sweep and the comparison run studies and write reports; the command line sits on top.
FLOORS = {
    "dfl": 0, "dfl._lazy": 0, "dfl._validation": 0, "dfl._numba_cache": 0, "dfl._io": 0,
    "dfl.models": 1, "dfl.design": 1,
    "dfl.control": 2,
    "dfl.simulate": 3,
    "dfl.study": 4, "dfl.urdf_study": 4,
    "dfl.report": 5,
    "dfl.sweep": 6, "dfl.compare": 6,
    "dfl.cli": 7, "dfl.__main__": 7,
}

#: Known exceptions, left for a later change (not this one's files): the report page renders a
#: sweep's summary with the sweep's own sentences (report.html -> sweep.report, which writes its
#: page with report.html), and the report modules call each other inside functions; the ODE
#: right-hand side and the sampled loop of dfl.simulate share helpers both ways.
KNOWN_UP_IMPORTS = {("dfl.report.html", "dfl.sweep.report")}
KNOWN_CYCLES = [
    {"dfl.simulate.backend_compiled", "dfl.simulate.engine", "dfl.simulate.sampled"},
    {"dfl.report.captions", "dfl.report.html", "dfl.report.html_figures", "dfl.report.html_metadata",
     "dfl.report.inductance", "dfl.report.reproduce", "dfl.sweep.report"},
]


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in sorted(SRC.rglob("*.py"))}


def _is_type_checking(node: ast.If) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
        isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING")


def _imports(name: str, path: Path) -> set[str]:
    """The dfl modules ``name`` imports (``from .x import y`` counts as ``.x.y`` when that is a module)."""
    tree = ast.parse(path.read_text())
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    skipped = {id(x) for node in ast.walk(tree) if isinstance(node, ast.If) and _is_type_checking(node)
               for sub in node.body for x in ast.walk(sub)}
    out = set()
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.split(".")[0] == "dfl")
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            if module.split(".")[0] == "dfl":
                out.update(f"{module}.{a.name}" if f"{module}.{a.name}" in MODULES else module for a in node.names)
    return {m for m in out if m != name and m in MODULES}


GRAPH = {name: _imports(name, path) for name, path in MODULES.items()}


def _floor(module: str) -> int:
    key = max((k for k in FLOORS if module == k or module.startswith(k + ".")), key=len)
    return FLOORS[key]


def _cycles(graph: dict[str, set[str]]) -> list[set[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[set[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(comp)

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_graph_is_read():
    # the parser sees the imports it must: a module-level one, one inside a function, a relative one
    assert "dfl.study.schema" in GRAPH["dfl.study.build"]
    assert "dfl.study.load" in GRAPH["dfl.sweep.spec"]
    assert {"dfl.study", "dfl.report.reproduce"} <= GRAPH["dfl.cli.paper"]   # inside functions, relative
    assert "dfl.models.arm" not in GRAPH["dfl.study.build"]   # only under TYPE_CHECKING there
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [{"a", "b", "c"}]


def test_every_module_has_a_floor():
    for name in MODULES:
        _floor(name)


def test_no_import_up_the_floors():
    up = {(a, b) for a, deps in GRAPH.items() for b in deps if _floor(b) > _floor(a)}
    assert up <= KNOWN_UP_IMPORTS, sorted(up - KNOWN_UP_IMPORTS)


def test_the_model_layer_does_not_import_the_study():
    assert not {m for name, deps in GRAPH.items() if name.startswith("dfl.models") for m in deps
                if m.startswith("dfl.study")}


def test_no_import_circles_but_the_known_ones():
    cycles = _cycles(GRAPH)
    assert [c for c in cycles if c not in KNOWN_CYCLES] == []
    assert all(any(k <= c for c in cycles) for k in KNOWN_CYCLES), "a known circle is gone: remove it from the list"
