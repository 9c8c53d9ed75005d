"""The reducer's identity laws, as data (reducer stage).

Each ``Rule`` is a named law: a pattern, a replacement (a pattern, or a small
function where the result is computed) and an optional guard calling
``btlang.reducer.analysis``. Each is sound for every behaviour the contract
allows (docs/language.md): running children, memory across ticks (nodes are never
halted), persistent registers that start at zero, counter-based random numbers
keyed by a node's own key (a rule never changes a key; dropping a probabilistic
node shifts nobody else's numbers), register saturation at +-1e6.

Floating point: all values are finite (sensors are bounded, registers saturate,
constants are at most 1000 in magnitude), so the only corner case is the sign of
zero; parameters are compared as float32, as the interpreters compare them.
Every operation and observer in btlang treats +0 and -0 alike up to the
sign of a zero result (sums, products, the polynomial atan2, norm, comparisons,
the motor law), so laws such as ``mulas W V 0 -> success`` may change the sign
of a zero register component and nothing else. ``docs/reducer.md`` has the
proof sketch of every law.

Composite laws are written once per kind with ``{c}`` standing for the kind.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from btlang.ast import Node, iter_preorder
from btlang.nodes import NODES, WRITABLE, ZERO_COMPONENTS, components_of, split_component
from btlang.reducer import analysis as an
from btlang.reducer.patterns import Bindings, NodePat, Var, build, parse_pattern

Guard = Callable[[Bindings, an.TreeFacts], bool]
Builder = Callable[[Bindings, an.TreeFacts], Node]
_CONST = {an.S: Node("success"), an.F: Node("failure"), an.R: Node("running")}


@dataclass(frozen=True)
class Rule:
    name: str
    lhs: str
    rhs: str | Builder
    guard: Guard | None = None
    law: str = ""
    # A cheap necessary condition on the node, checked before matching (speed only).
    pre: Callable[[Node], bool] | None = None
    # Also tried before the node's children are normalised (the law drops whole subtrees, so dead
    # code is never normalised first); every rule is tried after them.
    top_down: bool = False
    # A law about a composite's arity (no child, one child): the other laws' tests tidy with these.
    shape: bool = False
    pattern: object = field(default=None, compare=False)
    replacement: object = field(default=None, compare=False)
    min_args: int = field(default=0, compare=False)
    needs_ops: frozenset[str] = field(default=frozenset(), compare=False)

    def __post_init__(self) -> None:
        pat = parse_pattern(self.lhs)
        object.__setattr__(self, "pattern", pat)
        if isinstance(self.rhs, str):
            object.__setattr__(self, "replacement", parse_pattern(self.rhs))
        if isinstance(pat, NodePat):
            fixed = [a for a in pat.args if not (isinstance(a, Var) and a.many)]
            object.__setattr__(self, "min_args", len(fixed))
            object.__setattr__(self, "needs_ops", frozenset(a.op for a in fixed if isinstance(a, NodePat)))

    def could_match(self, node: Node) -> bool:
        """A quick necessary condition for ``match`` (argument count, literal child kinds)."""
        if len(node.args) < self.min_args:
            return False
        if self.needs_ops and not self.needs_ops <= {a.op for a in node.args if isinstance(a, Node)}:
            return False
        return self.pre is None or self.pre(node)

    @property
    def head(self) -> str | None:
        """The node kind the pattern's root matches, or None for any node."""
        return self.pattern.op if isinstance(self.pattern, NodePat) else None

    def rewrite(self, b: Bindings, facts: an.TreeFacts) -> Node:
        if callable(self.rhs):
            return self.rhs(b, facts)
        out = build(self.replacement, b)
        assert isinstance(out, Node)
        return out


# -- guards ---------------------------------------------------------------------
def _node(b: Bindings, name: str) -> Node:
    v = b[name]
    assert isinstance(v, Node)
    return v


def _not_status(name: str, status: int) -> Guard:
    return lambda b, f: status not in an.statuses(_node(b, name))


