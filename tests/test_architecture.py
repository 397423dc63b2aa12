"""The layout's rules (docs/architecture.md), checked on the source: the import graph
of the package has no cycle, imports sit at the top of modules, the physics
imports nothing of the master, and the co-simulation master no physics."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# Repository folder -> the package it installs as (pyproject.toml's package-dir).
PACKAGES = {
    ROOT / "master": "cbv_cosim",
    ROOT / "fmus" / "vehicle_tire": "cbv_cosim.vehicle_tire",
    ROOT / "fmus" / "bridge": "cbv_cosim.bridge",
    ROOT / "fmus" / "common": "cbv_cosim.common",
}
# Imported inside functions on purpose: optional extras and matplotlib, which the
# parts that need them load when they run.
LAZY = ("dask", "distributed", "pandas", "pyarrow", "libcosimpy", "matplotlib",
        "cbv_cosim.results.plots")


def _modules() -> dict[str, Path]:
    out = {}
    for folder, package in PACKAGES.items():
        for path in sorted(folder.rglob("*.py")):
            parts = path.relative_to(folder).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            name = ".".join((package, *parts))
            out[name] = path
    return out


def _imported(node: ast.AST, module: str, is_package: bool) -> list[str]:
    """The module names an import statement names, made absolute."""
    if isinstance(node, ast.Import):
        return [alias.name for alias in node.names]
    assert isinstance(node, ast.ImportFrom)
    base = node.module or ""
    if node.level:
        parts = module.split(".")
        keep = len(parts) - node.level + (1 if is_package else 0)
        base = ".".join(parts[:keep] + ([base] if base else []))
    return [base] + [f"{base}.{alias.name}" for alias in node.names]


def _graph() -> tuple[dict[str, set[str]], list[tuple[str, int, str]]]:
    """Module-level imports between the package's modules, and the imports found
    inside functions (module, line, name)."""
    modules = _modules()
    graph: dict[str, set[str]] = {name: set() for name in modules}
    inner = []
    for name, path in modules.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        is_package = path.name == "__init__.py"
        top, typing_only = set(), set()
        for node in tree.body:
            if isinstance(node, ast.Import | ast.ImportFrom):
                top.add(id(node))
            if isinstance(node, ast.If):  # "if TYPE_CHECKING:" blocks are for annotations
                typing_only.update(id(n) for n in ast.walk(node))
        for node in ast.walk(tree):
            if not isinstance(node, ast.Import | ast.ImportFrom) or id(node) in typing_only:
                continue
            targets = _imported(node, name, is_package)
            if id(node) not in top:
                inner += [(name, node.lineno, t) for t in targets[:1]]
                continue
            # "from package import module" depends on the module, not on the package's
            # __init__ (which runs first for any submodule).
            named = [t for t in targets[1:] if t in modules]
            used = named if named else targets[:1]
            graph[name].update(t for t in used if t in modules and t != name)
    return graph, inner


def test_the_package_has_no_import_cycle():
    graph, _ = _graph()
    state: dict[str, int] = {}  # 1: on the current path, 2: done

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                cycle = path[path.index(nxt):] + [nxt] if nxt in path else [node, nxt]
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if nxt not in state:
                visit(nxt, [*path, nxt])
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])


def test_imports_are_at_the_top_of_modules():
    _, inner = _graph()
    # The entry point imports the CLI where a Ctrl-C during that import is handled.
    misplaced = [f"{m}:{line} imports {t}" for m, line, t in inner
                 if not t.startswith(LAZY) and m != "cbv_cosim.entry"]
    assert not misplaced, misplaced


def test_the_physics_imports_nothing_of_the_master():
    graph, _ = _graph()
    physics = ("cbv_cosim.vehicle_tire", "cbv_cosim.bridge", "cbv_cosim.common")
    for module, imports in graph.items():
        if module.startswith(physics):
            assert all(i.startswith(physics) for i in imports), (module, imports)


def test_the_co_simulation_master_knows_no_physics():
    graph, _ = _graph()
    for module, imports in graph.items():
        if module.startswith("cbv_cosim.solvers.cosim"):
            # The road file it hands the vehicle is the one thing it writes for it.
            physics = {i for i in imports if i.startswith(("cbv_cosim.vehicle_tire",
                                                            "cbv_cosim.bridge"))}
            assert physics <= {"cbv_cosim.vehicle_tire.road"}, (module, physics)
