"""The in-swarm experiment's "real" swarm (paper sections 3.6-3.7, docs/evolution.md).

Alongside the islands, one swarm of ``robots`` robots runs in the ``reality`` physics
profile (the stand-in for the physical arena), starting at the left end (x < -0.6 m)
with the frisbee at the centre. Experiment time advances by ``seconds_per_generation``
per generation. When it passes k * ``swap_every`` (k = 1, 2, ...; nothing runs before the
first load, as on the robots), robot i loads the current fittest tree of island
i mod islands, and the swarm runs for ``swap_every`` seconds from where it stood: one
segment. Its real fitness is f_raw over the segment (paper Table 2). Each segment's
trajectory log is saved next to the run store.

The swarm's state is not checkpointed: a resumed run replays the recorded segments
(same trees, same seed), which puts the swarm back exactly where it was. Its robots, arena, controller and the
physics overrides (on top of ``real_profile``) come from ``config.model``, as for the islands.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from btlang.ast import Node, with_prefix
from btlang.evolution.config import EAConfig
from btlang.evolution.scenarios import real_scenario_id
from btlang.parser import parse

if TYPE_CHECKING:
    from runtime.trajlog import TrajectoryLog


@dataclass
class Segment:
    segment: int  # 1-based, as the paper's columns
    t_start: float  # experiment seconds
    t_end: float
    trees: list[str]  # one per robot: the evolved tree text it ran
    f_real: float
    log_path: str | None = None

    def to_json(self) -> dict:
        return {"segment": self.segment, "t_start": self.t_start, "t_end": self.t_end, "trees": self.trees,
                "f_real": self.f_real, "log_path": self.log_path}

    @classmethod
    def from_json(cls, d: dict) -> Segment:
        return cls(int(d["segment"]), float(d["t_start"]), float(d["t_end"]), list(d["trees"]),
                   float(d["f_real"]), d.get("log_path"))


def segment_starts(config: EAConfig) -> list[float]:
    """Experiment times at which the real swarm loads new trees."""
    end = (config.generations * config.seconds_per_generation if config.generations is not None
           else config.minutes * 60.0)
    starts, k = [], 1
    while k * config.swap_every < end - 1e-9:
        starts.append(k * config.swap_every)
        k += 1
    return starts


def frisbee_sum_dx(log: TrajectoryLog) -> float:
    """The frisbee's x progress over a trajectory log, relocation jumps excluded (the
    simulator's own sum when the log carries it)."""
    if "sum_dx" in getattr(log, "meta", {}):
        return float(log.meta["sum_dx"])
    x = np.asarray(log.frisbee, dtype=np.float64)[:, 0]
    dx = np.diff(x)
    relocated = np.asarray(log.relocated, dtype=bool)[: dx.size]
    return float(dx[~relocated].sum())


class RealSwarm:
    def __init__(self, config: EAConfig, log_dir: str | Path | None = None):
        from runtime.simulator import Simulator

        self.config = config
        self.sim_config = config.reality()
        self.simulator = Simulator(self.sim_config, 1, backend=config.backend, arch=config.arch,
                                   max_trees=config.robots, exact=True)  # its state lives on
        self.ticks = self.sim_config.ticks
        self.scenario = real_scenario_id(config.seed)
        self.log_dir = Path(log_dir) if log_dir is not None else None
        self.segments: list[Segment] = []
        self._started = False

    def _load(self, trees: list[Node]) -> None:
        if not self._started:
            self.simulator.reset(np.array([self.scenario], dtype=np.uint32), self.config.seed)
            self._started = True
        unique: dict[Node, int] = {}
        tree_of_sim = np.array([[unique.setdefault(t, len(unique)) for t in trees]], dtype=np.int32)
        self.simulator.load([with_prefix(t) for t in unique], tree_of_sim)

    def run_segment(self, t_start: float, fittest: list[Node]) -> Segment:
        """Run one segment; ``fittest[k]`` is island k's current fittest evolved tree."""
        from btlang.evolution.individual import tree_text
        from runtime.fitness import raw_fitness

        trees = [fittest[i % len(fittest)] for i in range(self.config.robots)]
        self._load(trees)
        log = self.simulator.run_logged(self.ticks)
        number = len(self.segments) + 1
        v_max = self.sim_config.controller.v_max
        f_real = float(raw_fitness(frisbee_sum_dx(log), self.config.swap_every, v_max))
        path = None
        if self.log_dir is not None:
            self.log_dir.mkdir(parents=True, exist_ok=True)
            target = self.log_dir / f"segment_{number:02d}.npz"
            log.save(target)
            path = str(target)
        t_end = t_start + self.config.swap_every
        seg = Segment(number, t_start, t_end, [tree_text(t) for t in trees], f_real, path)
        self.segments.append(seg)
        return seg

    def replay(self, segments: list[Segment]) -> None:
        """Re-run recorded segments (after a resume) to restore the swarm's state."""
        for seg in segments:
            self._load([parse(t, "<checkpoint>") for t in seg.trees])
            self.simulator.run(self.ticks)
        self.segments = list(segments)
