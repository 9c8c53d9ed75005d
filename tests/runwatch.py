"""Watching runs and processes from tests: the run store's generation rows, waiting on a
condition, and the processes (Ray's among them) alive on this machine."""

from __future__ import annotations

import os
import sqlite3
import time
from contextlib import closing
from pathlib import Path

RAY_PROCESSES = ("raylet", "gcs_server", "ray::", "default_worker.py")  # what a local Ray runs


def rows(db: Path, sql: str) -> list[tuple]:
    """The rows of a read-only query of the SQLite file ``db``."""
    with closing(sqlite3.connect(f"file:{db}?mode=ro", uri=True)) as c:
        return c.execute(sql).fetchall()


def generations(run: Path) -> list[tuple]:
    return rows(run / "run.sqlite", "SELECT island, generation, best_id, mean_fitness, best_fitness, "
                                    "pop_size FROM generations ORDER BY island, generation")


def wait_for(predicate, timeout_s: float, what: str) -> None:
    end = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > end:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.1)


def recorded(run: Path) -> int:
    try:
        return len(generations(run))
    except sqlite3.Error:
        return 0


def processes(words: tuple[str, ...]) -> list[int]:
    """Pids of processes whose command line contains one of ``words``."""
    found = []
    for pid in os.listdir("/proc"):
        if not pid.isdigit() or int(pid) == os.getpid():
            continue
        try:
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if any(w in cmd for w in words):
            found.append(int(pid))
    return found


def ray_processes() -> set[int]:
    """Pids of the Ray processes alive now (a local Ray's head, workers and agents)."""
    return set(processes(RAY_PROCESSES))


def wait_until_ray_is_gone(before: set[int], timeout_s: float = 30) -> None:
    """Wait until no Ray process started since ``before`` (a ``ray_processes()`` snapshot) is left."""
    wait_for(lambda: not (ray_processes() - before), timeout_s, "the local Ray to stop")


def cached_kernels(cache: Path) -> list[Path]:
    """The kernels in the Taichi offline cache under ``cache`` (a ``BTLANG_CACHE`` folder)."""
    return sorted((cache / "ticache").glob("*.tic")) if (cache / "ticache").exists() else []