def _only_first_may_run(b: Bindings, f: an.TreeFacts) -> bool:
    return not any(an.can_run(c) for c in b["ys"])  # type: ignore[attr-defined]


def _foldable(b: Bindings, f: an.TreeFacts) -> bool:
    x = _node(b, "x")
    return x.kind.group != "constant" and len(an.statuses(x)) == 1 and an.is_pure(x)


def _fold(b: Bindings, f: an.TreeFacts) -> Node:
    (s,) = an.statuses(_node(b, "x"))
    return _CONST[s]


def _dead_target(b: Bindings, f: an.TreeFacts) -> bool:
    x = _node(b, "x")
    return x.op in an.WRITE_ACTIONS and an.written_components(x).isdisjoint(f.live)


def _unwritten_args(x: Node, f: an.TreeFacts) -> tuple:
    """``x``'s arguments with every read of a never-written register (V) or component (S)
    replaced by the constant zero ``vzero`` / ``vzero.x`` / ``vzero.y``."""
    args = list(x.args)
    for i, spec in enumerate(x.kind.signature):
        a = args[i]
        if spec == "V" and a in WRITABLE and not f.register_written(a):
            args[i] = "vzero"
        elif spec == "S" and a not in f.written:
            reg, comp = split_component(a)
            if reg in WRITABLE:
                args[i] = components_of("vzero")[comp]
    return tuple(args)


def _reads_unwritten(b: Bindings, f: an.TreeFacts) -> bool:
    x = _node(b, "x")
    return bool(an.node_reads(x) & set(WRITABLE)) and _unwritten_args(x, f) != x.args


def _zero_unwritten(b: Bindings, f: an.TreeFacts) -> Node:
    x = _node(b, "x")
    return Node(x.op, _unwritten_args(x, f), x.key)


def _dead_write(b: Bindings, f: an.TreeFacts) -> bool:
    a, later = _node(b, "a"), _node(b, "b")
    if a.op not in an.WRITE_ACTIONS:
        return False
    if not all(an.overwrites_first(later, c) for c in an.written_components(a)):
        return False
    reg = an.target(a)
    return all(an.statuses(m) == {an.S} and reg not in an.reads(m) for m in b["mid"])  # type: ignore[attr-defined]


def _has_adjacent_twins(n: Node) -> bool:
    kids = n.args
    return any(kids[i] == kids[i + 1] for i in range(len(kids) - 1))


def _has_overwrite_after_write(n: Node) -> bool:
    seen_write = False
    for c in n.args:
        if seen_write and c.op in an.WRITE_ACTIONS and not c.kind.reads_target:
            return True
        seen_write = seen_write or c.op in an.WRITE_ACTIONS
    return False


def _stops_early(status: int) -> Callable[[Node], bool]:
    return lambda n: any(status not in an.statuses(c) for c in n.args[:-1])


def _has_twins(n: Node) -> bool:
    return len(set(n.args)) < len(n.args)


def _known_again(b: Bindings, f: an.TreeFacts) -> bool:
    x = _node(b, "x")
    if x.kind.group == "constant" or not an.is_functional(x):
        return False
    between = frozenset().union(*(an.writes(y) for y in b["ys"]))  # type: ignore[attr-defined]
    return between.isdisjoint(an.reads(x))


def _later_avoiding(b: Bindings, f: an.TreeFacts) -> bool:
    return any(n.op == "avoiding" for y in b["ys"] for n in iter_preorder(y))  # type: ignore[attr-defined]


def _avoiding_fails(b: Bindings, f: an.TreeFacts) -> Node:
    def fail(n: Node) -> Node:
        if n.op == "avoiding":
            return Node("failure")
        kids = n.children
        return n.with_children([fail(c) for c in kids]) if kids else n

    return Node("sel", (*b["xs"], Node("avoiding"), *(fail(y) for y in b["ys"])))  # type: ignore[attr-defined, misc]


def _functional(b: Bindings, f: an.TreeFacts) -> bool:
    return an.is_functional(_node(b, "x"))


