"""The fixed-point driver: apply the identity laws until none fires (reducer stage).

One pass normalises the tree bottom-up: children first, then the first rule
whose pattern and guard match the node, then the result again. The laws that
drop whole subtrees (``Rule.top_down``) are also tried before a node's children, so
dead code is never normalised. Equal subtrees are normalised once per set of
whole-tree facts (trees are values). Whole-tree facts (registers
written, registers live) are computed at the start of each pass; rewrites never
add a read of a writable register or a write, so the facts stay true during the
pass. Passes
repeat until the tree no longer changes, or the step limit is hit.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field

from btlang.ast import Node, node_count, strip_prefix, with_prefix
from btlang.reducer import analysis as an
from btlang.reducer.patterns import match
from btlang.reducer.rules import Rule, RuleIndex, rules_by_head

DEFAULT_STEP_LIMIT = 10_000


@dataclass
class Reduction:
    """The result of ``reduce_tree``: the reduced tree and how it was reached."""

    original: Node
    tree: Node
    fired: Counter[str] = field(default_factory=Counter)
    steps: int = 0
    passes: int = 0
    hit_limit: bool = False

    @property
    def nodes_before(self) -> int:
        return node_count(self.original)

    @property
    def nodes_after(self) -> int:
        return node_count(self.tree)


class _Pass:
    def __init__(self, facts: an.TreeFacts, result: Reduction, limit: int, index: RuleIndex,
                 memo: dict[Node, Node]):
        self.facts = facts
        self.result = result
        self.limit = limit
        self.memo = memo  # normal forms under these facts
        self.by_head, self.anywhere = index
        first_any = tuple(r for r in self.anywhere if r.top_down)
        self.first = {op: tuple(r for r in rules if r.top_down) + first_any
                      for op, rules in self.by_head.items()}
        self.first_any = first_any

    def normalise(self, node: Node) -> Node:
        done = self.memo.get(node)
        if done is not None:
            return done
        kids = node.children
        if kids and self.result.steps < self.limit:
            # Laws that drop whole subtrees are tried first, so dead code is never normalised.
            fired = self._apply_one(node, self.first.get(node.op, self.first_any))
            if fired is not None:
                cur = self._record(fired)
                self.memo[node] = cur
                return cur
        cur = node
        if kids:
            new_kids = [self.normalise(c) for c in kids]
            if any(a is not b for a, b in zip(new_kids, kids, strict=True)):
                cur = node.with_children(new_kids)
        if self.result.steps >= self.limit:
            self.result.hit_limit = True
        else:
            fired = self._apply_one(cur, self.by_head.get(cur.op, ()) + self.anywhere)
            if fired is not None:
                cur = self._record(fired)
        self.memo[node] = cur
        self.memo[cur] = cur
        return cur

    def _record(self, fired: tuple[Rule, Node]) -> Node:
        rule, new = fired
        self.result.fired[rule.name] += 1
        self.result.steps += 1
        return self.normalise(new)  # the result may enable further laws, here or below

    def _apply_one(self, node: Node, rules: tuple[Rule, ...]) -> tuple[Rule, Node] | None:
        for rule in rules:
            if not rule.could_match(node):
                continue
            for b in match(rule.pattern, node):
                if rule.guard is None or rule.guard(b, self.facts):
                    new = rule.rewrite(b, self.facts)
                    if new != node:
                        return rule, new
        return None


_DEFAULT_INDEX = rules_by_head()


def reduce_tree(
    tree: Node, step_limit: int = DEFAULT_STEP_LIMIT, rules: Sequence[Rule] | None = None
) -> Reduction:
    """Reduce a full tree (as the robot runs it, prefix included) to a fixed point.

    ``rules`` restricts the laws used (default: all of ``RULES``, in order).
    """
    index = _DEFAULT_INDEX if rules is None else rules_by_head(rules)
    result = Reduction(original=tree, tree=tree)
    memos: dict[an.TreeFacts, dict[Node, Node]] = {}  # a pass under facts seen before reuses their work
    cur = tree
    while True:
        result.passes += 1
        facts = an.tree_facts(cur)
        memo = memos.setdefault(facts, {})
        new = _Pass(facts, result, step_limit, index, memo).normalise(cur)
        done = new == cur or result.steps >= step_limit
        cur = new
        if done:
            break
    result.tree = cur
    return result


def reduce_evolved(evolved: Node, step_limit: int = DEFAULT_STEP_LIMIT) -> Reduction:
    """Reduce an evolved tree in its context, the fixed prefix ``(sel avoiding EVOLVED)``.

    The whole-tree laws need the prefix (``avoiding`` writes vgoal). The returned
    tree is the full reduced tree; ``strip_prefix`` gives the evolved part when
    the prefix survived unchanged.
    """
    return reduce_tree(with_prefix(evolved), step_limit)


__all__ = ["DEFAULT_STEP_LIMIT", "Reduction", "reduce_evolved", "reduce_tree", "strip_prefix"]
