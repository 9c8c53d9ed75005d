"""A fitness of the user's own: one simulation as an ``Episode``, scored by a Python function.

``btlang.evolve(config, DIR, fitness=f)`` (docs/api.md, "A fitness of your own") replaces the
paper's f_evo, computed inside the simulator, by ``f(episode)`` for every simulation the EA runs
and every simulation of the fresh evaluation that picks the champion. An ``Episode`` holds what
one simulation did (the frisbee's path, every robot's poses and wheel speeds, as the simulator
recorded them tick by tick: ``Simulator.run_recorded``), which tree ran, and the paper's own
figures for it (``f_raw``, ``f_evo``), so that a function can reward something else or combine.

``episodes(recording, trees, config)`` cuts a batch's recording into Episodes;
``score(fitness, episodes)`` calls the function on each and refuses, naming the function, a result
that is not a finite real number. An exception raised inside the function is the function's own
and propagates unchanged. ``fitness_name(f)`` is how the run store names it
(``custom: module.qualname``): the store cannot hold the function itself.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from btlang.ast import Node, node_count
from btlang.errors import BtlangError

if TYPE_CHECKING:
    from runtime.config import SimConfig
    from runtime.simulator import Recording


@dataclass(frozen=True, eq=False)
class Episode:
    """One simulation of one evolved tree, as a fitness function of ``btlang.evolve`` sees it.

    ``frisbee`` (float32 [T+1, 2]: the frisbee's centre, m), ``poses`` (float32 [T+1, R, 3]:
    every robot's x, y (m) and heading (rad)), row 0 the start and row t the end of control step t;
    ``wheels`` (float32 [T, R, 2]: left and right wheel speeds applied during each step, m/s);
    ``relocated`` (bool [T]: the frisbee touched a +-x wall in that step and was put back near the
    centre, a jump its path shows but f_raw does not count); all read-only, T = ``seconds / dt``.
    ``dt`` (s per control step), ``seconds``, ``scenario`` and ``seed`` (the scenario id and
    simulator seed, which key every random draw of the simulation), ``tree`` (the evolved
    tree, without the ``(sel avoiding ...)`` prefix every robot ran it under) and ``nodes`` (its
    node count); ``f_raw`` and ``f_evo``: the paper's fitness of this very simulation (the
    frisbee's progress toward -x relative to one robot driving flat out, and the EA's derated and
    penalised figure the default evolution selects on); ``robot_radius`` and ``frisbee_radius``
    (m). ``metrics()``: the paper's five behaviour metrics of this simulation."""

    frisbee: np.ndarray
    poses: np.ndarray
    wheels: np.ndarray
    relocated: np.ndarray
    dt: float
    seconds: float
    scenario: int
    seed: int
    tree: Node
    nodes: int
    f_raw: float
    f_evo: float
    robot_radius: float
    frisbee_radius: float

    @property
    def robots(self) -> int:
        """The swarm size."""
        return int(self.poses.shape[1])

    def metrics(self) -> dict[str, float]:
        """The paper's five behaviour metrics of this simulation, as ``btlang.metrics`` gives them
        for its trajectory log: ``energy`` (m/s), ``push`` and ``loiter`` (fractions of the swarm),
        ``coop`` (0..1: how aligned the pushing robots' headings are) and ``accel`` (m/s²)."""
        from runtime.behaviour import Geometry, behaviour_metrics

        geometry = Geometry(self.robot_radius, self.frisbee_radius, self.dt)
        return behaviour_metrics(self.poses, self.frisbee, self.wheels, geometry)

    def __repr__(self) -> str:
        return (f"Episode(scenario {self.scenario}, seed {self.seed}, {self.robots} robots x "
                f"{self.seconds:g} s, {self.nodes} nodes, f_raw {self.f_raw:+.4f}, f_evo {self.f_evo:+.4f})")


Fitness = Callable[[Episode], object]  # what a user hands btlang.evolve: a number for each Episode


def episodes(recording: Recording, trees: list[Node], world: SimConfig, budget: int) -> Iterator[Episode]:
    """The Episodes of a batch: simulation k ran evolved tree ``trees[k]`` (under the prefix) in
    ``world``; ``budget``: the derating budget of f_evo (``EAConfig.derating_budget``)."""
    from runtime.fitness import evo_fitness

    result = recording.result
    nodes = np.array([node_count(t) for t in trees], dtype=np.float64)
    f_evo = np.asarray(evo_fitness(result.f_raw, result.sum_dx, nodes, budget), dtype=np.float64)
    for k, tree in enumerate(trees):
        r = int(recording.robots[k])
        yield Episode(frisbee=recording.frisbee[k], poses=recording.poses[k, :, :r],
                      wheels=recording.wheels[k, :, :r], relocated=recording.relocated[k], dt=world.dt,
                      seconds=result.seconds, scenario=int(recording.scenarios[k]), seed=recording.seed,
                      tree=tree, nodes=int(nodes[k]), f_raw=float(result.f_raw[k]), f_evo=float(f_evo[k]),
                      robot_radius=world.robot.radius, frisbee_radius=world.arena.frisbee_radius)


def score(fitness: Fitness, batch: Iterator[Episode] | list[Episode]) -> np.ndarray:
    """``fitness(episode)`` of each episode, as float64; a result that is not a finite real number
    is a ``BtlangError`` naming the function, the value and the simulation."""
    out = []
    for episode in batch:
        value = fitness(episode)  # the user's exception, if any, is theirs: it propagates as it is
        out.append(checked_value(fitness, value, episode))
    return np.array(out, dtype=np.float64)


def checked_value(fitness: Fitness, value: object, episode: Episode) -> float:
    """``value`` as a float if it is a finite real number (a bool is not one)."""
    if isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_)):
        if math.isfinite(float(value)):
            return float(value)
        what = f"{value!r:.60}"
    else:
        what = f"{value!r:.60} ({type(value).__name__})"
    raise BtlangError(f"the fitness function {qualified_name(fitness)} returned {what} for scenario "
                      f"{episode.scenario} (seed {episode.seed}); it must return a finite real number")


def qualified_name(fitness: object) -> str:
    """``module.qualname`` of a function (a callable object: of its class)."""
    named = fitness if hasattr(fitness, "__qualname__") else type(fitness)
    module = getattr(named, "__module__", None)
    qualname = getattr(named, "__qualname__", type(fitness).__name__)
    return f"{module}.{qualname}" if module else str(qualname)


def fitness_name(fitness: Fitness) -> str:
    """What the run store records for a run evolved with ``fitness``."""
    return f"custom: {qualified_name(fitness)}"


def same_fitness(recorded: object, fitness: Fitness | None, where: object, doing: str) -> str | None:
    """``recorded`` (a run store's or plan's name of its fitness function; None: the paper's) when
    ``fitness`` is that function again (or None for the paper's); else a BtlangError saying that
    ``where`` cannot ``doing`` with it."""
    given = None if fitness is None else fitness_name(fitness)
    if recorded != given:
        was = "the paper's fitness" if recorded is None else f"a fitness of its own ({str(recorded)[:80]})"
        now = "no fitness function" if given is None else f"fitness={given[len('custom: '):]}"
        raise BtlangError(f"{where}: evolved for {was}; it cannot {doing} with {now}")
    return None if recorded is None else str(recorded)
