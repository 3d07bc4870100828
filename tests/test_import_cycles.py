"""The packages' modules import each other without a cycle, and ``import sb3_a2d`` leaves the experiment runner out.

The import graph is read from the source (:mod:`ast`): every ``import`` and ``from ... import`` of a module, at its
top or inside a function (an import on first use is an edge too: it runs the other module's code all the same), is
an edge to the module it names; ``from package import name`` is an edge to ``package.name`` where that is a module,
else to ``package``. Imports under ``if TYPE_CHECKING:`` never run and are left out.
"""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
#: Import name -> source folder of the packages checked
PACKAGES = {"sb3_a2d": REPO / "sb3_a2d", "a2d_envs": REPO / "envs", "a2d_experiments": REPO / "a2d_experiments"}


def package_modules(packages: dict[str, Path]) -> dict[str, Path]:
    """Every module of ``packages``, by its dotted name (a package by its ``__init__.py``)."""
    modules = {}
    for name, folder in packages.items():
        for path in sorted(folder.rglob("*.py")):
            parts = list(path.relative_to(folder).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            modules[".".join([name, *parts])] = path
    return modules


def _type_checking(node: ast.AST) -> bool:
    test = getattr(node, "test", None)
    return isinstance(node, ast.If) and (
        (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING")
        or (isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")
    )


def imported(name: str, path: Path, known: set[str]) -> set[str]:
    """The modules of ``known`` that the module ``name`` (its source at ``path``) imports, anywhere in it."""
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if _type_checking(child):
                for alternative in child.orelse:  # type: ignore[attr-defined]
                    visit_node(alternative)
            else:
                visit_node(child)

    def visit_node(node: ast.AST) -> None:
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                source = ".".join([*base, *([node.module] if node.module else [])])
            else:
                source = node.module or ""
            for alias in node.names:
                submodule = f"{source}.{alias.name}"
                found.add(submodule if submodule in known else source)
        visit(node)

    visit(ast.parse(path.read_text(), str(path)))
    return (found & known) - {name}


def import_graph(packages: dict[str, Path]) -> dict[str, set[str]]:
    modules = package_modules(packages)
    return {name: imported(name, path, set(modules)) for name, path in modules.items()}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm, without recursion), each as a
    path around one of its cycles."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, edges = work[-1]
            for target in edges:
                if target not in index:
                    index[target] = low[target] = len(index)
                    stack.append(target)
                    on_stack.add(target)
                    work.append((target, iter(sorted(graph[target]))))
                    break
                if target in on_stack:
                    low[node] = min(low[node], index[target])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    if len(component) > 1:
                        components.append(_cycle_through(sorted(component), graph))
    return components


def _cycle_through(component: list[str], graph: dict[str, set[str]]) -> list[str]:
    """A cycle of ``component`` from its first module back to it (breadth-first, so a shortest one)."""
    members = set(component)
    start = component[0]
    paths = {target: [start, target] for target in sorted(graph[start] & members)}
    frontier = list(paths)
    while start not in paths:
        following = []
        for node in frontier:
            for target in sorted(graph[node] & members):
                if target not in paths:
                    paths[target] = [*paths[node], target]
                    following.append(target)
        frontier = following
    return paths[start]


def test_the_checker_finds_a_cycle_through_a_lazy_import(tmp_path):
    """The checker itself: a cycle made by an import inside a function is found, ``TYPE_CHECKING`` imports and
    imports from outside the packages are not edges."""
    package = tmp_path / "pkg"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "a.py").write_text("import os\nfrom pkg import b\n")
    (package / "b.py").write_text("def f():\n    from pkg.c import g\n")
    (package / "c.py").write_text("from . import a\n")
    (package / "d.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pkg import e\n")
    (package / "e.py").write_text("import pkg.d\n")
    graph = import_graph({"pkg": package})
    assert graph["pkg.a"] == {"pkg.b"} and graph["pkg.b"] == {"pkg.c"} and graph["pkg.d"] == set()
    assert cycles(graph) == [["pkg.a", "pkg.b", "pkg.c", "pkg.a"]]
    (package / "c.py").write_text("")
    assert cycles(import_graph({"pkg": package})) == []


def test_no_import_cycle():
    found = cycles(import_graph(PACKAGES))
    assert not found, "import cycles (break each by moving what both need below them):\n" + "\n".join(
        " -> ".join(cycle) for cycle in found
    )


def test_the_runner_modules_import_the_way_down():
    """The layers of the experiment runner: storage below the formats and checks it writes and reads, the command
    line (``cli``) below no runner module but the facade ``runner``."""
    graph = import_graph(PACKAGES)
    experiments = "a2d_experiments."
    assert experiments + "zoo_logs" not in reachable(graph, experiments + "run_data")
    assert experiments + "storage" not in reachable(graph, experiments + "zoo_logs")
    importing_runner = sorted(name for name, targets in graph.items() if experiments + "runner" in targets)
    assert importing_runner == [experiments[:-1]], importing_runner  # the package's names, on first use


def reachable(graph: dict[str, set[str]], start: str) -> set[str]:
    seen, frontier = set(), [start]
    while frontier:
        node = frontier.pop()
        for target in graph[node] - seen:
            seen.add(target)
            frontier.append(target)
    return seen


@pytest.mark.parametrize("package", ["sb3_a2d", "a2d_envs"])
def test_importing_the_package_leaves_the_experiment_runner_out(package):
    """``import sb3_a2d`` (and ``import a2d_envs``) loads no module of ``a2d_experiments``: the runner, its
    optional packages and its import time are for those who run experiments."""
    code = f"import {package}, sys; print(sorted(m for m in sys.modules if m.startswith('a2d_experiments')))"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, check=True)
    assert result.stdout.strip() == "[]", result.stdout


def test_the_library_never_imports_the_research_code():
    """``sb3_a2d`` and ``a2d_envs`` import nothing of ``a2d_experiments`` (the runner builds on them, not the
    reverse), anywhere in their modules; the runner's former module says where it went."""
    graph = import_graph(PACKAGES)
    upward = {
        name: sorted(target for target in targets if target.startswith("a2d_experiments"))
        for name, targets in graph.items()
        if not name.startswith("a2d_experiments")
    }
    assert not any(upward.values()), {name: targets for name, targets in upward.items() if targets}
    result = subprocess.run(
        [sys.executable, "-m", "sb3_a2d.experiments", "run"], capture_output=True, text=True, cwd=REPO
    )
    assert result.returncode != 0 and "python -m a2d_experiments" in result.stderr, result.stderr
