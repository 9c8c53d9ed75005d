"""Human-readable reports of a reduction (the text ``btc reduce --explain`` prints)."""

from __future__ import annotations

from btlang.reducer.driver import Reduction
from btlang.reducer.rules import RULES, Builder, Guard, Rule, rule_named


def explain(r: Reduction) -> list[str]:
    """Comment lines (``; ...``) so that the output stays a valid ``.bt`` file."""
    before, after = r.nodes_before, r.nodes_after
    pct = 100.0 * (before - after) / before if before else 0.0
    lines = [
        f"; reduced {before} -> {after} nodes ({pct:.1f}% fewer) in {r.steps} rewrites, {r.passes} passes",
    ]
    if r.hit_limit:
        lines.append("; warning: the step limit was reached before a fixed point")
    if not r.fired:
        lines.append("; no law applies: the tree is already reduced")
        return lines
    width = max(len(name) for name in r.fired)
    lines.append(f"; {'law'.ljust(width)}  count  why it is an identity")
    for name, count in sorted(r.fired.items(), key=lambda kv: (-kv[1], kv[0])):
        lines.append(f"; {name.ljust(width)}  {count:5d}  {rule_named(name).law}")
    return lines


def law_table(rules: tuple[Rule, ...] | list[Rule] = RULES) -> list[str]:
    """The rows of the law table in ``docs/reducer.md`` (markdown, in the order the laws are
    tried): name, pattern, replacement (a pattern, or the function that computes it), guard
    (the function, or "status check" for the guards that exclude a status), and the law."""

    def fn(f: Guard | Builder) -> str:
        name = f.__name__
        return "status check" if name == "<lambda>" else f"`{name.lstrip('_')}`"

    rows = ["| law | pattern | replacement | guard | why it is an identity |", "|---|---|---|---|---|"]
    for r in rules:
        rhs = f"`{r.rhs}`" if isinstance(r.rhs, str) else f"computed ({fn(r.rhs)})"
        guard = fn(r.guard) if r.guard is not None else ""
        rows.append(f"| `{r.name}` | `{r.lhs}` | {rhs} | {guard} | {r.law} |")
    return rows
