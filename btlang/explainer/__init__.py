"""A tree as a piecewise control law, and its check against the interpreter (docs/explain.md).

``explain_tree`` states the law (``btlang.explainer.law``), ``law_lines`` and ``law_json`` print
it (``btlang.explainer.report``), ``check_law`` confirms it on random sensor histories
(``btlang.explainer.check``)."""

from btlang.explainer.law import Law, NotExact, comment_names, explain_tree, mutated
from btlang.explainer.report import law_json, law_lines

__all__ = ["Law", "NotExact", "comment_names", "explain_tree", "law_json", "law_lines", "mutated"]
