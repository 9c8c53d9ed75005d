"""A reduced tree as a piecewise control law (``btc explain``, docs/explain.md).

``explain_tree`` reduces the tree (``btlang.reducer``), then evaluates it symbolically: it walks
every path a tick can take from the root, forking at each query (and at ``avoiding``) on whether
it succeeds, and collects along the path the conditions (``Condition``: a predicate over the
tick's inputs that held or failed) and the register writes (``btlang.explainer.expr`` expressions
over the sensor components, the registers at the start of the tick and the constants). A
*behaviour* is one path: the conditions under which it is taken, what it leaves in ``vgoal`` and
``vscr``, the root status and the acting node (the last node writing ``vgoal``).

History is not hidden. Registers persist, so a formula may read ``prev.vgoal``. A memory node
(``seqm``, ``selm``, ``repeat``) makes the law a state machine: the path forks on the node's
memory at the start of the tick (``Behaviour.state``) and records its memory after it
(``Behaviour.next_state``). Random draws (``prob``, ``ifprob``) are inputs too: the tick's
number for the node's key, ``u3``. So the law is exact, never approximate; a tree whose law
has more than ``MAX_CASES`` behaviours is refused with ``NotExact``.

Parameters: the tree's numbers (kinds K, A, P; ``repeat`` counts are structure) are named A, B,
C, ... in preorder (``btc show``'s order, then argument order). A file may name its numbers in
its comments, as ``LETTER = NUMBER`` (``examples/806768.bt`` names A-D after the paper's
Table 3): such a name is used where its number equals exactly one of the tree's numbers and
neither the letter nor the number is named twice; the others take the free letters in preorder.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from btlang import f32math as fm
from btlang.ast import Node, flatten
from btlang.config import DEFAULT_CONTROLLER, ControllerConfig
from btlang.errors import BtlangError
from btlang.explainer import expr as ex
from btlang.explainer.expr import Expr
from btlang.nodes import COMPONENTS, FAILURE, REGISTERS, RUNNING, SUCCESS, WRITABLE, components_of
from btlang.reducer.driver import reduce_tree

f32 = np.float32
MAX_CASES = 256
WRITABLE_COMPONENTS = tuple(c for r in WRITABLE for c in components_of(r))
PARAM_KINDS = ("K", "A", "P")


class NotExact(BtlangError):
    """The tree's law cannot be stated exactly (too many cases, or a node without a symbolic
    meaning)."""


@dataclass(frozen=True)
class Pred:
    """A test a tick makes on its inputs. ``args``: the tested vector's components (x, y) where
    there is one, then the threshold; ``key``: the randomness key of prob/ifprob."""

    kind: str  # avoid, bfront, bleft, bright, ifanglt, iflenlt, prob, ifprob
    args: tuple[Expr, ...] = ()
    key: int = 0

    @property
    def static(self) -> bool:
        """Decided by constants alone (no sensor, register or random input)."""
        return self.kind in ("ifanglt", "iflenlt") and all(_constant(a) for a in self.args)


def _constant(e: Expr) -> bool:
    return e.op == ex.CONST or (e.op not in (ex.SENSOR, ex.PREV) and all(_constant(a) for a in e.args))


@dataclass(frozen=True)
class Inputs:
    """One tick's inputs to the law: components (``vblue.y``, ``prev.vgoal.x``), the eight IR
    readings, the camera thirds, and the random draw of each key."""

    values: Mapping[str, np.float32]
    prox: tuple[np.float32, ...] = (f32(0.0),) * 8
    blue: tuple[bool, bool, bool] = (False, False, False)
    draws: Mapping[int, np.float32] = field(default_factory=dict)


def holds(p: Pred, inp: Inputs) -> bool:
    """Whether the predicate holds, computed as the reference interpreter computes it."""
    k = p.kind
    if k == "avoid":
        return bool(max(inp.prox) > ex.evaluate(p.args[0], inp.values))
    if k == "bfront":
        bx, by = inp.values["vblue.x"], inp.values["vblue.y"]
        return bool(by == 0 and bx > 0)
    if k == "bleft":
        return inp.blue[0]
    if k == "bright":
        return inp.blue[2]
    if k == "prob":
        return bool(inp.draws[p.key] < ex.evaluate(p.args[0], inp.values))
    vx, vy, t = (ex.evaluate(a, inp.values) for a in p.args)
    if k == "ifanglt":
        if vx == 0 and vy == 0:
            return False
        return bool(fm.angle_deg(vx, vy) < t)
    if k == "iflenlt":
        return bool(fm.norm(vx, vy) < t)
    if k == "ifprob":
        prob = fm.clamp(f32(t * fm.norm(vx, vy)), f32(0.0), f32(1.0))
        return bool(inp.draws[p.key] < prob)
    raise ValueError(f"unknown predicate {k!r}")


@dataclass(frozen=True)
class Condition:
    pred: Pred
    holds: bool
    node: int  # preorder index of the node that tests it


@dataclass(frozen=True)
class Behaviour:
    name: str  # B0, B1, ...
    label: str  # "avoid" for the fixed prefix's avoiding, else ""
    acting: int  # preorder index of the last node writing vgoal, -1 if none does
    status: int  # the root status
    conditions: tuple[Condition, ...]
    state: tuple[tuple[int, int], ...]  # (memory node, its memory at the start of the tick)
    next_state: tuple[tuple[int, int], ...]  # (memory node, its memory after the tick)
    writes: Mapping[str, Expr]  # every writable component ("vgoal.x") after the tick


@dataclass(frozen=True)
class Parameter:
    """One of the tree's numbers; every node argument holding that number (of that kind) shares it."""

    name: str
    value: float  # as written in the tree
    kind: str  # K, A or P
    uses: tuple[tuple[int, int], ...]  # (preorder index, argument position), in preorder
    named_by: str  # "comment" or "preorder"

    @property
    def node(self) -> int:
        return self.uses[0][0]


