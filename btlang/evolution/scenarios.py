"""Deterministic evaluation scenario ids (docs/evolution.md, reproducible runs).

A scenario id is a 32-bit hash of (run seed, island, generation, slot), so every
evaluation of a run is fixed by the seed whatever the batch layout, and an unchanged
individual meets a fresh scenario every generation. The real swarm's scenario is keyed
the same way on its own channel.
"""

from __future__ import annotations

import numpy as np

from btlang.rng import hash_key, hash_key_np

EVAL_CHANNEL = 0x5CE0  # hash channel of evaluation scenarios
REAL_CHANNEL = 0x5CE1  # hash channel of the real swarm's scenario


def scenario_ids(seed: int, island: int, generation: int, n: int) -> np.ndarray:
    """uint32 ids of slots 0..n-1 of ``island`` at ``generation``."""
    slots = np.arange(n, dtype=np.uint64)
    return hash_key_np(seed & 0xFFFFFFFF, island & 0xFFFFFFFF, generation & 0xFFFFFFFF, slots,
                       EVAL_CHANNEL).astype(np.uint32)


def real_scenario_id(seed: int) -> int:
    return hash_key(seed & 0xFFFFFFFF, 0, 0, 0, REAL_CHANNEL)
