"""Controller defaults: the numbers the tree semantics and the motor law use.

Spec sections 2 and 3. The robot, arena, physics and task defaults live in
``runtime.config``, which builds on this. Every number is overridable: pass a
``ControllerConfig(...)`` with other values (the CLI's ``--config FILE`` reads a
JSON object of field names).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ControllerConfig:
    v_max: float = 0.13  # m/s, top wheel speed (Table 1)
    goal_eps: float = 1e-6  # |vgoal| below this stops both wheels
    avoid_threshold: float = 0.1  # `avoiding` fires when the largest IR reading exceeds this
    # Program memory budget for the fitness derating (spec section 4): the evolved tree's
    # node count, prefix excluded, against this many nodes.
    memory_budget_nodes: int = 256


DEFAULT_CONTROLLER = ControllerConfig()
