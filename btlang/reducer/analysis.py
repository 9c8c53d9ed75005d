"""Static analyses of behaviour trees, used by the reducer's guards (analysis stage).

Every answer is a sound over-approximation under the contract (docs/language.md):

- ``statuses(t)``: the statuses ``t`` can return on some tick, in some state;
- ``writes(t)`` / ``reads(t)``: the registers ``t`` may write / read (a node
  that writes or reads one component, ``maddc``, counts for the whole register);
- ``has_memory(t)`` / ``is_stochastic(t)``: whether ``t`` holds a memory node
  (``seqm``, ``selm``, ``repeat``) / a probabilistic node;
- ``TreeFacts``: whole-tree facts, per register *component* (``vgoal.x``): the
  components some node may write, and the live ones, whose value can reach an
  observer (the motor law or a query's status). Component precision matters for
  ``maddc``: a write to ``vgoal.x`` leaves ``vgoal.y`` as it was.

A subtree's only observable effects are its status and its register writes;
its memory is private to it, and its random draws are counter-based (keyed by
the node's own key), so drawing or not drawing never shifts another node's
numbers. All answers are cached by value (trees are immutable and hashable).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from btlang.ast import Node, iter_preorder
from btlang.nodes import FAILURE, NODES, QUERY, RUNNING, SUCCESS, components_of

S, F, R = SUCCESS, FAILURE, RUNNING
f32 = np.float32
F32_TINY = 2.0**-126  # the smallest normal float32
ALL = frozenset((S, F, R))
CACHE_SIZE = 1 << 16

# From the node table: actions that write their first argument (W := f(reads), or one component
# X := f(reads)), those that write one component, queries that read a register, memory nodes, and
# the status that ends each composite early / that it returns when every child let it go on.
WRITE_ACTIONS = frozenset(k.name for k in NODES.values() if k.writes)
COMPONENT_ACTIONS = frozenset(k.name for k in NODES.values() if "X" in k.signature)
QUERIES_READING = frozenset(k.name for k in NODES.values() if k.group == QUERY and k.read_positions())
MEMORY_NODES = frozenset(k.name for k in NODES.values() if k.memory)
_STOP = {k.name: k.stop_and_done[0] for k in NODES.values() if k.stops_on is not None}
_DONE = {k.name: k.stop_and_done[1] for k in NODES.values() if k.stops_on is not None}


def register_of(name: str) -> str:
    """The register of a register or component argument: ``vgoal.x`` -> ``vgoal``."""
    return name.partition(".")[0]


def target(n: Node) -> str:
    """The register a write action writes (all of it, or one component)."""
    return register_of(n.args[0])


def action_reads(n: Node) -> tuple[str, ...]:
    """Registers a write action reads: its V and S arguments (for ``mulas`` its own target too)."""
    kind = n.kind
    regs = tuple(register_of(n.args[i]) for i in kind.read_positions())
    return (target(n), *regs) if kind.reads_target else regs


def node_writes(n: Node) -> frozenset[str]:
    """Registers this node itself (not its children) may write."""
    if n.op in WRITE_ACTIONS:
        return frozenset((target(n),))
    return frozenset(n.kind.fixed_writes)


def node_reads(n: Node) -> frozenset[str]:
    """Registers this node itself may read (sensor reads of avoiding/b* excluded)."""
    if n.op in WRITE_ACTIONS:
        return frozenset(action_reads(n))
    if n.op in QUERIES_READING:
        return frozenset(register_of(n.args[i]) for i in n.kind.read_positions())
    return frozenset()


def written_components(n: Node) -> frozenset[str]:
    """Register components this node itself may write (``vgoal.x``, ...)."""
    if n.op in COMPONENT_ACTIONS:
        return frozenset((n.args[0],))
    return frozenset(c for r in node_writes(n) for c in components_of(r))


def component_sources(n: Node) -> frozenset[str]:
    """Components whose values a write action's result depends on (for a whole-vector
    action every component of every register it reads: an over-approximation)."""
    if n.op in COMPONENT_ACTIONS:
        return frozenset(n.args[i] for i in n.kind.read_positions())
    return frozenset(c for r in action_reads(n) for c in components_of(r))


@lru_cache(maxsize=CACHE_SIZE)
def writes(t: Node) -> frozenset[str]:
    out = node_writes(t)
    for c in t.children:
        out = out | writes(c)
    return out


@lru_cache(maxsize=CACHE_SIZE)
def reads(t: Node) -> frozenset[str]:
    out = node_reads(t)
    for c in t.children:
        out = out | reads(c)
    return out


@lru_cache(maxsize=CACHE_SIZE)
def has_memory(t: Node) -> bool:
    return t.op in MEMORY_NODES or any(has_memory(c) for c in t.children)


@lru_cache(maxsize=CACHE_SIZE)
def is_stochastic(t: Node) -> bool:
    return t.kind.stochastic or any(is_stochastic(c) for c in t.children)


def is_pure(t: Node) -> bool:
    """No register writes: the subtree's only observable is its status."""
    return not writes(t)


def is_functional(t: Node) -> bool:
    """No writes and no memory: within one tick, a function of the sensors, the
    registers and the tick's random numbers, so ticking it twice in a row gives
    the same status twice."""
    return not writes(t) and not has_memory(t)


