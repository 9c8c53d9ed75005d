"""Island-model evolution of behaviour trees (docs/evolution.md): the EA, migration, run store.

Pipeline stage: GP operators (``btlang.gp``) breed evolved trees; the simulator
(``runtime``) scores them; islands exchange their fittest (``transport``); every
generation lands in the run store (``store``) and a checkpoint. See ``docs/evolution.md``.
"""

from btlang.evolution.config import EAConfig
from btlang.evolution.individual import Individual
from btlang.evolution.island import GenerationReport, Island
from btlang.evolution.run import Evolution, GenerationSummary, run_islands

__all__ = [
    "EAConfig", "Evolution", "GenerationReport", "GenerationSummary", "Individual", "Island", "run_islands",
]
