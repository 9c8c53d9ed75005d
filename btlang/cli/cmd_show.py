"""``btc show FILE [--format outline|dot]``: a tree for people to read.

``outline`` is a numbered listing like the paper's Figure 2: one node per line,
its parameters after it, children indented two spaces under their parent.
Line N is the node with preorder index N-1, the index that ``btc tick``'s
``acting`` column, trajectory logs and ``btc coverage`` use. ``dot`` is a
Graphviz digraph (``btc show FILE --format dot | dot -Tsvg > tree.svg``); its
node ids are the same preorder indices.
"""

from __future__ import annotations

import argparse
import sys

from btlang.ast import Node, flatten, iter_with_paths
from btlang.nodes import ACTION, COMPOSITE, CONSTANT, DECORATOR, QUERY
from btlang.parser import node_label, parse_file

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
    rows = [(len(path), n) for path, n in iter_with_paths(tree)]
    digits = len(str(len(rows)))
    return [f"{i + 1:>{digits}}  {INDENT * level}{node_label(n)}" for i, (level, n) in enumerate(rows)]


def dot_lines(tree: Node, name: str = "tree") -> list[str]:
    flat = flatten(tree)
    out = [f'digraph "{name}" {{', '  node [fontname="Helvetica"];', "  edge [arrowhead=none];"]
    for f in flat:
        text = node_label(f.node).replace("\\", "\\\\").replace('"', '\\"')
        out.append(f'  n{f.index} [label="{text}", {DOT_STYLE[f.node.kind.group]}];')
    for f in flat:
        out.extend(f"  n{f.index} -> n{c};" for c in f.children)
    out.append("}")
    return out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", metavar="FILE", help="a btlang file ('-' for stdin)")
    parser.add_argument("--format", choices=("outline", "dot"), default="outline", help="default: outline")


def run(args: argparse.Namespace) -> int:
    tree = parse_file(args.file).root
    lines = outline_lines(tree) if args.format == "outline" else dot_lines(tree)
    sys.stdout.write("\n".join(lines) + "\n")
    return 0