@dataclass(frozen=True)
class Law:
    original: Node  # the tree as given
    tree: Node  # the reduced tree the law states (node numbers are its preorder indices)
    parameters: tuple[Parameter, ...]
    behaviours: tuple[Behaviour, ...]
    memory_nodes: tuple[int, ...]  # preorder indices of seqm, selm, repeat
    keys: tuple[int, ...]  # randomness keys the law draws

    @property
    def reduced(self) -> bool:
        return self.tree != self.original


# -- parameter names ---------------------------------------------------------------------

_NAME_RE = re.compile(r"(?<![A-Za-z0-9_.])([A-Z])\s*=\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)")
_COMMENT_RE = re.compile(r";[^\n]*")


def comment_names(source: str) -> dict[str, float]:
    """``LETTER = NUMBER`` pairs in a file's comments; a letter given two values is dropped."""
    found: dict[str, set[float]] = {}
    for c in _COMMENT_RE.finditer(source):
        for m in _NAME_RE.finditer(c.group()):
            found.setdefault(m.group(1), set()).add(float(m.group(2)))
    return {k: next(iter(v)) for k, v in found.items() if len(v) == 1}


def letters(i: int) -> str:
    """A, B, ..., Z, AA, AB, ..."""
    s = ""
    i += 1
    while i:
        i, r = divmod(i - 1, 26)
        s = chr(65 + r) + s
    return s


