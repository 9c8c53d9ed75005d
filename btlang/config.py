"""Controller defaults: the numbers the tree semantics and the motor law use.

Meaning: docs/language.md, docs/runtime.md. The robot, arena, physics and task defaults live in
``runtime.config``, which builds on this. Every number is overridable: in code, pass a
``ControllerConfig(...)`` with other values (``SimConfig(controller=...)``); from the CLI,
``--model FILE`` (``btc sim``, ``equiv``, ``coverage``, ``compile``, ``evolve``, ``island``)
reads a JSON model file whose ``"controller"`` section names fields of this class
(``runtime.config.load_model``, docs/runtime.md).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ControllerConfig:
    v_max: float = 0.13  # m/s, top wheel speed (Table 1)
    goal_eps: float = 1e-6  # |vgoal| below this stops both wheels
    avoid_threshold: float = 0.1  # `avoiding` fires when the largest IR reading exceeds this
    # Program memory budget for the fitness derating (docs/runtime.md): the evolved tree's
    # node count, prefix excluded, against this many nodes.
    memory_budget_nodes: int = 256


DEFAULT_CONTROLLER = ControllerConfig()
