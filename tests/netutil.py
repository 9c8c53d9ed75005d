"""Helpers for the tests that run islands in several processes on loopback."""

from __future__ import annotations

import socket
import subprocess
from collections.abc import Iterable

import numpy as np


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def cheap_evaluator(config):
    """Bigger is fitter, plus scenario-dependent noise, so each island's best keeps changing
    (no simulator, no compile time)."""
    from btlang.ast import node_count

    def evaluate(trees, scenario_ids):
        size = np.array([node_count(t) for t in trees], dtype=np.float64)
        noise = np.asarray(scenario_ids, dtype=np.float64) / 2.0**32 * 0.05
        return size / 100.0 + noise

    return evaluate


def stop_processes(procs: Iterable[subprocess.Popen]) -> None:
    """Kill whatever is still running and close the pipes (for ``finally:`` blocks)."""
    for p in procs:
        if p.poll() is None:
            p.kill()
            p.wait()
        if p.stderr:
            p.stderr.close()
