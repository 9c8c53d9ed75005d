"""A behaviour tree drawn as an inline SVG diagram (the reduced champion in ``btc report``).

Top-down layout: leaves side by side from left to right, each parent centred over its first and
last child, one row per depth; a node is a box with its operator and parameters (coloured by node
group as ``btc show --format dot`` colours them), named parameters carry their letter, and the
nodes a behaviour of the control law acts through carry its name underneath. Every ``<g>`` of a
node has ``data-index`` = its preorder index, the index of trajectory logs and the explanation.
"""

from __future__ import annotations

from collections.abc import Mapping
from html import escape

from btlang.ast import Node
from btlang.nodes import ACTION, COMPOSITE, CONSTANT, DECORATOR, QUERY

GAP = 14  # px between neighbouring leaf boxes
ROW = 70  # px between depths
BOX_H = 26
CHAR_W = 6.7  # px per character of the 11-px monospace label
MIN_W = 40
MARGIN = 12
FILL = {COMPOSITE: "#dde7f5", DECORATOR: "#eeeeee", ACTION: "#e2f2dc", QUERY: "#fbf0d0", CONSTANT: "#ffffff"}


def _label(node: Node, index: int, params: Mapping[tuple[int, int], str]) -> tuple[str, int]:
    """The node's label as SVG text content (named parameters with their letter as a
    superscript) and its length in characters."""
    from btlang.parser import format_number

    parts = [escape(node.op)]
    length = len(node.op)
    for j, v in enumerate(node.params):
        text = v if isinstance(v, str) else format_number(v)
        name = params.get((index, j))
        length += 1 + len(text) + (len(name) if name else 0)
        if name:
            parts.append(f'<tspan class="dparam">{escape(text)}</tspan>'
                         f'<tspan class="dpname" dy="-4">{escape(name)}</tspan><tspan dy="4"></tspan>')
        else:
            parts.append(escape(text))
    if node.key is not None:
        key = f":key {node.key}"
        parts.append(escape(key))
        length += 1 + len(key)
    return " ".join(parts), length


def box_width(length: int) -> float:
    return max(float(MIN_W), length * CHAR_W + 12)


def layout(tree: Node, widths: list[float]) -> list[tuple[Node, int, float, int | None]]:
    """(node, depth, centre x in px, parent index) per node in preorder; ``widths`` are the
    nodes' box widths in preorder. Leaves sit side by side left to right, each parent centred over
    its first and last child."""
    out: list[tuple[Node, int, float, int | None]] = []
    right = [float(MARGIN)]  # the right edge of the last leaf placed

    def place(n: Node, depth: int, parent: int | None) -> float:
        i = len(out)
        out.append((n, depth, 0.0, parent))
        if not n.children:
            x = right[0] + widths[i] / 2
            right[0] += widths[i] + GAP
        else:
            xs = [place(c, depth + 1, i) for c in n.children]
            x = (xs[0] + xs[-1]) / 2
        out[i] = (n, depth, x, parent)
        return x

    place(tree, 0, None)
    return out


def tree_svg(tree: Node, behaviours: Mapping[int, str] | None = None,
             params: Mapping[tuple[int, int], str] | None = None) -> str:
    """The diagram of ``tree`` as an ``<svg>`` element; ``behaviours`` names the behaviours acting
    through a node ({preorder index: "B1/B2"}), ``params`` the named parameters ({(node index,
    parameter index): "A"})."""
    from btlang.ast import iter_preorder

    behaviours = behaviours or {}
    params = params or {}
    labels = [_label(n, i, params) for i, n in enumerate(iter_preorder(tree))]
    widths = [box_width(length) for _, length in labels]
    placed = layout(tree, widths)
    width = int(max(x + w / 2 for (_, _, x, _), w in zip(placed, widths, strict=True)) + MARGIN)
    height = int((max(d for _, d, _, _ in placed) + 1) * ROW + MARGIN)

    def top(d: int) -> float:
        return MARGIN + d * ROW

    edges = []
    nodes = []
    for i, (n, d, x, parent) in enumerate(placed):
        if parent is not None:
            px, pd = placed[parent][2], placed[parent][1]
            edges.append(f'<line x1="{px:.1f}" y1="{top(pd) + BOX_H:.1f}" x2="{x:.1f}" y2="{top(d):.1f}"/>')
        text, length = labels[i]
        w = widths[i]
        beh = behaviours.get(i)
        acting = ' class="acting"' if beh else ""
        mark = (f'<text class="dbeh" x="{x:.1f}" y="{top(d) + BOX_H + 13:.1f}">{escape(beh)}</text>'
                if beh else "")
        nodes.append(
            f'<g class="node" data-index="{i}"><title>[{i}] {escape(n.op)}</title>'
            f'<rect x="{x - w / 2:.1f}" y="{top(d):.1f}" width="{w:.1f}" height="{BOX_H}" rx="5" '
            f'fill="{FILL[n.kind.group]}"{acting}/>'
            f'<text x="{x:.1f}" y="{top(d) + BOX_H / 2 + 4:.1f}">{text}</text>{mark}</g>')
    style = ("line{stroke:#888;stroke-width:1.2}rect{stroke:#555;stroke-width:1}rect.acting{stroke:#c00;"
             "stroke-width:2}text{font:11px ui-monospace,monospace;text-anchor:middle;fill:#222}"
             ".dparam{fill:#b00;font-weight:bold}.dpname{font-size:8px;fill:#b00}"
             "text.dbeh{font:bold 11px sans-serif;fill:#c00}")
    return (f'<svg xmlns="http://www.w3.org/2000/svg" class="tree-diagram" width="{width}" height="{height}" '
            f'viewBox="0 0 {width} {height}" role="img" aria-label="tree diagram"><style>{style}</style>'
            + "".join(edges) + "".join(nodes) + "</svg>")
