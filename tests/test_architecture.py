"""Imports run one way: core (the node table, AST, parser, interpreter, reducer, GP operators) ->
codegen (controller backends) -> runtime (the swarm world) -> evolution -> analysis -> api (the public
Python API) -> cli, as drawn in docs/architecture.md. Every import counts, the ones inside functions too."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RANK = {"core": 0, "codegen": 1, "runtime": 2, "evolution": 3, "analysis": 4, "api": 5, "cli": 6}
# The package itself re-exports the public API (btlang.__all__) lazily, PEP 562: its only imports of
# btlang.api are typed ones under TYPE_CHECKING, so importing btlang (or any core module) loads no
# stage above core (tests/test_api.py checks that).
FACADE = ("btlang", "btlang.api")


def stage(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] == "runtime":
        return "runtime"
    if parts[0] != "btlang":
        return None
    named = ("codegen", "evolution", "analysis", "api", "cli")
    return parts[1] if len(parts) > 1 and parts[1] in named else "core"


def imports() -> list[tuple[str, str]]:
    """(importing module, imported module) for every btlang and runtime module."""
    out = []
    for path in sorted([*(ROOT / "btlang").rglob("*.py"), *(ROOT / "runtime").rglob("*.py")]):
        module = ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                out.append((module, node.module))
            elif isinstance(node, ast.Import):
                out.extend((module, alias.name) for alias in node.names)
    return out


def test_every_import_points_down_the_pipeline():
    edges = imports()
    assert len(edges) > 200  # the walk saw the code base
    upward = [f"{a} -> {b}" for a, b in edges
              if stage(a) and stage(b) and RANK[stage(b)] > RANK[stage(a)]
              and not (a == FACADE[0] and b.startswith(FACADE[1]))]
    assert upward == []


def test_the_ast_and_the_node_table_import_nothing_else_of_btlang():
    allowed = {"btlang.ast": {"btlang.nodes"}, "btlang.nodes": set()}
    for a, b in imports():
        if a in allowed and stage(b):
            assert b in allowed[a], f"{a} -> {b}"