def name_parameters(tree: Node, given: Mapping[str, float] | None = None) -> tuple[Parameter, ...]:
    """The tree's numbers of kinds K, A and P, one parameter per distinct (kind, value), in preorder
    of first use; ``given`` names (from comments) are used where they pick out exactly one."""
    uses: dict[tuple[str, float], list[tuple[int, int]]] = {}
    for f in flatten(tree):
        for j, (code, v) in enumerate(zip(f.node.kind.params, f.node.params, strict=True)):
            if code in PARAM_KINDS:
                uses.setdefault((code, float(v)), []).append((f.index, j))
    by_value: dict[float, list[str]] = {}
    for letter, v in (given or {}).items():
        by_value.setdefault(v, []).append(letter)
    names: dict[tuple[str, float], tuple[str, str]] = {}
    for code, v in uses:
        holders = [k for k in uses if k[1] == v]
        named = by_value.get(v, [])
        if len(holders) == 1 and len(named) == 1:
            names[(code, v)] = (named[0], "comment")
    used = {n for n, _ in names.values()}
    counter = 0
    out = []
    for slot, where in uses.items():
        if slot not in names:
            while letters(counter) in used:
                counter += 1
            names[slot] = (letters(counter), "preorder")
            used.add(letters(counter))
        name, how = names[slot]
        out.append(Parameter(name, slot[1], slot[0], tuple(where), how))
    return tuple(out)


# -- symbolic evaluation ----------------------------------------------------------------


@dataclass
class _Path:
    regs: dict[str, Expr]
    conds: tuple[Condition, ...] = ()
    state: tuple[tuple[int, int], ...] = ()
    mem: dict[int, int] = field(default_factory=dict)
    acting: int = -1

    def copy(self) -> _Path:
        return _Path(dict(self.regs), self.conds, self.state, dict(self.mem), self.acting)

    def decided(self, p: Pred) -> bool | None:
        for c in self.conds:
            if c.pred == p:
                return c.holds
        return None


Outcomes = list[tuple[int, _Path]]


