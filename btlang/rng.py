"""Counter-based random numbers keyed by (seed, simulation, robot, tick, channel).

Nothing in btlang draws from a sequential stream: every random number is a hash
of its key (PCG hash, Jarzynski and Olano 2020), so a run is reproducible on any
backend, batch layout and thread count, and a reduced tree sees exactly the
numbers its original saw. This module is the plain-Python and numpy reference;
``btlang.codegen.taichi_lib`` has the Taichi twin, checked bit for bit in tests.

Channels: ``0 .. NODE_CHANNEL_BASE-1`` are for the simulator (sensor and motion
noise, initial poses); a probabilistic node with key ``k`` draws on channel
``NODE_CHANNEL_BASE + k``.
"""

from __future__ import annotations

import numpy as np

MASK32 = 0xFFFFFFFF
NODE_CHANNEL_BASE = 1024


def pcg(v: int) -> int:
    """One round of the PCG hash on a 32-bit unsigned integer."""
    v &= MASK32
    state = (v * 747796405 + 2891336453) & MASK32
    word = (((state >> ((state >> 28) + 4)) ^ state) * 277803737) & MASK32
    return ((word >> 22) ^ word) & MASK32


def hash_key(seed: int, sim: int, robot: int, tick: int, channel: int) -> int:
    """The nested hash of a full key, as a 32-bit unsigned integer."""
    h = pcg(channel)
    h = pcg((tick + h) & MASK32)
    h = pcg((robot + h) & MASK32)
    h = pcg((sim + h) & MASK32)
    return pcg((seed + h) & MASK32)


def rand01(seed: int, sim: int, robot: int, tick: int, channel: int) -> np.float32:
    """A float32 in [0, 1) with 24 random bits (exactly representable)."""
    return np.float32((hash_key(seed, sim, robot, tick, channel) >> 8) * (1.0 / 16777216.0))


def pcg_np(v: int | np.ndarray) -> np.ndarray:
    """Vectorised ``pcg`` over an integer array (result dtype uint64, values < 2**32)."""
    v = np.asarray(v).astype(np.uint64) & np.uint64(MASK32)
    s = (v * np.uint64(747796405) + np.uint64(2891336453)) & np.uint64(MASK32)
    w = (((s >> ((s >> np.uint64(28)) + np.uint64(4))) ^ s) * np.uint64(277803737)) & np.uint64(MASK32)
    return ((w >> np.uint64(22)) ^ w) & np.uint64(MASK32)


def hash_key_np(
    seed: int | np.ndarray, sim: int | np.ndarray, robot: int | np.ndarray, tick: int | np.ndarray,
    channel: int | np.ndarray,
) -> np.ndarray:
    """Vectorised ``hash_key``; arguments (taken modulo 2**32) broadcast against each other;
    dtype uint64, values < 2**32."""
    m = np.uint64(MASK32)
    h = pcg_np(channel)
    for part in (tick, robot, sim, seed):
        h = pcg_np((np.asarray(part).astype(np.uint64) & m) + h)
    return h


def rand01_np(
    seed: int | np.ndarray, sim: int | np.ndarray, robot: int | np.ndarray, tick: int | np.ndarray,
    channel: int | np.ndarray,
) -> np.ndarray:
    """Vectorised ``rand01``; arguments broadcast against each other."""
    h = hash_key_np(seed, sim, robot, tick, channel)
    return ((h >> np.uint64(8)).astype(np.float64) * (1.0 / 16777216.0)).astype(np.float32)
