"""A tree as a piecewise control law, and its check against the interpreter (docs/explain.md).

``explain_tree`` states the law (``btlang.explain.law``), ``law_lines`` and ``law_json`` print
it (``btlang.explain.report``), ``check_law`` confirms it on random sensor histories
(``btlang.explain.check``)."""

from btlang.explain.law import Law, NotExact, comment_names, explain_tree, mutated
from btlang.explain.report import law_json, law_lines

__all__ = ["Law", "NotExact", "comment_names", "explain_tree", "law_json", "law_lines", "mutated"]