class _Explainer:
    def __init__(self, tree: Node, params: tuple[Parameter, ...], config: ControllerConfig):
        self.flat = flatten(tree)
        self.params = {use: p for p in params for use in p.uses}
        self.threshold = ex.number(config.avoid_threshold)
        self.paths = 0

    def _grow(self, n: int) -> None:
        self.paths += n
        if self.paths > MAX_CASES * 8:
            raise NotExact(f"the law has more than {MAX_CASES} cases: too many to state exactly")

    def const(self, i: int, j: int, fn: str = "") -> Expr:
        p = self.params[(i, j)]
        return ex.param(p.name, p.value, fn)

    def read(self, path: _Path, reg: str) -> tuple[Expr, Expr]:
        r = REGISTERS[reg]
        if r.writable:
            x, y = components_of(reg)
            return path.regs[x], path.regs[y]
        if r.value is not None:
            return ex.number(r.value[0]), ex.number(r.value[1])
        x, y = components_of(reg)
        return ex.sensor(x), ex.sensor(y)

    def read_component(self, path: _Path, name: str) -> Expr:
        reg, i = name.split(".")
        return self.read(path, reg)[COMPONENTS.index(i)]

    def write(self, path: _Path, reg: str, i: int, v: tuple[Expr, Expr]) -> None:
        x, y = components_of(reg)
        path.regs[x], path.regs[y] = ex.sat(v[0]), ex.sat(v[1])
        if reg == "vgoal":
            path.acting = i

    def test(self, path: _Path, p: Pred, i: int) -> list[tuple[bool, _Path]]:
        known = path.decided(p)
        if known is None and p.static:
            known = holds(p, Inputs({}))
        if known is not None:
            return [(known, path)]
        self._grow(1)
        out = []
        for h in (True, False):
            q = path.copy()
            q.conds = path.conds + (Condition(p, h, i),)
            out.append((h, q))
        return out

    def run(self, root_regs: dict[str, Expr]) -> Outcomes:
        return self.tick(0, _Path(root_regs))

    def children_from(self, i: int, kids: tuple[int, ...], k: int, path: _Path, stop: int, done: int,
                      memory: bool) -> Outcomes:
        if k == len(kids):
            if memory:
                path.mem[i] = 0
            return [(done, path)]
        out: Outcomes = []
        for s, q in self.tick(kids[k], path):
            if s == RUNNING:
                if memory:
                    q.mem[i] = k
                out.append((s, q))
            elif s == stop:
                if memory:
                    q.mem[i] = 0
                out.append((s, q))
            else:
                out.extend(self.children_from(i, kids, k + 1, q, stop, done, memory))
        return out

    def tick(self, i: int, path: _Path) -> Outcomes:
        fn = self.flat[i]
        n = fn.node
        op = n.op
        a = n.args
        if op in ("seq", "sel"):
            stop, done = n.kind.stop_and_done
            return self.children_from(i, fn.children, 0, path, stop, done, False)
        if op in ("seqm", "selm"):
            stop, done = n.kind.stop_and_done
            out: Outcomes = []
            self._grow(len(fn.children))
            for j in range(len(fn.children)):
                q = path.copy()
                q.state = path.state + ((i, j),)
                out.extend(self.children_from(i, fn.children, j, q, stop, done, True))
            return out
        if op in ("invert", "successd", "failured"):
            table = {"invert": {SUCCESS: FAILURE, FAILURE: SUCCESS},
                     "successd": {FAILURE: SUCCESS}, "failured": {SUCCESS: FAILURE}}[op]
            return [(table.get(s, s), q) for s, q in self.tick(fn.children[0], path)]
        if op == "repeat":
            count = int(a[0])
            out = []
            self._grow(count)
            for c in range(count):
                q0 = path.copy()
                q0.state = path.state + ((i, c),)
                for s, q in self.tick(fn.children[0], q0):
                    if s == FAILURE:
                        q.mem[i] = 0
                        out.append((FAILURE, q))
                    elif s == RUNNING:
                        q.mem[i] = c
                        out.append((RUNNING, q))
                    elif c + 1 >= count:
                        q.mem[i] = 0
                        out.append((SUCCESS, q))
                    else:
                        q.mem[i] = c + 1
                        out.append((RUNNING, q))
            return out
        path = path.copy()
        if op == "movcv":
            k = self.const(i, 1)
            cos_a, sin_a = self.const(i, 2, "cos"), self.const(i, 2, "sin")
            self.write(path, a[0], i, (ex.mul(k, cos_a), ex.mul(k, sin_a)))
            return [(SUCCESS, path)]
        if op == "movv":
            self.write(path, a[0], i, self.read(path, a[1]))
            return [(SUCCESS, path)]
        if op == "mulas":
            w = self.read(path, a[0])
            v = self.read(path, a[1])
            k = self.const(i, 2)
            self.write(path, a[0], i, (ex.add(w[0], ex.mul(k, v[0])), ex.add(w[1], ex.mul(k, v[1]))))
            return [(SUCCESS, path)]
        if op == "rotav":
            v = self.read(path, a[1])
            cos_a, sin_a = self.const(i, 2, "cos"), self.const(i, 2, "sin")
            x = ex.sub(ex.mul(cos_a, v[0]), ex.mul(sin_a, v[1]))
            y = ex.add(ex.mul(sin_a, v[0]), ex.mul(cos_a, v[1]))
            self.write(path, a[0], i, (x, y))
            return [(SUCCESS, path)]
        if op == "addv":
            v1 = self.read(path, a[1])
            v2 = self.read(path, a[2])
            self.write(path, a[0], i, (ex.add(v1[0], v2[0]), ex.add(v1[1], v2[1])))
            return [(SUCCESS, path)]
        if op == "maddc":
            s1 = self.read_component(path, a[1])
            s2 = self.read_component(path, a[2])
            path.regs[a[0]] = ex.sat(ex.add(s1, ex.mul(self.const(i, 3), s2)))
            if a[0].startswith("vgoal."):
                path.acting = i
            return [(SUCCESS, path)]
        if op in ("ifanglt", "iflenlt", "ifprob"):
            v = self.read(path, a[0])
            p = Pred(op, (v[0], v[1], self.const(i, 1)), n.key or 0)
            return [(SUCCESS if h else FAILURE, q) for h, q in self.test(path, p, i)]
        if op == "prob":
            pr = float(a[0])
            if pr <= 0.0 or pr >= 1.0:  # the draw is in [0, 1): u < 0 never holds, u < 1 always
                return [(SUCCESS if pr >= 1.0 else FAILURE, path)]
            p = Pred("prob", (self.const(i, 0),), n.key or 0)
            return [(SUCCESS if h else FAILURE, q) for h, q in self.test(path, p, i)]
        if op in ("bfront", "bleft", "bright"):
            return [(SUCCESS if h else FAILURE, q) for h, q in self.test(path, Pred(op), i)]
        if op == "avoiding":
            out = []
            for h, q in self.test(path, Pred("avoid", (self.threshold,)), i):
                if h:
                    px, py = ex.sensor("vprox.x"), ex.sensor("vprox.y")
                    self.write(q, "vgoal", i, (ex.neg(px), ex.neg(py)))
                    out.append((RUNNING, q))
                else:
                    out.append((FAILURE, q))
            return out
        if op == "success":
            return [(SUCCESS, path)]
        if op == "failure":
            return [(FAILURE, path)]
        if op == "running":
            return [(RUNNING, path)]
        raise NotExact(f"node {i + 1} ({op}) has no symbolic meaning in btc explain")


