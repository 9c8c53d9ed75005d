"""Bytecode backend: trees flattened into per-node arrays and the interpreter that walks them.

Code generation stage. ``flatten_population`` turns a list of trees into the
arrays the simulator uploads into its fields ``[MAX_TREES, MAX_NODES]`` (batch
axis first): opcode, parent, first child, next sibling, register operands,
N or randomness key, float32 constants (cos/sin of constant angles computed on
the host with ``f32math.cos_sin_deg``) and a memory slot for seqm/selm/repeat.

``interpreter_source`` generates the Taichi ``tick_tree`` function from the node
table: one snippet per node kind (``LEAF`` for leaves; ``DOWN``/``UP`` for
composites and decorators). The walker is stack-free: a node index and a
direction (down into a node, or up from a finished child with its status),
using parent and next-sibling pointers. A memory composite stores the child to
resume at (its node index, 0 = first child) in ``mem[s, r, slot]``.

Operands, per node (``arg`` is int32 x 4, ``num`` float32 x 3):

- ``arg[0]`` the written register (``W``, or the register of an ``X`` component),
  ``arg[1]``, ``arg[2]`` the read registers (``V``, or the registers of ``S``
  components), in signature order, as register indices (``btlang.nodes.REGISTERS``);
- ``arg[3]`` N (``repeat``), the randomness key (``prob``, ``ifprob``), or, for a node
  with component operands (``maddc``), the component bits: bit 0 the component of
  ``arg[0]``, bit 1 of ``arg[1]``, bit 2 of ``arg[2]`` (0 = x, 1 = y). So
  ``(maddc vgoal.y vblue.x vup.y 2)`` is arg = (0, 2, 3, 0b101), num = (2, 0, 0);
- ``num[0]`` the K, A (``ifanglt``) or P constant; ``num[1]``, ``num[2]`` cos and sin of the
  constant angle of ``movcv``/``rotav``.

A component write (``maddc``) writes the whole register with the other component
re-read: every stored value is already saturated and saturation is the identity on
it, so that component is unchanged bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from btlang import f32math as fm
from btlang.ast import Node, node_count
from btlang.errors import BtlangError
from btlang.nodes import COMPONENT_KINDS, NODES, REGISTERS, STATUS_WORDS, split_component

# ---- per-kind Taichi snippets ---------------------------------------------------------------
# Names in scope: s, r (sim, robot), tid, seed, tick, node, st (status), a = arg[tid, node] (W, V1, V2,
# N/key/component bits), k = num[tid, node] (constant, cos, sin), and the operand registers already read:
# w = reg a[0], v = reg a[1], u = reg a[2] (whole registers; maddc picks components by the bits of
# a[3]). A writing snippet sets `out` and `wr = 1` (register `widx`, default a[0]); the one shared
# write_reg after the dispatch keeps the kernel small.
LEAF: dict[str, str] = {
    "movcv": "out = vec2(k[0] * k[1], k[0] * k[2])\nwr = 1\nst = SUCCESS",
    "movv": "out = v\nwr = 1\nst = SUCCESS",
    "mulas": "out = vec2(w[0] + k[0] * v[0], w[1] + k[0] * v[1])\nwr = 1\nst = SUCCESS",
    "rotav": "out = vec2(k[1] * v[0] - k[2] * v[1], k[2] * v[0] + k[1] * v[1])\nwr = 1\nst = SUCCESS",
    "addv": "out = vec2(v[0] + u[0], v[1] + u[1])\nwr = 1\nst = SUCCESS",
    "maddc": (
        "mc = a[3]\ns1 = v[0]\nif (mc & 2) != 0:\n    s1 = v[1]\n"
        "s2 = u[0]\nif (mc & 4) != 0:\n    s2 = u[1]\n"
        "mx = s1 + k[0] * s2\n"
        "if (mc & 1) != 0:\n    out = vec2(w[0], mx)\nelse:\n    out = vec2(mx, w[1])\n"
        "wr = 1\nst = SUCCESS"
    ),
    "ifanglt": (
        "st = FAILURE\n"
        "if not (v[0] == 0.0 and v[1] == 0.0):\n    if angle_deg(v[0], v[1]) < k[0]:\n        st = SUCCESS"
    ),
    "iflenlt": "st = FAILURE\nif norm(v[0], v[1]) < k[0]:\n    st = SUCCESS",
    "ifprob": (
        "p = clamp(k[0] * norm(v[0], v[1]), 0.0, 1.0)\nst = FAILURE\n"
        "if node_rand(s, r, seed, tick, a[3]) < p:\n    st = SUCCESS"
    ),
    "prob": "st = FAILURE\nif node_rand(s, r, seed, tick, a[3]) < k[0]:\n    st = SUCCESS",
    "bfront": "b = sens[s, r, 0]\nst = FAILURE\nif b[1] == 0.0 and b[0] > 0.0:\n    st = SUCCESS",
    "bleft": "st = FAILURE\nif (blue[s, r] & 1) != 0:\n    st = SUCCESS",
    "bright": "st = FAILURE\nif (blue[s, r] & 4) != 0:\n    st = SUCCESS",
    "avoiding": (
        "st = FAILURE\nif max_prox(s, r) > AVOID_THRESHOLD:\n    b = sens[s, r, 3]\n"
        "    out = vec2(-b[0], -b[1])\n    widx = 0\n    wr = 1\n    st = RUNNING"
    ),
    "success": "st = SUCCESS",
    "failure": "st = FAILURE",
    "running": "st = RUNNING",
}

_FIRST = "node = code[tid, node][2]"
_RESUME = "m = mem[s, r, slot[tid, node]]\nnode = code[tid, node][2]\nif m > 0:\n    node = m"
DOWN: dict[str, str] = {
    "seq": _FIRST,
    "sel": _FIRST,
    "seqm": _RESUME,
    "selm": _RESUME,
    "invert": _FIRST,
    "successd": _FIRST,
    "failured": _FIRST,
    "repeat": _FIRST,
}


def _go_on(op: str) -> str:
    """A composite without memory: on to the next child while they return its completing status."""
    go_on = STATUS_WORDS[NODES[op].stop_and_done[1]]
    return f"if st == {go_on} and nxt >= 0:\n    node = nxt\n    down = 1"


def _memory_up(op: str) -> str:
    stop, done = (STATUS_WORDS[s] for s in NODES[op].stop_and_done)
    return (
        "m = slot[tid, p]\n"
        "if st == RUNNING:\n    mem[s, r, m] = child\n"
        f"elif st == {stop}:\n    mem[s, r, m] = 0\n"
        "elif nxt >= 0:\n    node = nxt\n    down = 1\n"
        f"else:\n    mem[s, r, m] = 0\n    st = {done}"
    )


# Names in scope: child (the finished node), p (its parent, now `node`), nxt (child's next sibling), st.
UP: dict[str, str] = {
    "seq": _go_on("seq"),
    "sel": _go_on("sel"),
    "seqm": _memory_up("seqm"),
    "selm": _memory_up("selm"),
    "invert": "if st == SUCCESS:\n    st = FAILURE\nelif st == FAILURE:\n    st = SUCCESS",
    "successd": "if st == FAILURE:\n    st = SUCCESS",
    "failured": "if st == SUCCESS:\n    st = FAILURE",
    "repeat": (
        "m = slot[tid, p]\n"
        "if st == FAILURE:\n    mem[s, r, m] = 0\n"
        "elif st == SUCCESS:\n    done = mem[s, r, m] + 1\n"
        "    if done >= arg[tid, p][3]:\n        mem[s, r, m] = 0\n"
        "    else:\n        mem[s, r, m] = done\n        st = RUNNING"
    ),
}


def _indent(text: str, n: int) -> str:
    pad = " " * n
    return "\n".join(pad + line for line in text.splitlines())


def _dispatch(table: dict[str, str], indent: int) -> str:
    """Flat ``if op == OPCODE:`` blocks (no elif chain: the frontend recurses on elif)."""
    parts = []
    for name, body in table.items():
        parts.append(" " * indent + f"if op == {NODES[name].opcode}:  # {name}\n" + _indent(body, indent + 4))
    return "\n".join(parts)


def covered_kinds() -> set[str]:
    """Node kinds with a snippet (a test checks this equals the node table)."""
    inner = set(DOWN) & set(UP)
    return set(LEAF) | inner


def interpreter_source() -> str:
    """The generated CONTROLLER block: ``tick_tree`` walking the bytecode fields."""
    missing = set(NODES) - covered_kinds()
    if missing:
        raise BtlangError(f"bytecode backend lacks snippets for: {', '.join(sorted(missing))}")
    inner_ops = " or ".join(f"op == {NODES[n].opcode}" for n in DOWN)
    return f'''@ti.func
def tick_tree(s, r, tid, seed, tick):
    """Tick robot r's tree `tid` once (bytecode walker generated from the node table)."""
    node = 0
    down = 1
    st = FAILURE
    while True:
        op = code[tid, node][0]
        if down == 1:
            if ti.static(COUNT_TICKS):
                counts[tid, node] += 1
            if {inner_ops}:
{_dispatch(DOWN, 16)}
            else:
                a = arg[tid, node]
                k = num[tid, node]
                w = read_reg(s, r, a[0])
                v = read_reg(s, r, a[1])
                u = read_reg(s, r, a[2])
                out = vec2(0.0, 0.0)
                wr = 0
                widx = a[0]
{_dispatch(LEAF, 16)}
                if wr == 1:
                    write_reg(s, r, widx, out[0], out[1], node)
                down = 0
        else:
            if node == 0:
                break
            child = node
            cell = code[tid, child]
            p = cell[1]
            nxt = cell[3]
            node = p
            op = code[tid, p][0]
{_dispatch(UP, 12)}
    return st
