"""Specialised backend: straight-line Taichi source for given trees (code generation stage).

Each tree node becomes one ``ti.func`` (``t<tree>_n<preorder index>``) that
returns the node's status; composites call their children in order with the
same early exits as the reference interpreter, memory composites resume at the
child ordinal stored in ``mem[s, r, slot]``. One function per node keeps the
Python nesting flat however deep the tree is. ``controller_source`` dispatches
on the tree index with flat ``if`` blocks.
"""

from __future__ import annotations

import numpy as np

from btlang import f32math as fm
from btlang.ast import Node, flatten
from btlang.errors import BtlangError
from btlang.nodes import NODES, REGISTERS, STATUS_WORDS, split_component

ARGS = "s, r, seed, tick"


def _f(x: float | np.float32) -> str:
    return repr(float(fm.f32(x)))


def _reg(name: str) -> int:
    return REGISTERS[name].index


def _leaf(op: str, a: tuple, idx: int, key: int) -> list[str]:
    if op == "movcv":
        c, s = fm.cos_sin_deg(a[2])
        k = fm.f32(a[1])
        return [
            f"write_reg(s, r, {_reg(a[0])}, ti.f32({_f(k)}) * ti.f32({_f(c)}), "
            f"ti.f32({_f(k)}) * ti.f32({_f(s)}), {idx})",
            "st = SUCCESS",
        ]
    if op == "movv":
        return [
            f"v = read_reg(s, r, {_reg(a[1])})",
            f"write_reg(s, r, {_reg(a[0])}, v[0], v[1], {idx})",
            "st = SUCCESS",
        ]
    if op == "mulas":
        kk = f"ti.f32({_f(a[2])})"
        return [
            f"w = read_reg(s, r, {_reg(a[0])})",
            f"v = read_reg(s, r, {_reg(a[1])})",
            f"write_reg(s, r, {_reg(a[0])}, w[0] + {kk} * v[0], w[1] + {kk} * v[1], {idx})",
            "st = SUCCESS",
        ]
    if op == "rotav":
        c, s = fm.cos_sin_deg(a[2])
        cc, ss = f"ti.f32({_f(c)})", f"ti.f32({_f(s)})"
        return [
            f"v = read_reg(s, r, {_reg(a[1])})",
            f"write_reg(s, r, {_reg(a[0])}, {cc} * v[0] - {ss} * v[1], {ss} * v[0] + {cc} * v[1], {idx})",
            "st = SUCCESS",
        ]
    if op == "addv":
        return [
            f"v = read_reg(s, r, {_reg(a[1])})",
            f"w = read_reg(s, r, {_reg(a[2])})",
            f"write_reg(s, r, {_reg(a[0])}, v[0] + w[0], v[1] + w[1], {idx})",
            "st = SUCCESS",
        ]
    if op == "maddc":
        reg, comp = split_component(a[0])
        reg1, comp1 = split_component(a[1])
        reg2, comp2 = split_component(a[2])
        value = f"v[{comp1}] + ti.f32({_f(a[3])}) * u[{comp2}]"
        x, y = (value, "w[1]") if comp == 0 else ("w[0]", value)
        return [
            f"w = read_reg(s, r, {_reg(reg)})",
            f"v = read_reg(s, r, {_reg(reg1)})",
            f"u = read_reg(s, r, {_reg(reg2)})",
            f"write_reg(s, r, {_reg(reg)}, {x}, {y}, {idx})",
            "st = SUCCESS",
        ]
    if op == "ifanglt":
        return [
            f"v = read_reg(s, r, {_reg(a[0])})",
            "if not (v[0] == 0.0 and v[1] == 0.0):",
            f"    if angle_deg(v[0], v[1]) < ti.f32({_f(a[1])}):",
            "        st = SUCCESS",
        ]
    if op == "iflenlt":
        return [
            f"v = read_reg(s, r, {_reg(a[0])})",
            f"if norm(v[0], v[1]) < ti.f32({_f(a[1])}):",
            "    st = SUCCESS",
        ]
    if op == "ifprob":
        return [
            f"v = read_reg(s, r, {_reg(a[0])})",
            f"p = clamp(ti.f32({_f(a[1])}) * norm(v[0], v[1]), 0.0, 1.0)",
            f"if node_rand(s, r, seed, tick, {key}) < p:",
            "    st = SUCCESS",
        ]
    if op == "prob":
        return [f"if node_rand(s, r, seed, tick, {key}) < ti.f32({_f(a[0])}):", "    st = SUCCESS"]
    if op == "bfront":
        return ["b = sens[s, r, 0]", "if b[1] == 0.0 and b[0] > 0.0:", "    st = SUCCESS"]
    if op == "bleft":
        return ["if (blue[s, r] & 1) != 0:", "    st = SUCCESS"]
    if op == "bright":
        return ["if (blue[s, r] & 4) != 0:", "    st = SUCCESS"]
    if op == "avoiding":
        return [
            "if max_prox(s, r) > AVOID_THRESHOLD:",
            "    v = sens[s, r, 3]",
            f"    write_reg(s, r, 0, -v[0], -v[1], {idx})",
            "    st = RUNNING",
        ]
    if op in ("success", "failure", "running"):
        return [f"st = {op.upper()}"]
    raise BtlangError(f"specialised backend has no code for node {op!r}")


