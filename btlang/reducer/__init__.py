"""The reducer: identity rewrite laws applied to a fixed point, and the
trajectory equivalence checker that confirms a reduction (docs/reducer.md)."""

from btlang.reducer.driver import DEFAULT_STEP_LIMIT, Reduction, reduce_evolved, reduce_tree
from btlang.reducer.rules import RULES, Rule, rule_named

__all__ = ["DEFAULT_STEP_LIMIT", "RULES", "Reduction", "Rule", "reduce_evolved", "reduce_tree", "rule_named"]