'''


# ---- host side: flattening ------------------------------------------------------------------
@dataclass
class Bytecode:
    """Arrays for the fields ``code``, ``arg``, ``num``, ``slot`` (one row per tree)."""

    code: np.ndarray  # int32 [T, L, 4]
    arg: np.ndarray  # int32 [T, L, 4]
    num: np.ndarray  # float32 [T, L, 3]
    slot: np.ndarray  # int32 [T, L]


@dataclass(frozen=True)
class _KindPlan:
    """What encoding needs to know of a node kind, read once from the node table."""

    opcode: int
    memory: bool
    writes: bool
    stochastic: bool
    has_registers: bool  # a W, V, X or S operand


@cache
def _plan(op: str) -> _KindPlan:
    kind = NODES[op]
    return _KindPlan(kind.opcode, kind.memory, kind.writes, kind.stochastic,
                     any(c in COMPONENT_KINDS or c in ("W", "V") for c in kind.params))


def _encode(
    tree: Node, max_nodes: int, max_mem: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One tree's rows: nodes in preorder, each naming its parent, first child and next
    sibling by preorder index (-1: none)."""
    n = node_count(tree)
    if n > max_nodes:
        raise BtlangError(f"tree has {n} nodes; the simulator holds at most {max_nodes} (Limits.max_nodes)")
    code = [[0, -1, -1, -1] for _ in range(n)]
    arg = [[0, 0, 0, 0] for _ in range(n)]
    num: list[list] = [[0.0, 0.0, 0.0] for _ in range(n)]  # float32 values, converted once
    slot = [0] * n
    n_mem = 0
    stack: list[tuple[Node, int]] = [(tree, 0)]
    while stack:
        node, i = stack.pop()
        plan = _plan(node.op)
        row = code[i]
        row[0] = plan.opcode
        kids = node.children
        if kids:
            at = i + 1  # preorder: a child follows its elder siblings' whole subtrees
            row[2] = at
            placed = []
            for c in kids:
                code[at][1] = i
                placed.append((c, at))
                at += node_count(c)
            for (_, elder), (_, younger) in zip(placed, placed[1:], strict=False):
                code[elder][3] = younger  # the last child keeps -1
            stack.extend(reversed(placed))
        if plan.memory:
            slot[i] = n_mem
            n_mem += 1
        if len(kids) == len(node.args) and not plan.stochastic:
            continue
        a = arg[i]
        if plan.has_registers:
            regs, comps = _register_operands(node)
            if plan.writes:
                a[0] = regs.pop(0)
            for j, reg in enumerate(regs):
                a[1 + j] = reg
            if comps is not None:
                a[3] = comps
        nums = [p for p in node.args if not isinstance(p, (str, Node))]
        if node.op == "repeat":
            a[3] = int(nums[0])
        elif plan.stochastic:
            a[3] = node.key or 0
        if node.op in ("movcv", "rotav"):
            angle = nums[-1]
            num[i][0] = np.float32(nums[0]) if node.op == "movcv" else 0.0
            num[i][1], num[i][2] = fm.cos_sin_deg(angle)
        elif nums and node.op != "repeat":
            num[i][0] = np.float32(nums[0])
    if n_mem > max_mem:
        raise BtlangError(f"tree has {n_mem} memory nodes; the simulator holds at most {max_mem}")
    return (np.array(code, np.int32), np.array(arg, np.int32), np.array(num, np.float32),
            np.array(slot, np.int32))


def _register_operands(node: Node) -> tuple[list[int], int | None]:
    """The register index of each register or component operand, in signature order, and
    the component bits (bit j: operand j is a y component), or None without components."""
    regs: list[int] = []
    bits = 0
    has_components = False
    for code, p in zip(node.kind.params, node.params, strict=True):
        if code in COMPONENT_KINDS:
            reg, comp = split_component(p)
            bits |= comp << len(regs)
            regs.append(REGISTERS[reg].index)
            has_components = True
        elif code in ("W", "V"):
            regs.append(REGISTERS[p].index)
    return regs, (bits if has_components else None)


_CACHE: dict[tuple[Node, int, int], tuple] = {}


def flatten_population(trees: list[Node], max_nodes: int, max_mem: int) -> Bytecode:
    """All trees as bytecode rows padded to ``max_nodes`` columns."""
    t = len(trees)
    out = Bytecode(
        code=np.zeros((t, max_nodes, 4), np.int32),
        arg=np.zeros((t, max_nodes, 4), np.int32),
        num=np.zeros((t, max_nodes, 3), np.float32),
        slot=np.zeros((t, max_nodes), np.int32),
    )
    for row, tree in enumerate(trees):
        key = (tree, max_nodes, max_mem)
        enc = _CACHE.get(key)
        if enc is None:
            enc = _encode(tree, max_nodes, max_mem)
            if len(_CACHE) > 20000:
                _CACHE.clear()
            _CACHE[key] = enc
        n = len(enc[3])
        out.code[row, :n], out.arg[row, :n], out.num[row, :n], out.slot[row, :n] = enc
    return out