def _repeat_product_ok(b: Bindings, f: an.TreeFacts) -> bool:
    return int(b["n"]) * int(b["m"]) <= 9  # type: ignore[call-overload]


def _repeat_product(b: Bindings, f: an.TreeFacts) -> Node:
    return Node("repeat", (int(b["n"]) * int(b["m"]), b["x"]))  # type: ignore[call-overload]


def _self_move(b: Bindings, f: an.TreeFacts) -> bool:
    return b["w"] == b["v"]


def _zero_factor(b: Bindings, f: an.TreeFacts) -> bool:
    return b["b"] in ZERO_COMPONENTS and b["k"] != 0


def _not_canonical_zero(b: Bindings, f: an.TreeFacts) -> bool:
    return b["b"] != "vzero.x"


# -- the rules ------------------------------------------------------------------
def _composite_rules() -> list[Rule]:
    out: list[Rule] = []
    for c, unit in (("seq", "success"), ("sel", "failure")):
        pass_status = NODES[c].stop_and_done[1]  # the status that lets the composite go on
        for k in (c, c + "m"):
            out += [
                Rule(f"{k}-empty", f"({k})", unit, shape=True,
                     law=f"a {k} left without children returns {unit}"),
                Rule(f"{k}-single", f"({k} ?x)", "?x", shape=True,
                     law=f"a {k} with one child ticks it and returns its status (a memory "
                         "composite can only resume at that child)"),
                Rule(f"{k}-drop-{unit}", f"({k} ?xs... {unit} ?ys...)", f"({k} ?xs... ?ys...)",
                     law=f"{unit} has no effect and lets the {k} go on; it never returns R, "
                         "so it is never a resume point"),
                Rule(f"{k}-cut-after-{'nonsuccess' if c == 'seq' else 'nonfailure'}",
                     f"({k} ?xs... ?x ?y ?ys...)", f"({k} ?xs... ?x)",
                     guard=_not_status("x", pass_status), pre=_stops_early(pass_status), top_down=True,
                     law=f"a child that never returns {'S' if c == 'seq' else 'F'} ends every tick "
                         f"of the {k} that reaches it, so later children are never ticked (a memory "
                         "composite only resumes at a child it ticked)"),
                Rule(f"{k}-dedup", f"({k} ?xs... ?x ?x ?ys...)", f"({k} ?xs... ?x ?ys...)",
                     guard=_functional, pre=_has_adjacent_twins,
                     law="a child without writes or memory ticked twice in a row in one tick returns "
                         "the same status twice (same sensors, registers and random numbers); the "
                         "copy never returns R, so it is never a resume point"),
            ]
        if c == "seq":  # in a sel the first write succeeds, so the later one is never reached
            out += [
                Rule(f"{k}-dead-write", f"({k} ?xs... ?a ?mid... ?b ?ys...)",
                     f"({k} ?xs... ?mid... ?b ?ys...)",
                     guard=_dead_write, pre=_has_overwrite_after_write,
                     law="a write action followed, through children that always succeed and do not "
                         "read its register, by an action that always overwrites every component the "
                         "first wrote without reading it (a write to vgoal.x does not overwrite "
                         "vgoal.y): the first value is never read (the motor law reads vgoal only "
                         "after the tick; neither action returns R, so neither is a resume point)")
                for k in ("seq", "seqm")
            ]
        out.append(
            Rule(f"{c}-known-again", f"({c} ?xs... ?x ?ys... ?x ?zs...)",
                 f"({c} ?xs... ?x ?ys... {unit} ?zs...)",
                 guard=_known_again, pre=_has_twins,
                 law=f"a second copy of a child without writes or memory is only reached in a tick "
                     f"where the first returned {'S' if c == 'seq' else 'F'}, and nothing in between "
                     "wrote a register it reads: it returns the same (its random draws too, same key "
                     "and tick); not for memory composites, which may resume between the copies"))
        out += [
            Rule(f"{c}-flatten", f"({c} ?xs... ({c} ?ys...) ?zs...)", f"({c} ?xs... ?ys... ?zs...)",
                 law=f"{c} is associative: a nested {c} ticks its children in the same order with the "
                     "same early exit"),
            Rule(f"{c}m-flatten", f"({c}m ?xs... ({c}m ?ys...) ?zs...)", f"({c}m ?xs... ?ys... ?zs...)",
                 law=f"the inner {c}m's memory is non-zero only when it last returned R, and then the "
                     f"outer {c}m resumes at it, so the pair of memories is one resume index of the "
                     f"flat {c}m (only for {c}m inside {c}m: a {c} inside a {c}m would restart)"),
            Rule(f"{c}m-to-{c}", f"({c}m ?x ?ys...)", f"({c} ?x ?ys...)",
                 guard=_only_first_may_run,
                 law=f"if no child but the first can return R the {c}m only ever resumes at child 0, "
                     f"which is what {c} does"),
        ]
    return out


