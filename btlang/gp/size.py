"""Program size of an evolved tree against the controller's memory budget.

The fitness derating itself lives in ``runtime.fitness`` (docs/runtime.md); this is
the fraction of the budget an evolved tree (prefix excluded) leaves free.
"""

from __future__ import annotations

from btlang.ast import Node, node_count
from btlang.gp.config import SIZE_LIMIT


def memfree(tree: Node, budget: int = SIZE_LIMIT) -> float:
    """r_memfree = 1 - node_count/budget for the evolved part ``tree``."""
    return 1.0 - node_count(tree) / budget
