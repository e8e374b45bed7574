"""No circle of imports between the modules of the engine's core packages, counting imports
inside functions too (a lazy import hides a circle from Python, not from a reader)."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[2]
PACKAGES = ["mimic/envs", "mimic/learn", "mimic/jobs", "mimic/eval", "mimic/motion", "mimic/render"]


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph() -> dict[str, set[str]]:
    files = {module_name(p): p for p in (ROOT / "mimic").rglob("*.py")}
    graph = {}
    for name, path in files.items():
        deps = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                for alias in node.names:  # `from pkg import module` names the module itself
                    sub = f"{node.module}.{alias.name}"
                    deps.add(sub if sub in files else node.module)
            elif isinstance(node, ast.Import):
                deps.update(alias.name for alias in node.names)
        graph[name] = {d for d in deps if d in files and d != name}
    return graph


def cycle_from(graph: dict[str, set[str]], start: str) -> list[str] | None:
    """A shortest import path from `start` back to itself, if there is one."""
    paths, seen = [[start]], {start}
    while paths:
        path = paths.pop(0)
        for dep in sorted(graph[path[-1]]):
            if dep == start:
                return [*path, start]
            if dep not in seen:
                seen.add(dep)
                paths.append([*path, dep])
    return None


def test_the_graph_sees_lazy_imports():
    graph = import_graph()
    assert "mimic.learn.amp" in graph["mimic.learn.learners"]  # imported inside a function
    assert cycle_from({"a": {"b"}, "b": {"a"}}, "a") == ["a", "b", "a"]


@pytest.mark.parametrize("package", PACKAGES)
def test_no_import_cycles(package):
    graph = import_graph()
    for name in sorted(graph):
        if name.startswith(package.replace("/", ".")):
            assert cycle_from(graph, name) is None, " -> ".join(cycle_from(graph, name))
