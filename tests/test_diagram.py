"""The tree diagram (``btc report``'s reduced champion): one box per node named by its preorder
index, one edge per parent-child pair, each parent centred over its first and last child, no two
leaves overlapping, behaviours and named parameters where the law puts them."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from hypothesis import given, settings

from btlang.analysis.diagram import BOX_H, tree_svg
from btlang.ast import flatten
from btlang.parser import parse_file
from btlang.testing import trees

SVG = "{http://www.w3.org/2000/svg}"
EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def boxes(svg: str) -> tuple[dict[int, tuple[float, float, float]], list[tuple[float, ...]], ET.Element]:
    """{index: (left, top, width)} of every node's box, the edges' (x1, y1, x2, y2), the root."""
    root = ET.fromstring(svg)
    out = {}
    for g in root.iter(f"{SVG}g"):
        rect = g.find(f"{SVG}rect")
        assert rect is not None
        out[int(g.get("data-index", "-1"))] = (float(rect.get("x", 0)), float(rect.get("y", 0)),
                                               float(rect.get("width", 0)))
    edges = [tuple(float(e.get(k, 0)) for k in ("x1", "y1", "x2", "y2")) for e in root.iter(f"{SVG}line")]
    return out, edges, root


@settings(max_examples=60, deadline=None)
@given(trees(max_leaves=30))
def test_every_node_has_a_box_every_edge_joins_parent_to_child_and_leaves_do_not_overlap(tree):
    flat = flatten(tree)
    box, edges, root = boxes(tree_svg(tree))
    assert sorted(box) == list(range(len(flat)))
    centre = {i: (x + w / 2, y) for i, (x, y, w) in box.items()}
    want_edges = [(centre[f.index][0], centre[f.index][1] + BOX_H, centre[c][0], centre[c][1])
                  for f in flat for c in f.children]
    assert len(edges) == len(want_edges) == len(flat) - 1
    unmatched = list(edges)
    for want in want_edges:  # each parent-child pair has its own edge, bottom centre to top centre
        hit = [e for e in unmatched if max(abs(a - b) for a, b in zip(e, want, strict=True)) < 0.11]
        assert hit, f"no edge {want}"
        unmatched.remove(hit[0])
    for f in flat:
        if f.children:  # centred over its first and last child, one row above them
            first, last = centre[f.children[0]][0], centre[f.children[-1]][0]
            assert abs(centre[f.index][0] - (first + last) / 2) < 0.11
            assert all(centre[c][1] > centre[f.index][1] for c in f.children)
    leaves = sorted((box[f.index][0], box[f.index][0] + box[f.index][2]) for f in flat if not f.children)
    assert all(a[1] < b[0] for a, b in zip(leaves, leaves[1:], strict=False))  # never overlapping
    width = float(root.get("width", 0))
    assert all(0 <= x and x + w <= width + 1 for x, _, w in box.values())


def test_the_paper_tree_carries_its_behaviours_and_parameter_letters():
    from btlang.explainer.law import comment_names, explain_tree

    path = EXAMPLES / "806768.bt"
    law = explain_tree(parse_file(str(path)).root, comment_names(path.read_text()))
    acting = {}
    for b in law.behaviours:
        acting.setdefault(b.acting, []).append(b.name)
    params = {use: p.name for p in law.parameters for use in p.uses}
    svg = tree_svg(law.tree, {k: "/".join(v) for k, v in acting.items()}, params)
    _, _, root = boxes(svg)
    marks = {}
    letters = {}
    for g in root.iter(f"{SVG}g"):
        i = int(g.get("data-index", "-1"))
        for t in g.iter(f"{SVG}text"):
            if t.get("class") == "dbeh":
                marks[i] = t.text
        for span in g.iter(f"{SVG}tspan"):
            if span.get("class") == "dpname":
                letters.setdefault(i, []).append(span.text)
    assert marks == {1: "B0", 5: "B1", 8: "B2"}  # docs/explain.md: the law of 806768 (Eq. 5)
    assert letters == {4: ["B"], 5: ["A"], 7: ["C"], 8: ["D"]}
