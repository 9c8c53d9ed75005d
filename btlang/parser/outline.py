"""A tree for people to read (``btc show``, ``btlang.outline``, ``btlang.to_dot``).

``outline_lines`` is a numbered listing like the paper's Figure 2: one node per line, its
parameters after it, children indented two spaces under their parent. Line N is the node with
preorder index N-1, the index that ``btc tick``'s ``acting`` column, trajectory logs and ``btc
coverage`` use. ``dot_lines`` is a Graphviz digraph whose node ids are the same preorder indices.
"""

from __future__ import annotations

from btlang.ast import Node, flatten, iter_with_paths
from btlang.nodes import ACTION, COMPOSITE, CONSTANT, DECORATOR, QUERY
from btlang.parser.printer import node_label

INDENT = "  "
# Graphviz node attributes per node group
DOT_STYLE = {
    COMPOSITE: 'shape=box, style="rounded,filled", fillcolor="#dde7f5"',
    DECORATOR: 'shape=hexagon, style=filled, fillcolor="#eeeeee"',
    ACTION: 'shape=box, style=filled, fillcolor="#e2f2dc"',
    QUERY: 'shape=ellipse, style=filled, fillcolor="#fbf0d0"',
    CONSTANT: "shape=plaintext",
}


def outline_lines(tree: Node) -> list[str]:
    """The outline, a line per node in preorder, numbered from 1 (numbers right-aligned)."""
    rows = [(len(path), n) for path, n in iter_with_paths(tree)]
    digits = len(str(len(rows)))
    return [f"{i + 1:>{digits}}  {INDENT * level}{node_label(n)}" for i, (level, n) in enumerate(rows)]


def dot_lines(tree: Node, name: str = "tree") -> list[str]:
    """The digraph ``name``: a statement per node (``nI``, I its preorder index), then per edge."""
    flat = flatten(tree)
    out = [f'digraph "{name}" {{', '  node [fontname="Helvetica"];', "  edge [arrowhead=none];"]
    for f in flat:
        text = node_label(f.node).replace("\\", "\\\\").replace('"', '\\"')
        out.append(f'  n{f.index} [label="{text}", {DOT_STYLE[f.node.kind.group]}];')
    for f in flat:
        out.extend(f"  n{f.index} -> n{c};" for c in f.children)
    out.append("}")
    return out
