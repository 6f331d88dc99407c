"""The core's modules form no import loop, and one module holds every use of Hydra's internals.

The import graph is read from the source (module-level and function-level imports alike), so a
loop hidden behind a function-local import counts as a loop.
"""

from __future__ import annotations

import ast
from pathlib import Path

import robodiag

CORE = Path(robodiag.__file__).parent
#: The one module that may import ``hydra._internal``.
HYDRA_INTERNALS = "robodiag.hydra_runtime"


def _module_name(path: Path) -> str:
    parts = path.relative_to(CORE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path, module: str | None = None) -> set[str]:
    """Every module `path` (module `module`) imports, at any depth of its code (relative
    imports resolved)."""
    module = module or _module_name(path)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                head = package.split(".")
                head = head[:len(head) - node.level + 1]
                base = ".".join([*head, base] if base else head)
            found.add(base)
            found.update(f"{base}.{alias.name}" for alias in node.names)
    return found


def _graph() -> dict[str, set[str]]:
    """Core module -> the core modules it imports (top-level modules of robodiag/ only)."""
    files = {_module_name(p): p for p in CORE.glob("*.py")}
    graph = {}
    for name, path in files.items():
        targets = set()
        for imported in _imports(path, name):
            while imported and imported not in files:
                imported = imported.rpartition(".")[0]
            if imported and imported != name and imported != "robodiag":
                targets.add(imported)
        graph[name] = targets
    return graph


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of `graph` (its modules in order), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return [*stack[stack.index(nxt):], nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_the_cycle_finder_finds_a_cycle():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None


def test_the_graph_sees_function_level_imports(tmp_path):
    module = tmp_path / "robodiag" / "mod.py"
    module.parent.mkdir()
    module.write_text("def f():\n    from robodiag.errors import ConfigError\n"
                      "    import robodiag.cli\n    from . import app\n")
    found = _imports(module, "robodiag.mod")
    assert {"robodiag.errors", "robodiag.cli", "robodiag.app"} <= found


def test_no_import_cycle_among_the_core_modules():
    graph = _graph()
    assert "robodiag.cli" in graph and graph["robodiag.cli"], "the graph was read"
    cycle = _cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_one_module_holds_every_use_of_hydra_internals():
    users = sorted(_module_name(p) for p in CORE.rglob("*.py")
                   if any(m == "hydra._internal" or m.startswith("hydra._internal.")
                          for m in _imports(p)))
    assert users == [HYDRA_INTERNALS]


def test_the_entry_is_layered():
    """The command line reaches Hydra's internals only through the gate."""
    graph = _graph()
    assert "robodiag.guard" in graph["robodiag.cli"]
    assert HYDRA_INTERNALS not in graph["robodiag.cli"]
    assert HYDRA_INTERNALS in graph["robodiag.guard"]
    assert not graph[HYDRA_INTERNALS] & {"robodiag.cli", "robodiag.guard", "robodiag.app"}
