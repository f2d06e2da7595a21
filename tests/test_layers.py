"""The import structure of the package: no import circles and no import up the floors.

Every module of ``src/dfl`` is parsed with :mod:`ast` (nothing is imported); its imports of
``dfl`` modules, at module level or inside functions alike (a lazy import is still an
import), make the graph, and so does ``importlib.import_module("...")`` with a literal
module name (``dfl.simulate.engine`` loads its backends so). Imports under ``if
TYPE_CHECKING:`` are left out: they never run and only name types for annotations.
"""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "dfl"

#: The floors, read from the code (a package imports only from its own floor or below). The
#: model layer and the design layer do not import each other; the control laws use both
#: (the discretized PD, the gains); the simulation uses the control laws; the study builds
#: models, designs and trajectories and runs simulations; the sweep's engine (its key paths,
#: plan and grid points run as study runs: no dask, no pandas) runs studies; reproduce/report
#: takes a study and runs its perturbation table on the engine; the sweep's runner and report
#: and the comparison run studies and write reports; the command line sits on top.
FLOORS = {
    "dfl": 0, "dfl._lazy": 0, "dfl._validation": 0, "dfl._numba_cache": 0, "dfl._io": 0,
    "dfl.models": 1, "dfl.design": 1,
    "dfl.control": 2,
    "dfl.simulate": 3,
    "dfl.study": 4, "dfl.urdf_study": 4,
    "dfl.sweep.spec": 5, "dfl.sweep.plan": 5, "dfl.sweep.points": 5,
    "dfl.report": 6,
    "dfl.sweep": 7, "dfl.compare": 7,
    "dfl.cli": 8, "dfl.__main__": 8,
}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in sorted(SRC.rglob("*.py"))}


def _is_type_checking(node: ast.If) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
        isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING")


#: The one module whose ``import_module`` takes its name from a variable: the lazy package
#: attributes (``dfl._lazy``), whose tables name submodules of the package that holds them.
DYNAMIC_IMPORTERS = {"dfl._lazy"}


def _package(name: str, path: Path) -> str:
    return name if path.name == "__init__.py" else name.rsplit(".", 1)[0]


def _resolve(package: str, module: str, level: int) -> str:
    """The absolute name of ``from <level dots><module> import ...`` in ``package``."""
    if not level:
        return module
    base = package.split(".")[:len(package.split(".")) - level + 1]
    return ".".join(base + ([module] if module else []))


def _import_module_calls(tree: ast.AST) -> list[ast.Call]:
    """The calls ``importlib.import_module(...)`` and ``import_module(...)`` in ``tree``."""
    return [node for node in ast.walk(tree) if isinstance(node, ast.Call) and (
        (isinstance(node.func, ast.Attribute) and node.func.attr == "import_module")
        or (isinstance(node.func, ast.Name) and node.func.id == "import_module"))]


def _literal_import(call: ast.Call, package: str) -> str | None:
    """The module a call ``import_module("name")`` / ``import_module(".name", __package__)`` loads,
    None unless the name is a literal string (a relative one resolves against ``package``)."""
    if not call.args or not (isinstance(call.args[0], ast.Constant) and isinstance(call.args[0].value, str)):
        return None
    target = call.args[0].value
    level = len(target) - len(target.lstrip("."))
    return _resolve(package, target[level:], level)


def _imports(name: str, path: Path) -> set[str]:
    """The dfl modules ``name`` imports (``from .x import y`` counts as ``.x.y`` when that is a module)."""
    tree = ast.parse(path.read_text())
    package = _package(name, path)
    skipped = {id(x) for node in ast.walk(tree) if isinstance(node, ast.If) and _is_type_checking(node)
               for sub in node.body for x in ast.walk(sub)}
    out = set()
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.split(".")[0] == "dfl")
        elif isinstance(node, ast.ImportFrom):
            module = _resolve(package, node.module or "", node.level)
            if module.split(".")[0] == "dfl":
                out.update(f"{module}.{a.name}" if f"{module}.{a.name}" in MODULES else module for a in node.names)
    for call in _import_module_calls(tree):
        if id(call) not in skipped and (module := _literal_import(call, package)) is not None:
            out.add(module)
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
    # the backends, loaded by importlib.import_module(".backend_<name>", __package__)
    assert {"dfl.simulate.backend_compiled", "dfl.simulate.backend_reference"} <= GRAPH["dfl.simulate.engine"]
    calls = _import_module_calls(ast.parse(
        "import importlib\nfrom importlib import import_module\n"
        "importlib.import_module('.b', __package__); import_module('dfl.c.d'); importlib.import_module(name)"))
    assert [_literal_import(c, "dfl.a") for c in calls] == ["dfl.a.b", "dfl.c.d", None]
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [{"a", "b", "c"}]


def test_every_dynamic_import_names_its_module():
    # an import_module whose name the graph cannot read would hide an edge
    hidden = {name for name, path in MODULES.items() if name not in DYNAMIC_IMPORTERS
              for call in _import_module_calls(ast.parse(path.read_text()))
              if _literal_import(call, _package(name, path)) is None}
    assert hidden == set()


def test_every_module_has_a_floor():
    for name in MODULES:
        _floor(name)


def test_no_import_up_the_floors():
    up = {(a, b) for a, deps in GRAPH.items() for b in deps if _floor(b) > _floor(a)}
    assert up == set(), sorted(up)


def test_the_model_layer_does_not_import_the_study():
    assert not {m for name, deps in GRAPH.items() if name.startswith("dfl.models") for m in deps
                if m.startswith("dfl.study")}


def test_no_import_circles():
    assert _cycles(GRAPH) == []


def test_the_moved_names_are_importable_where_they_were():
    # helpers moved down a floor to break the circles; the old modules re-export the same objects
    from dfl.report import reproduce, scenario, sweep_text
    from dfl.simulate import engine, runs
    from dfl.sweep import report

    assert reproduce.FIGURE_FILES is scenario.FIGURE_FILES and reproduce.hold_pose is scenario.hold_pose
    for name in ("FIGURE_CAPTIONS", "VERDICT_NOTE", "label", "grid_rows", "spec_findings", "cross_check_sentences"):
        assert getattr(report, name) is getattr(sweep_text, name), name
    for name in ("DEFAULT_RTOL", "DEFAULT_ATOL", "DEFAULT_Q_BOUND", "DEFAULT_QD_BOUND"):
        assert getattr(engine, name) is getattr(runs, name), name
    assert engine._check_plant is runs.check_plant
