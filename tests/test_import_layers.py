"""Packages depend one way (README.md, "Layout"): worker -> backend -> mimic.

Read from the source with `ast`, every import counted, including ones inside functions (a lazy
import is still a dependency): mimic/ imports neither backend/ nor worker/ nor the service's
libraries; backend/ never imports worker/ nor the simulator and learners; and no two modules
of backend/, worker/ or mimic/offline/ import each other in a circle. Inside mimic/, the job
adapters (mimic/jobs, with the sweeps and the CLI above them) are the top floor: nothing below
imports them, and mimic/runs, the ground floor every run stands on, imports no other package
of the engine.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ("mimic", "backend", "worker")  # each may import only those before it

FORBIDDEN = {
    "mimic": {
        "backend",
        "worker",
        "fastapi",
        "starlette",
        "celery",
        "kombu",
        "sqlalchemy",
        "alembic",
    },
    "backend": {"worker", "torch", "mujoco", "gymnasium", "numba"},
    "worker": set(),
}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports_of(path: Path) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in the file."""
    package = module_name(path).split(".")
    if path.name != "__init__.py":
        package = package[:-1]
    return imports_in(path.read_text(), package)


def imports_in(source: str, package: list[str]) -> list[tuple[int, str]]:
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            target = ".".join([*base, node.module] if node.module else base)
            found.append((node.lineno, target))
            # `from backend import lifecycle` imports the module backend.lifecycle
            found += [(node.lineno, f"{target}.{a.name}") for a in node.names]
    return found


def sources(package: str) -> list[Path]:
    return sorted((ROOT / package).rglob("*.py"))


@pytest.mark.parametrize("package", LAYERS)
def test_package_imports_nothing_above_its_layer(package):
    offenders = []
    for path in sources(package):
        for line, name in imports_of(path):
            top = name.split(".")[0]
            if top in FORBIDDEN[package]:
                offenders.append(f"{path.relative_to(ROOT)}:{line} imports {name}")
    assert not offenders, "\n".join(offenders)


ENGINE_TOP = ("mimic.jobs", "mimic.sweeps", "mimic.cli")
GROUND_FLOOR_MAY_IMPORT = ("mimic.runs", "mimic.atomic")


def _within(name: str, packages: tuple[str, ...]) -> bool:
    return any(name == p or name.startswith(p + ".") for p in packages)


def test_engine_floors_jobs_on_top_runs_at_the_bottom():
    offenders = []
    for path in sources("mimic"):
        module = module_name(path)
        for line, name in imports_of(path):
            if not name.startswith("mimic.") or name == "mimic":
                continue
            below_top = not _within(module, ENGINE_TOP)
            if below_top and _within(name, ENGINE_TOP):
                offenders.append(f"{path.relative_to(ROOT)}:{line} imports {name} (top floor)")
            if _within(module, ("mimic.runs",)) and not _within(name, GROUND_FLOOR_MAY_IMPORT):
                offenders.append(f"{path.relative_to(ROOT)}:{line} imports {name} (ground floor)")
    assert not offenders, "\n".join(offenders)


def module_graph(packages: tuple[str, ...]) -> dict[str, set[str]]:
    """Module -> the modules of these packages it imports."""
    files = {module_name(p): p for pkg in packages for p in sources(pkg)}
    graph: dict[str, set[str]] = {}
    for name, path in files.items():
        graph[name] = {t for _, t in imports_of(path) if t in files and t != name}
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One circle of imports (as a path that returns to its start), or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: finished
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return path[path.index(nxt) :] + [nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


# mimic/offline whole; the rest of mimic/ still has package-level circles (a package's
# __init__ importing its modules, which import the package back: mimic.envs, mimic.cli)
NO_CIRCLES = ("backend", "worker", "mimic/offline")


def test_modules_import_each_other_without_circles():
    cycle = find_cycle(module_graph(NO_CIRCLES))
    assert cycle is None, " -> ".join(cycle)


def test_the_checks_see_lazy_and_relative_imports_and_a_circle():
    source = "def f():\n    from worker.tasks import app\n    import torch.nn\nfrom . import db\n"
    names = {n for _, n in imports_in(source, ["backend"])}
    assert {"worker.tasks", "torch.nn", "backend.db"} <= names
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None
