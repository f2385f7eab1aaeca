"""The package layering: no import cycles in ``elastic``, ``bezier``, ``sim``; no private imports.

The import graph is read from the source with :mod:`ast`, not from ``sys.modules``: every
``Import`` and ``ImportFrom`` node anywhere in a file counts (a function-level import, one under
``TYPE_CHECKING``, one in a ``try``), so a cycle hidden inside a function is still a cycle.

Resolution of one import to a module of the graph (the nodes are the modules found on disk):

- ``import a.b.c``: the longest prefix of ``a.b.c`` that is a module;
- ``from p import n``: ``p.n`` when that is a module, else ``p`` (``n`` is a name defined in
  ``p``); relative imports are resolved against the importing module's package first.

An edge from a package's ``__init__`` to one of its own descendants is dropped: an ``__init__``
re-exporting its children is the package's public face, not a cycle.
"""

from __future__ import annotations

import ast
from collections.abc import Iterable, Mapping
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("elastic", "bezier", "sim")


def module_files(root: Path, packages: Iterable[str]) -> dict[str, Path]:
    """Every module of ``packages`` under ``root``: dotted name -> file (a package: its
    ``__init__.py``)."""
    files: dict[str, Path] = {}
    for package in packages:
        for path in sorted((root / package).rglob("*.py")):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            files[".".join(parts)] = path
    return files


def _resolve(
    node: ast.Import | ast.ImportFrom, module: str, is_package: bool, known: set[str]
) -> list[str]:
    """The modules of ``known`` that one import statement of ``module`` names."""
    if isinstance(node, ast.Import):
        targets = []
        for alias in node.names:
            parts = alias.name.split(".")
            for size in range(len(parts), 0, -1):
                if ".".join(parts[:size]) in known:
                    targets.append(".".join(parts[:size]))
                    break
        return targets
    if node.level:
        package = module.split(".") if is_package else module.split(".")[:-1]
        base_parts = package[: len(package) - (node.level - 1)]
        base = ".".join([*base_parts, *([node.module] if node.module else [])])
    else:
        base = node.module or ""
    targets = []
    for alias in node.names:
        child = f"{base}.{alias.name}"
        if child in known:
            targets.append(child)
        elif base in known:
            targets.append(base)
    return targets


def import_graph(files: Mapping[str, Path]) -> dict[str, set[str]]:
    """The import graph among ``files``: module -> the modules it imports (anywhere in its file).

    Edges from a package ``__init__`` to its own descendants are dropped (re-exports).
    """
    known = set(files)
    graph: dict[str, set[str]] = {name: set() for name in files}
    for name, path in files.items():
        is_package = path.name == "__init__.py"
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if not isinstance(node, ast.Import | ast.ImportFrom):
                continue
            for target in _resolve(node, name, is_package, known):
                if target == name or (is_package and target.startswith(name + ".")):
                    continue
                graph[name].add(target)
    return graph


def cycles(graph: Mapping[str, set[str]]) -> list[list[str]]:
    """One shortest cycle per strongly connected component of more than one module.

    Tarjan's algorithm (iterative) finds the components; a breadth-first search inside each,
    from its alphabetically first module, gives a cycle ``[m0, m1, ..., m0]`` to name. Every
    module of a component lies on some cycle: :func:`components` lists them all.
    """
    return sorted(_shortest_cycle(graph, c) for c in components(graph))


def components(graph: Mapping[str, set[str]]) -> list[set[str]]:
    """The strongly connected components of ``graph`` with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[set[str]] = []
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = set()
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.add(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(component)
    return found


def _shortest_cycle(graph: Mapping[str, set[str]], component: set[str]) -> list[str]:
    """A shortest cycle ``[m0, ..., m0]`` through the first module of ``component`` (BFS)."""
    first = min(component)
    parent: dict[str, str] = {}
    frontier = [first]
    while frontier and first not in parent:
        following = []
        for node in frontier:
            for child in sorted(graph[node] & component):
                if child not in parent:
                    parent[child] = node
                    following.append(child)
        frontier = following
    path = [first]
    while len(path) == 1 or path[-1] != first:
        path.append(parent[path[-1]])
    return path[::-1]


def private_imports(graph: Mapping[str, set[str]], package: str, of: str) -> list[str]:
    """Edges ``module -> target`` from modules of ``package`` to a private module of ``of``.

    A module is private when a component of its dotted name after ``of`` starts with ``_``.
    """
    return sorted(
        f"{module} -> {target}"
        for module, targets in graph.items()
        if module == package or module.startswith(package + ".")
        for target in targets
        if target.startswith(of + ".")
        and any(part.startswith("_") for part in target.split(".")[1:])
    )


GRAPH = import_graph(module_files(ROOT, (*PACKAGES, "tests")))


@pytest.mark.parametrize("package", PACKAGES)
def test_no_import_cycle(package: str) -> None:
    """No cycle of imports through a module of ``package`` (function-level imports count)."""
    inside = [
        c for c in components(GRAPH) if any(m == package or m.startswith(package + ".") for m in c)
    ]
    named = [
        f"{' -> '.join(_shortest_cycle(GRAPH, c))} (component: {', '.join(sorted(c))})"
        for c in inside
    ]
    assert not inside, "import cycles:\n" + "\n".join(sorted(named))


@pytest.mark.parametrize("package", ["bezier", "sim", "tests"])
def test_no_private_elastic_import(package: str) -> None:
    """Nothing outside ``elastic`` imports one of its underscore modules (``elastic.compat``...)."""
    edges = private_imports(GRAPH, package, "elastic")
    assert not edges, "private modules of elastic imported:\n" + "\n".join(edges)


def test_graph_reads_function_level_and_relative_imports(tmp_path: Path) -> None:
    """Known answer on a toy package: a function-level import and a relative import make a cycle,
    an ``__init__`` re-exporting its child does not, ``from p import name`` falls back to ``p``."""
    package = tmp_path / "toy"
    package.mkdir()
    (package / "__init__.py").write_text("from toy.a import f\n")
    (package / "a.py").write_text("from . import b\n\ndef f():\n    return b\n")
    (package / "b.py").write_text("def g():\n    from toy.a import f\n    return f\n")
    (package / "c.py").write_text("from toy import f\nimport toy.b\n")
    graph = import_graph(module_files(tmp_path, ["toy"]))
    assert graph == {
        "toy": set(),
        "toy.a": {"toy.b"},
        "toy.b": {"toy.a"},
        "toy.c": {"toy", "toy.b"},
    }
    assert cycles(graph) == [["toy.a", "toy.b", "toy.a"]]
    assert components(graph) == [{"toy.a", "toy.b"}]
    ring = {"x": {"y"}, "y": {"z", "w"}, "z": {"x"}, "w": set()}  # x -> y -> z -> x, w outside
    assert components(ring) == [{"x", "y", "z"}]
    assert cycles(ring) == [["x", "y", "z", "x"]]
    assert private_imports({"x": {"toy._k", "toy.a"}}, "x", "toy") == ["x -> toy._k"]
