"""The package's layout keeps its architecture: packages by concern, imports running downwards only
(a lower package never imports a higher one, so there is no circle), small modules."""

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "groupleader"

#: Lower first. A package may import only packages of a lower rank (or itself); packages of one
#: rank do not import each other.
RANKS = {"core": 0, "detect": 1, "track": 2, "roles": 3, "synth": 3, "render": 3, "io": 4,
         "evaluation": 5, "pipeline": 6, "cli": 7}


def _imports(path: Path) -> list[tuple[str, int]]:
    """Every groupleader module ``path`` imports (also inside functions), with its line."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "groupleader":
            found.append((node.module, node.lineno))
        elif isinstance(node, ast.Import):
            found += [(a.name, node.lineno) for a in node.names if a.name.split(".")[0] == "groupleader"]
    return found


def _modules():
    return sorted(p for p in PKG.rglob("*.py") if "__pycache__" not in p.parts)


def test_every_package_has_a_rank_and_a_docstring():
    packages = sorted(p.name for p in PKG.iterdir() if p.is_dir() and (p / "__init__.py").exists())
    assert packages == sorted(RANKS)
    for name in packages:
        tree = ast.parse((PKG / name / "__init__.py").read_text())
        assert ast.get_docstring(tree), f"groupleader/{name}/__init__.py says nothing of what it owns"
        # No logic in __init__.py: a docstring and nothing else.
        assert len(tree.body) == 1, f"groupleader/{name}/__init__.py holds code"


def test_imports_run_downwards_only():
    climbing = []
    for path in _modules():
        rel = path.relative_to(PKG)
        if len(rel.parts) == 1:
            continue  # groupleader/__init__.py and __main__.py sit above every package
        own = rel.parts[0]
        for module, line in _imports(path):
            parts = module.split(".")
            target = parts[1] if len(parts) > 1 else None
            if target is None or target not in RANKS:
                climbing.append(f"{rel}:{line} imports {module} (the package root)")
            elif target != own and RANKS[target] >= RANKS[own]:
                climbing.append(f"{rel}:{line} imports {module}")
    assert not climbing, "imports that climb up or sideways:\n" + "\n".join(climbing)


def test_no_circle_between_modules():
    graph = {}
    for path in _modules():
        name = ".".join(path.relative_to(PKG.parent).with_suffix("").parts)
        graph[name.removesuffix(".__init__")] = {m for m, _ in _imports(path)}
    state: dict[str, int] = {}

    def visit(node, stack):
        state[node] = 1
        for nxt in graph.get(node, ()):
            if nxt not in graph:
                continue
            if state.get(nxt) == 1:
                pytest.fail("import circle: " + " -> ".join([*stack[stack.index(nxt):], nxt]))
            if nxt not in state:
                visit(nxt, [*stack, nxt])
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])


def test_small_top_and_small_modules():
    top = sorted(p.name for p in PKG.iterdir() if p.name != "__pycache__")
    assert len(top) <= 12, top
    long = [f"{p.relative_to(PKG)}: {n}" for p in _modules() if (n := len(p.read_text().splitlines())) > 600]
    assert not long, long