def _chain(op: str, kids: tuple[frozenset[int], ...], start: int) -> tuple[set[int], set[int]]:
    """Statuses a composite can return when it starts at child ``start``, and
    the child indices it can reach on the way."""
    stop = _STOP[op]
    out: set[int] = set()
    reached: set[int] = set()
    for j in range(start, len(kids)):
        reached.add(j)
        s = kids[j]
        out |= s & {stop, R}
        if s.isdisjoint({S, F} - {stop}):  # the child never lets the composite go on
            return out, reached
    out.add(_DONE[op])
    return out, reached


@lru_cache(maxsize=CACHE_SIZE)
def statuses(t: Node) -> frozenset[int]:
    """The statuses ``t`` may return (over-approximation)."""
    op, kind = t.op, t.kind
    if kind.returns and kind.group != QUERY:  # constants and actions: what their row says
        return frozenset(kind.returns)
    # Queries: their row's statuses, narrowed where the parameters decide the answer.
    # Parameters are compared as the interpreters compare them, rounded to float32
    # (float32(1e-50) is 0, float32(1.00000001) is 1). A positive parameter below the
    # smallest normal float32 may be subnormal, and whether it then counts as 0 depends on
    # the FPU's flush-to-zero mode (Taichi sets it): no single status is claimed for it.
    if op == "prob":
        p = t.args[0]
        if p <= 0:
            return frozenset((F,))  # rand01 >= 0 is never < 0
        if f32(p) >= 1:
            return frozenset((S,))  # rand01 <= 1 - 2**-24 is always < 1
        return frozenset((S, F))
    if op == "ifprob":
        v, k = t.args
        if k <= 0 or v == "vzero":
            return frozenset((F,))  # probability clamp(k*|v|) is 0
        if v == "vfwd" and f32(k) >= 1:
            return frozenset((S,))  # |vfwd| = 1 exactly: probability clamp(k) = 1
        return frozenset((S, F))
    if op == "iflenlt":
        v, k = t.args
        if k <= 0:
            return frozenset((F,))  # |v| >= 0
        if v == "vzero" and k >= F32_TINY:
            return frozenset((S,))  # |vzero| = 0 < float32(k)
        if v == "vfwd":  # |vfwd| = sqrt(1*1 + 0*0) = 1 exactly
            return frozenset((S,) if f32(k) > 1 else (F,))
        return frozenset((S, F))
    if op == "ifanglt":
        v, a = t.args
        if v == "vzero" or f32(a) <= -180:
            return frozenset((F,))  # float32 angles lie in [-180, 180]
        if v == "vfwd" and (a <= 0 or a >= F32_TINY):  # angle(vfwd) = atan2(0, 1) = 0 exactly
            return frozenset((S,) if a > 0 else (F,))
        return frozenset((S, F))
    if kind.returns:
        return frozenset(kind.returns)
    kids = tuple(statuses(c) for c in t.children)
    if op == "invert":
        swap = {S: F, F: S, R: R}
        return frozenset(swap[s] for s in kids[0])
    if op == "successd":
        return frozenset(S if s == F else s for s in kids[0])
    if op == "failured":
        return frozenset(F if s == S else s for s in kids[0])
    if op == "repeat":
        s = kids[0]
        counted = {S} if t.args[0] == 1 else {S, R}
        return frozenset((s & {F, R}) | (counted if S in s else set()))
    if op in ("seq", "sel"):
        return frozenset(_chain(op, kids, 0)[0])
    if op in ("seqm", "selm"):
        out: set[int] = set()
        starts = {0}
        done: set[int] = set()
        while starts - done:
            j = min(starts - done)
            done.add(j)
            st, reached = _chain(op, kids, j)
            out |= st
            starts |= {i for i in reached if R in kids[i]}
        return frozenset(out)
    return ALL


def can_run(t: Node) -> bool:
    return R in statuses(t)


def overwrites_first(n: Node, comp: str) -> bool:
    """``n`` always succeeds and sets the component ``comp`` (``vgoal.x``) from values
    not including ``comp``: a whole-vector action (not ``mulas``) writing its register
    without reading that register, or a ``maddc`` writing ``comp`` from other components."""
    if n.op in COMPONENT_ACTIONS:
        return n.args[0] == comp and comp not in component_sources(n)
    reg = register_of(comp)
    return (n.op in WRITE_ACTIONS and not n.kind.reads_target and n.args[0] == reg
            and reg not in action_reads(n))


@dataclass(frozen=True)
class TreeFacts:
    """Whole-tree facts for context guards, per register component (``vgoal.x``).
    No rewrite adds a read of a writable register or a write of a component that was
    not in the subtree it replaced, so the facts stay true while a pass rewrites the
    tree."""

    written: frozenset[str]  # components of writable registers some node may write
    live: frozenset[str]  # components whose value can reach the motor law or a query

    def register_written(self, reg: str) -> bool:
        return any(c in self.written for c in components_of(reg))

    def register_live(self, reg: str) -> bool:
        return any(c in self.live for c in components_of(reg))


def tree_facts(tree: Node) -> TreeFacts:
    nodes = list(iter_preorder(tree))
    written: set[str] = set()
    for n in nodes:
        written |= written_components(n)
    live = set(components_of("vgoal"))  # the motor law reads vgoal after every tick
    for n in nodes:
        if n.op in QUERIES_READING:
            live.update(components_of(n.args[0]))
    changed = True
    while changed:
        changed = False
        for n in nodes:
            if n.op in WRITE_ACTIONS and not written_components(n).isdisjoint(live):
                new = component_sources(n) - live
                if new:
                    live |= new
                    changed = True
    return TreeFacts(frozenset(written), frozenset(live))

