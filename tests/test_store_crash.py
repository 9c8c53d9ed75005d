"""Run store: kill -9 of a writer never leaves a half-written generation.

The writer is this file run as a script in a subprocess. In the first test it
stops, provably in the middle of a generation's transaction (the old rows of the
generation deleted, half its new individuals written), and is killed there; in the
second it is killed at arbitrary moments while writing as fast as it can. Either
way the reopened store is sound and every recorded generation is whole.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from btlang.evolution.individual import Individual, make_id
from btlang.evolution.store import RunStore
from btlang.parser import parse

POP = 256
TREE = parse("(sel (seq bfront (movcv vgoal 1 0)) (seqm (prob 0.25 :key 1) (rotav vgoal vblue 45)))")
TIMEOUT_S = 20.0


class StallingPopulation(list):
    """A population that, when the store iterates it, hands out half its members, signals
    through ``marker`` and then hangs: the writer is caught inside the transaction."""

    def __init__(self, members, marker: Path):
        super().__init__(members)
        self.marker = marker

    def __iter__(self):
        members = list(super().__iter__())
        yield from members[: len(members) // 2]
        self.marker.write_text("mid-transaction")
        while True:
            time.sleep(1)


def make_population(island: int, generation: int) -> list[Individual]:
    return [Individual(make_id(island, generation * POP + i), (), "init", TREE, 1, i / POP, 0.0)
            for i in range(POP)]


def writer(run_dir: str, mode: str, marker: str) -> None:
    store = RunStore.create(run_dir, {"mode": mode})
    store.add_island(0, "test")
    generation = 0
    while True:
        pop = make_population(0, generation)
        if mode == "stall" and generation == 3:
            pop = StallingPopulation(pop, Path(marker))
        store.record_generation(0, generation, pop, pop[0].id, [], {"wall_time": 0.0})
        generation += 1
        Path(marker + f".{generation}").write_text("")  # generations 0..generation-1 are committed


def spawn(run_dir: Path, mode: str, marker: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, __file__, str(run_dir), mode, str(marker)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def wait_for(path: Path, proc: subprocess.Popen) -> None:
    deadline = time.monotonic() + TIMEOUT_S
    while not path.exists():
        assert proc.poll() is None, proc.stderr.read().decode() if proc.stderr else "writer died"
        assert time.monotonic() < deadline, f"writer never reached {path.name}"
        time.sleep(0.02)


def kill(proc: subprocess.Popen) -> None:
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=TIMEOUT_S)
    if proc.stderr:
        proc.stderr.close()


def assert_whole(run_dir: Path) -> int:
    store = RunStore.open(run_dir)
    try:
        assert store.integrity_problems() == []
        gens = store.generations(0)
        for g in gens:
            rows = store.population(0, g["generation"])
            assert len(rows) == POP == g["pop_size"]
            assert [r["id"] for r in rows] == [ind.id for ind in make_population(0, g["generation"])]
        assert [g["generation"] for g in gens] == list(range(len(gens)))
        return len(gens)
    finally:
        store.close(status=None)


def test_kill_inside_a_generation_transaction(tmp_path):
    marker = tmp_path / "marker"
    proc = spawn(tmp_path / "run", "stall", marker)
    wait_for(marker, proc)  # generations 0..2 committed; generation 3's transaction half done
    kill(proc)
    assert assert_whole(tmp_path / "run") == 3
    # The store is usable again: a resumed writer redoes generation 3.
    store = RunStore.open(tmp_path / "run")
    pop = make_population(0, 3)
    store.record_generation(0, 3, pop, pop[0].id, [], {})
    store.close()
    assert assert_whole(tmp_path / "run") == 4


def committed(marker: Path) -> int:
    """How many generations the writer has reported committed (its markers marker.1, .2, ...)."""
    n = 0
    while Path(f"{marker}.{n + 1}").exists():
        n += 1
    return n


def test_kill_at_arbitrary_moments(tmp_path):
    rng = np.random.default_rng(0)
    for attempt in range(3):
        run = tmp_path / f"run{attempt}"
        marker = tmp_path / f"committed{attempt}"
        proc = spawn(run, "fast", marker)
        wait_for(Path(f"{marker}.1"), proc)  # at least generation 0 is committed
        time.sleep(float(rng.uniform(0.0, 0.4)))
        before = committed(marker)
        kill(proc)
        assert before > 0
        assert assert_whole(run) >= before  # every generation committed before the kill survives


if __name__ == "__main__":
    writer(*sys.argv[1:4])
