"""The text and the JSON form of a law (what ``btc explain`` prints; docs/explain.md)."""

from __future__ import annotations

from btlang.ast import Node, flatten
from btlang.explainer import expr as ex
from btlang.explainer.expr import Expr
from btlang.explainer.law import Behaviour, Condition, Law, Pred
from btlang.nodes import STATUS_NAMES, WRITABLE, components_of
from btlang.parser import format_number, to_text

FOOTER = (
    "Formulas are float32, one operation at a time in the reference interpreter's order; "
    "prev.R is register R at the start of the tick (registers persist); sat(x) clamps to +-1e6 "
    "and is shown where it can act; the wheel speeds are the motor law of vgoal "
    "(docs/language.md, section 5)."
)


def _vec(p: Pred, names: bool) -> str:
    return ex.show_vector(p.args[0], p.args[1], names)


def _c(e: Expr, names: bool) -> str:
    return ex.show(e, names)


def condition_formula(p: Pred, h: bool, names: bool = True) -> str:
    k = p.kind
    if k == "avoid":
        return f"max(ir) {'>' if h else '<='} {_c(p.args[0], names)}"
    if k == "bfront":
        return "vblue.y = 0 and vblue.x > 0" if h else "vblue.y != 0 or vblue.x <= 0"
    if k in ("bleft", "bright"):
        third = "blue.left" if k == "bleft" else "blue.right"
        return third if h else f"not {third}"
    if k == "prob":
        return f"u{p.key} {'<' if h else '>='} {_c(p.args[0], names)}"
    v = _vec(p, names)
    t = _c(p.args[2], names)
    if k == "ifanglt":
        return f"{v} != 0 and angle({v}) < {t}" if h else f"{v} = 0 or angle({v}) >= {t}"
    if k == "iflenlt":
        return f"|{v}| {'<' if h else '>='} {t}"
    if k == "ifprob":
        return f"u{p.key} {'<' if h else '>='} clamp({t}·|{v}|, 0, 1)"
    raise ValueError(k)


def condition_words(p: Pred, h: bool, names: bool = True) -> str:
    k = p.kind
    if k == "avoid":
        thr = _c(p.args[0], names)
        return (f"an IR reading exceeds the avoid threshold {thr}" if h
                else f"no IR reading exceeds the avoid threshold {thr}")
    if k == "bfront":
        return ("directly facing the frisbee: vblue points straight ahead" if h
                else "not directly facing the frisbee: vblue is zero or off the forward axis")
    if k in ("bleft", "bright"):
        side = "left" if k == "bleft" else "right"
        return f"the {side} camera third sees blue" if h else f"the {side} camera third sees no blue"
    if k == "prob":
        return (f"the random draw u{p.key} is below {_c(p.args[0], names)}" if h
                else f"the random draw u{p.key} is not below {_c(p.args[0], names)}")
    v = _vec(p, names)
    t = _c(p.args[2], names)
    if k == "ifanglt":
        return (f"{v} is non-zero and points at less than {t} degrees" if h
                else f"{v} is zero or points at {t} degrees or more")
    if k == "iflenlt":
        return f"{v} is shorter than {t}" if h else f"{v} is at least {t} long"
    if k == "ifprob":
        return (f"the random draw u{p.key} is below {t}·|{v}|" if h
                else f"the random draw u{p.key} is not below {t}·|{v}|")
    raise ValueError(k)


def _node_text(tree: Node, i: int) -> str:
    n = flatten(tree)[i].node
    if n.children:
        return n.op
    text = to_text(n)
    return text[1:-1] if text.startswith("(") else text


def memory_text(law: Law, state: tuple[tuple[int, int], ...]) -> str:
    """``4:seqm@2`` (resumes at its 2nd child), ``7:repeat 1/3`` (has counted 1 of 3), as btc tick."""
    flat = flatten(law.tree)
    parts = []
    for i, m in state:
        n = flat[i].node
        text = f"{i + 1}:repeat {m}/{int(n.args[0])}" if n.op == "repeat" else f"{i + 1}:{n.op}@{m + 1}"
        parts.append(text)
    return " ".join(parts)


def _changed(b: Behaviour, reg: str) -> bool:
    x, y = components_of(reg)
    return not (b.writes[x] == ex.prev(x) and b.writes[y] == ex.prev(y))


def register_formula(b: Behaviour, reg: str, names: bool = True) -> str:
    x, y = components_of(reg)
    return ex.show_vector(b.writes[x], b.writes[y], names)


def behaviour_lines(law: Law, b: Behaviour) -> list[str]:
    acting = f"acting line {b.acting + 1}: {_node_text(law.tree, b.acting)}" if b.acting >= 0 else \
        "no node writes vgoal"
    title = f"{b.name}{' (' + b.label + ')' if b.label else ''}  {acting}  status {STATUS_NAMES[b.status]}"
    lines = [title]
    if b.state:
        lines.append(f"  state   {memory_text(law, b.state)}   (memory at the start of the tick)")
    if b.conditions:
        for j, c in enumerate(b.conditions):
            lead = "  when    " if j == 0 else "    and   "
            lines.append(f"{lead}{condition_words(c.pred, c.holds)} (line {c.node + 1} "
                         f"{flatten(law.tree)[c.node].node.op})")
        lines.append("          " + " and ".join(_paren(c) for c in b.conditions))
    else:
        lines.append("  always")
    for reg in WRITABLE:
        if not _changed(b, reg):
            lines.append(f"  {reg.ljust(5)} unchanged")
            continue
        named = register_formula(b, reg, True)
        lines.append(f"  {reg.ljust(5)} = {named}")
        plain = register_formula(b, reg, False)
        if plain != named:
            lines.append(f"  {''.ljust(5)} = {plain}")
    if b.state or b.next_state:
        lines.append(f"  next    {memory_text(law, b.next_state)}")
    return lines