def _inner(op: str, a: tuple, kids: list[str], slot: int) -> list[str]:
    call = [f"{k}({ARGS})" for k in kids]
    if op in ("seq", "sel"):
        go_on = STATUS_WORDS[NODES[op].stop_and_done[1]]
        lines = [f"st = {call[0]}"]
        for c in call[1:]:
            lines += [f"if st == {go_on}:", f"    st = {c}"]
        return lines
    if op in ("seqm", "selm"):
        stop, done = (STATUS_WORDS[s] for s in NODES[op].stop_and_done)
        lines = [f"start = mem[s, r, {slot}]", "go = 1"]
        for j, c in enumerate(call):
            lines += [
                f"if go == 1 and start <= {j}:",
                f"    st = {c}",
                "    if st == RUNNING:",
                f"        mem[s, r, {slot}] = {j}",
                "        go = 0",
                f"    elif st == {stop}:",
                f"        mem[s, r, {slot}] = 0",
                "        go = 0",
            ]
        return lines + ["if go == 1:", f"    mem[s, r, {slot}] = 0", f"    st = {done}"]
    if op == "invert":
        return [
            f"st = {call[0]}",
            "if st == SUCCESS:",
            "    st = FAILURE",
            "elif st == FAILURE:",
            "    st = SUCCESS",
        ]
    if op == "successd":
        return [f"st = {call[0]}", "if st == FAILURE:", "    st = SUCCESS"]
    if op == "failured":
        return [f"st = {call[0]}", "if st == SUCCESS:", "    st = FAILURE"]
    if op == "repeat":
        return [
            f"st = {call[0]}",
            "if st == FAILURE:",
            f"    mem[s, r, {slot}] = 0",
            "elif st == SUCCESS:",
            f"    done = mem[s, r, {slot}] + 1",
            f"    if done >= {int(a[0])}:",
            f"        mem[s, r, {slot}] = 0",
            "    else:",
            f"        mem[s, r, {slot}] = done",
            "        st = RUNNING",
        ]
    raise BtlangError(f"specialised backend has no code for node {op!r}")


def tree_functions(tree: Node, prefix: str) -> tuple[str, str]:
    """(source of one ti.func per node, name of the root function)."""
    from btlang.parser import to_text

    flat = flatten(tree)
    slots: dict[int, int] = {}
    for fn in flat:
        if fn.node.kind.memory:
            slots[fn.index] = len(slots)
    out = []
    for fn in reversed(flat):  # children first, so every call refers to a defined function
        n = fn.node
        name = f"{prefix}_n{fn.index}"
        kids = [f"{prefix}_n{c}" for c in fn.children]
        if kids:
            body = _inner(n.op, n.params, kids, slots.get(fn.index, -1))
        else:
            body = _leaf(n.op, n.params, fn.index, n.key or 0)
        if kids:
            text = "(" + " ".join([n.op] + [str(p) for p in n.params] + ["..."]) + ")"
        else:
            text = to_text(n, width=1000).replace("\n", " ")
        out.append(
            "@ti.func\n"
            + f"def {name}({ARGS}):\n"
            + f"    # [{fn.index}] {text[:90]}\n"
            + "    st = FAILURE\n"
            + "".join(f"    {line}\n" for line in body)
            + "    return st\n"
        )
    return "\n\n".join(out), f"{prefix}_n0"


def controller_source(trees: list[Node]) -> str:
    """The CONTROLLER block: node functions of every tree and a ``tick_tree`` that dispatches on tid."""
    parts, roots = [], []
    for t, tree in enumerate(trees):
        src, root = tree_functions(tree, f"t{t}")
        parts.append(src)
        roots.append(root)
    body = "".join(f"    if tid == {t}:\n        st = {root}({ARGS})\n" for t, root in enumerate(roots))
    parts.append(
        "@ti.func\ndef tick_tree(s, r, tid, seed, tick):\n"
        '    """Tick robot r\'s tree `tid` once (specialised code)."""\n'
        f"    st = FAILURE\n{body}    return st\n"
    )
    return "\n\n".join(parts)