def explain_tree(
    tree: Node,
    names: Mapping[str, float] | None = None,
    config: ControllerConfig = DEFAULT_CONTROLLER,
    reduce: bool = True,
) -> Law:
    """The law of ``tree`` (the full tree, prefix included), reduced first unless ``reduce`` is
    false; ``names`` are parameter names from the file's comments (``comment_names``)."""
    reduced = reduce_tree(tree).tree if reduce else tree
    params = name_parameters(reduced, names)
    e = _Explainer(reduced, params, config)
    outcomes = e.run({c: ex.prev(c) for c in WRITABLE_COMPONENTS})
    if len(outcomes) > MAX_CASES:
        raise NotExact(f"the law has {len(outcomes)} cases, more than {MAX_CASES}: too many to state exactly")
    # the fixed prefix, also when the reducer has merged the evolved selector into it
    prefix = reduced.op == "sel" and reduced.children[0] == Node("avoiding")
    memory_nodes = tuple(f.index for f in e.flat if f.node.kind.memory)
    behaviours = []
    number = 1
    for status, p in outcomes:
        avoid = prefix and p.acting == 1
        name = "B0" if avoid else f"B{number}"
        number += 0 if avoid else 1
        nxt = tuple(sorted(p.mem.items()))
        behaviours.append(Behaviour(name, "avoid" if avoid else "", p.acting, status, p.conds,
                                    tuple(sorted(p.state)), nxt, dict(p.regs)))
    keys = tuple(sorted({c.pred.key for b in behaviours for c in b.conditions if c.pred.kind in
                         ("prob", "ifprob")}))
    return Law(tree, reduced, params, tuple(behaviours), memory_nodes, keys)


def mutated(law: Law, name: str, value: float) -> Law:
    """The same law with parameter ``name`` set to ``value`` in every formula and condition (not
    in the tree): a wrong law, for showing that ``check`` catches one."""

    def fix(c: Expr) -> Expr:
        return ex.param(name, value, c.fn) if c.name == name else c

    def fix_pred(p: Pred) -> Pred:
        return Pred(p.kind, tuple(ex.transform_consts(a, fix) for a in p.args), p.key)

    bs = []
    for b in law.behaviours:
        conds = tuple(Condition(fix_pred(c.pred), c.holds, c.node) for c in b.conditions)
        writes = {k: ex.transform_consts(v, fix) for k, v in b.writes.items()}
        bs.append(Behaviour(b.name, b.label, b.acting, b.status, conds, b.state, b.next_state, writes))
    return Law(law.original, law.tree, law.parameters, tuple(bs), law.memory_nodes, law.keys)