def _paren(c: Condition) -> str:
    f = condition_formula(c.pred, c.holds)
    return f"({f})" if " or " in f else f


def parameter_lines(law: Law) -> list[str]:
    if not law.parameters:
        return ["no parameters"]
    how = {p.named_by for p in law.parameters}
    source = ("named in the file's comments" if how == {"comment"} else "named in preorder"
              if how == {"preorder"} else "named in the file's comments, then in preorder")
    lines = [f"parameters ({source}):"]
    width = max(len(f"{p.name} = {format_number(p.value)}") for p in law.parameters) + 2
    for p in sorted(law.parameters, key=lambda p: (len(p.name), p.name)):
        unit = "°" if p.kind == "A" else ""
        head = f"{p.name} = {format_number(p.value)}{unit}"
        nodes = dict.fromkeys(i for i, _ in p.uses)
        where = "; ".join(f"line {i + 1}: {_node_text(law.tree, i)}" for i in nodes)
        lines.append(f"  {head.ljust(width)}{where}")
    return lines


def law_lines(law: Law, filename: str) -> list[str]:
    n = len(law.behaviours)
    size = len(flatten(law.tree))
    reduced = (f"reduced {len(flatten(law.original))} -> {size} nodes; line numbers are those of "
               f"`btc show` on the reduced tree:" if law.reduced else
               f"the tree is already reduced ({size} nodes)")
    lines = [f"{filename}: {n} behaviour{'s' if n != 1 else ''}, {len(law.parameters)} "
             f"parameter{'s' if len(law.parameters) != 1 else ''}; {reduced}"]
    if law.reduced:
        lines.append("  " + to_text(law.tree, width=86).replace("\n", "\n  "))
    lines.append("")
    lines.extend(parameter_lines(law))
    history = []
    if law.memory_nodes:
        history.append("memory nodes (" + ", ".join(
            f"line {i + 1} {flatten(law.tree)[i].node.op}" for i in law.memory_nodes)
            + ") make the law a state machine: each behaviour names the memory it starts from "
            "(state) and leaves (next)")
    if any(_reads_prev(e) for b in law.behaviours for e in b.writes.values() if e.op != ex.PREV) or any(
            _reads_prev(a) for b in law.behaviours for c in b.conditions for a in c.pred.args):
        history.append("some behaviours read prev.R: the registers of the previous tick")
    if law.keys:
        history.append("u" + ", u".join(str(k) for k in law.keys) + ": the tick's random number for "
                       "each :key (btlang.rng.rand01)")
    for h in history:
        lines.append(f"history: {h}")
    for b in law.behaviours:
        lines.append("")
        lines.extend(behaviour_lines(law, b))
    lines.append("")
    lines.append(FOOTER)
    return lines


def _reads_prev(e: Expr) -> bool:
    return e.op == ex.PREV or any(_reads_prev(a) for a in e.args)


def law_json(law: Law, filename: str) -> dict[str, object]:
    flat = flatten(law.tree)

    def cond(c: Condition) -> dict[str, object]:
        return {
            "node": c.node, "line": c.node + 1, "kind": c.pred.kind, "holds": c.holds,
            "formula": condition_formula(c.pred, c.holds),
            "formula_numbers": condition_formula(c.pred, c.holds, False),
            "words": condition_words(c.pred, c.holds),
            "args": [ex.to_json(a) for a in c.pred.args],
            **({"key": c.pred.key} if c.pred.kind in ("prob", "ifprob") else {}),
        }

    def behaviour(b: Behaviour) -> dict[str, object]:
        return {
            "name": b.name, "label": b.label, "acting": b.acting,
            "acting_line": b.acting + 1 if b.acting >= 0 else None,
            "acting_text": _node_text(law.tree, b.acting) if b.acting >= 0 else None,
            "status": STATUS_NAMES[b.status],
            "conditions": [cond(c) for c in b.conditions],
            "state": {str(i): m for i, m in b.state},
            "next_state": {str(i): m for i, m in b.next_state},
            "writes": {
                reg: {
                    "changed": _changed(b, reg),
                    "formula": register_formula(b, reg, True),
                    "formula_numbers": register_formula(b, reg, False),
                    **{c.split(".")[1]: ex.to_json(b.writes[c]) for c in components_of(reg)},
                } for reg in WRITABLE
            },
        }

    return {
        "file": filename,
        "exact": True,
        "tree": to_text(law.tree),
        "reduced": law.reduced,
        "nodes": len(flat),
        "parameters": [
            {"name": p.name, "value": p.value, "kind": p.kind, "named_by": p.named_by,
             "uses": [{"node": i, "line": i + 1, "arg": j} for i, j in p.uses]}
            for p in law.parameters
        ],
        "memory_nodes": list(law.memory_nodes),
        "keys": list(law.keys),
        "behaviours": [behaviour(b) for b in law.behaviours],
        "semantics": FOOTER,
    }