RULES: tuple[Rule, ...] = tuple(
    [
        # -- status algebra: decorators --------------------------------------------------
        Rule("invert-invert", "(invert (invert ?x))", "?x",
             law="inverting twice swaps S and F back; R passes"),
        Rule("invert-successd", "(invert (successd ?x))", "(failured ?x)",
             law="S->F, F->S->F, R->R is failured"),
        Rule("invert-failured", "(invert (failured ?x))", "(successd ?x)",
             law="S->F->S, F->S, R->R is successd"),
        Rule("successd-successd", "(successd (successd ?x))", "(successd ?x)", law="successd is idempotent"),
        Rule("failured-failured", "(failured (failured ?x))", "(failured ?x)", law="failured is idempotent"),
        Rule("successd-of-failured", "(successd (failured ?x))", "(successd ?x)",
             law="whatever failured does to S or F, successd then makes it S; R passes both"),
        Rule("successd-of-invert", "(successd (invert ?x))", "(successd ?x)",
             law="S and F both end as S; R passes both"),
        Rule("failured-of-successd", "(failured (successd ?x))", "(failured ?x)",
             law="S and F both end as F; R passes both"),
        Rule("failured-of-invert", "(failured (invert ?x))", "(failured ?x)",
             law="S and F both end as F; R passes both"),
        Rule("successd-pass", "(successd ?x)", "?x", guard=_not_status("x", an.F),
             law="successd only changes F, and the child never returns F"),
        Rule("failured-pass", "(failured ?x)", "?x", guard=_not_status("x", an.S),
             law="failured only changes S, and the child never returns S"),
        Rule("invert-running", "(invert ?x)", "?x",
             guard=lambda b, f: an.statuses(_node(b, "x")) == {an.R},
             law="invert passes R, and the child only returns R"),
        # -- memory decorators -------------------------------------------------------------
        Rule("repeat-1", "(repeat 1 ?x)", "?x",
             law="with N = 1 every S of the child completes the count at once: S, F and R pass "
                 "and the count is always 0"),
        Rule("repeat-never-succeeds", "(repeat ?n ?x)", "?x", guard=_not_status("x", an.S),
             law="repeat only changes the child's S; F and R pass"),
        Rule("repeat-repeat", "(repeat ?n (repeat ?m ?x))", _repeat_product, guard=_repeat_product_ok,
             law="the outer count times M plus the inner count is the number of S since the last F "
                 "or completion; both pass R and both reset on F (only when N*M <= 9)"),
        # -- parameters ----------------------------------------------------------------
        Rule("prob-1", "(prob 1)", "success", law="rand01 < 1 always (24-bit fraction of 2^24)"),
        Rule("prob-0", "(prob 0)", "failure", law="rand01 >= 0 is never below 0"),
        Rule("rotav-0", "(rotav ?w ?v 0)", "(movv ?w ?v)",
             law="rot(0) is (1, 0; 0, 1) exactly: x = v.x - 0*v.y, y = 0*v.x + v.y, equal up to zero signs"),
        Rule("rotav-zero-vector", "(rotav ?w vzero ?a)", "(movv ?w vzero)",
             law="rotating the zero vector gives zeros"),
        Rule("movcv-0", "(movcv ?w 0 ?a)", "(movv ?w vzero)", law="0*(cos A, sin A) is a pair of zeros"),
        Rule("addv-zero-right", "(addv ?w ?v vzero)", "(movv ?w ?v)", law="v + 0 = v up to zero signs"),
        Rule("addv-zero-left", "(addv ?w vzero ?v)", "(movv ?w ?v)", law="0 + v = v up to zero signs"),
        Rule("mulas-0", "(mulas ?w ?v 0)", "success",
             law="W + 0*V = W up to zero signs (all values finite); saturation of a saturated value is "
                 "the identity"),
        Rule("mulas-zero-vector", "(mulas ?w vzero ?k)", "success", law="W + K*0 = W up to zero signs"),
        Rule("movv-self", "(movv ?w ?v)", "success", guard=_self_move,
             law="W := W; the value is already saturated"),
        Rule("maddc-zero-factor", "(maddc ?x ?a ?b ?k)", "(maddc ?x ?a ?b 0)", guard=_zero_factor,
             law="S2 is a constant zero component (vzero.x, vzero.y, vfwd.y): K*0 is a zero for every "
                 "finite K, so X := S1 + K*0 = S1 + 0*0 whatever K is (equal up to zero signs): K "
                 "is normalised to 0"),
        Rule("maddc-zero-k", "(maddc ?x ?a ?b 0)", "(maddc ?x ?a vzero.x 0)", guard=_not_canonical_zero,
             law="0*S2 is a zero for every S2 (all values finite), so X := S1 + 0*S2 = S1 + 0*0 "
                 "(equal up to zero signs): S2 is normalised to vzero.x (one register read fewer)"),
        Rule("maddc-self", "(maddc ?x ?x vzero.x 0)", "success",
             law="X := X + 0*0 = X up to zero signs; the value is already saturated and the other "
                 "component is untouched"),
        # -- effects (whole-tree context) ---------------------------------------------
        Rule("write-to-dead-register", "?x", "success", guard=_dead_target, top_down=True,
             law="an action writing a register, or a component of one, whose value never reaches the "
                 "motor law or a query (through any chain of actions, component by component) has no "
                 "observable effect, and always succeeds"),
        Rule("unwritten-register-is-zero", "?x", _zero_unwritten, guard=_reads_unwritten,
             law="a writable register no node ever writes keeps its initial value (0, 0): read vzero; "
                 "likewise a component no node writes reads as vzero.x / vzero.y"),
        Rule("sel-avoiding-fails-later", "(sel ?xs... avoiding ?ys...)", _avoiding_fails,
             guard=_later_avoiding,
             law="children after an avoiding child of a sel are only ticked in a tick where it "
                 "returned F (no IR reading above the threshold); every avoiding inside them then "
                 "sees the same readings: it fails without writing, like failure (not for selm, "
                 "which may resume past it)"),
        # -- status algebra: constant folding ----------------------------------------------
        Rule("fold-constant", "?x", _fold, guard=_foldable, top_down=True,
             law="a subtree without writes whose status is always the same is that constant: its "
                 "memory is private and its random draws shift nobody else's numbers"),
        *_composite_rules(),
    ]
)


RuleIndex = tuple[dict[str, tuple[Rule, ...]], tuple[Rule, ...]]


def rules_by_head(rules: Sequence[Rule] = RULES) -> RuleIndex:
    """Rules indexed by the node kind their pattern matches, and the rules that
    match any node (order kept)."""
    by_head: dict[str, list[Rule]] = {}
    anywhere: list[Rule] = []
    for r in rules:
        if r.head is None:
            anywhere.append(r)
        else:
            by_head.setdefault(r.head, []).append(r)
    return {k: tuple(v) for k, v in by_head.items()}, tuple(anywhere)


def rule_named(name: str) -> Rule:
    for r in RULES:
        if r.name == name:
            return r
    raise KeyError(name)


SHAPE_RULES = tuple(r for r in RULES if r.shape)

__all__ = ["RULES", "SHAPE_RULES", "Rule", "Var", "rule_named", "rules_by_head"]
