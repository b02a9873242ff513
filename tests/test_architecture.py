"""The shape of the code: envpaint's imports form no circle, and no file is over 600 lines.

The graph has one node per module of envpaint/ and an edge for every import of another
envpaint module anywhere in its file: at the top, under ``if TYPE_CHECKING``, or inside a
function (a deferred import is still a dependency, and the circles this guards against
were made of them). ``from package import name`` depends on ``package.name`` when that is
a module, else on the package.
"""

from __future__ import annotations

import ast
import graphlib
from collections.abc import Iterator
from pathlib import Path

import pytest

ENGINE = Path(__file__).resolve().parents[1] / "envpaint"
MAX_LINES = 600
Graph = dict[str, set[str]]


def module_name(path: Path, root: Path) -> str:
    parts = path.relative_to(root.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported(tree: ast.AST, module: str, is_package: bool, modules: set[str]) -> Iterator[str]:
    """The envpaint modules a module's code imports (absolute and relative imports)."""
    package = module.split(".") if is_package else module.split(".")[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package[: len(package) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            names = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in modules else base
                     for alias in node.names]
        else:
            continue
        for name in names:
            while name and name not in modules:  # import envpaint.a.b.C -> envpaint.a.b
                name = name.rpartition(".")[0]
            if name and name != module:
                yield name


def import_graph(root: Path = ENGINE) -> Graph:
    files = {module_name(p, root): p for p in root.rglob("*.py")}
    graph: Graph = {}
    for module, path in files.items():
        tree = ast.parse(path.read_text("utf-8"), str(path))
        graph[module] = set(imported(tree, module, path.name == "__init__.py", set(files)))
    return graph


def first_cycle(graph: Graph) -> list[str] | None:
    try:
        graphlib.TopologicalSorter(graph).prepare()
    except graphlib.CycleError as exc:
        return list(exc.args[1])
    return None


def layer(module: str) -> str:
    """envpaint.project.model -> envpaint.project; a top-level module is its own layer."""
    return ".".join(module.split(".")[:2])


def reachable(graph: Graph, start: str) -> set[str]:
    seen, stack = set(), [start]
    while stack:
        for nxt in graph.get(stack.pop(), ()):
            if nxt not in seen:
                seen.add(nxt)
                stack.append(nxt)
    return seen


def test_no_import_circles() -> None:
    graph = import_graph()
    assert sum(map(len, graph.values())) > 100  # the walk found the imports
    cycle = first_cycle(graph)
    assert cycle is None, "import circle: " + " -> ".join(reversed(cycle or []))


def test_the_graph_sees_deferred_type_checking_and_relative_imports(tmp_path: Path) -> None:
    """The circles of issue 18 were made of deferred and TYPE_CHECKING imports: the graph
    must see them (and relative ones), else the test above cannot fail."""
    pkg = tmp_path / "envpaint"
    for sub in ("io", "composite"):
        (pkg / sub).mkdir(parents=True)
        (pkg / sub / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "io" / "project.py").write_text("from envpaint.composite.spec import Spec\n")
    (pkg / "composite" / "spec.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
        "    from envpaint.io.project import Project\n")
    (pkg / "io" / "history.py").write_text("def f():\n    from . import project\n")
    graph = import_graph(pkg)
    assert graph["envpaint.io.history"] == {"envpaint.io.project"}
    assert set(first_cycle(graph) or ()) == {"envpaint.io.project", "envpaint.composite.spec"}
    graph["envpaint.composite.spec"].clear()
    assert first_cycle(graph) is None


def test_the_project_format_imports_no_feature() -> None:
    """The file-format layers sit below the features: envpaint.io needs nothing above it,
    envpaint.project only envpaint.io and envpaint.lights (the placed lights' value objects,
    which check a project's lighting.lights; themselves on envpaint.io alone), and the
    plain modules errors, filetypes."""
    graph = import_graph()
    plain = {"envpaint.errors", "envpaint.filetypes"}
    for module in graph:
        below = {layer(m) for m in reachable(graph, module)} - {layer(module)}
        if layer(module) == "envpaint.io":
            assert below <= plain, (module, below)
        if layer(module) == "envpaint.lights":
            assert below <= {"envpaint.io", *plain}, (module, below)
        if layer(module) == "envpaint.project":
            assert below <= {"envpaint.io", "envpaint.lights", *plain}, (module, below)


@pytest.mark.parametrize("path", sorted(ENGINE.rglob("*.py")),
                         ids=lambda p: str(p.relative_to(ENGINE.parent)))
def test_no_file_is_over_600_lines(path: Path) -> None:
    lines = len(path.read_text("utf-8").splitlines())
    assert lines <= MAX_LINES, f"{path.relative_to(ENGINE.parent)}: {lines} lines"
