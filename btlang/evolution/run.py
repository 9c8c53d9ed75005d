"""The in-process island-model run: islands, migration, real swarm, store, checkpoints.

One generation of ``Evolution.step()``:

1. every island's population is evaluated in ONE call of the evaluator (one simulator
   launch for all islands; scenario ids from (seed, island, generation, slot));
2. each island ranks its population and publishes its fittest on the in-process hub;
   with a network link (``btc evolve --bind/--peer``) a ``HubBridge`` then sends those
   broadcasts to the islands of other processes and hands what they broadcast since the
   last generation to the hub; then every island hears what the others published and
   migrates;
3. each island's generation is recorded in the run store (one transaction each);
4. each island breeds its next population; experiment time advances by
   ``seconds_per_generation``; when it passes a swap time the real swarm runs a segment;
5. a checkpoint (``DIR/checkpoint.json``: every island's population, statistics, heard
   migrants and RNG state, the real swarm's segments, counters) is written atomically.

A run resumed from the checkpoint continues exactly as the uninterrupted run would have:
every random draw comes from the islands' saved generators or from counter-based hashes.
That holds for runs without a network link; with one, what the islands hear depends on
when the other processes' broadcasts arrive, so a networked run is not reproducible.
A generation that a crash interrupted is redone and re-recorded (the store replaces it).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from btlang.errors import BtlangError
from btlang.evolution.config import EAConfig
from btlang.evolution.individual import Individual
from btlang.evolution.island import Evaluate, GenerationReport, Island
from btlang.evolution.operators import Operators
from btlang.evolution.realswarm import RealSwarm, Segment, segment_starts
from btlang.evolution.selection import overall_fittest
from btlang.evolution.transport import Transport
from btlang.files import atomic_write

if TYPE_CHECKING:
    from btlang.evolution.episode import Fitness
    from btlang.evolution.store import RunStore

CHECKPOINT = "checkpoint.json"
CHECKPOINT_FORMAT = 1
PACE_POLL_S = 0.05  # while pacing, how often a stop request is noticed


@contextmanager
def damaged_checkpoint(path: Path) -> Iterator[None]:
    """Turn what a damaged checkpoint makes the loading code raise (a missing key, a value of
    the wrong type, a bad generator state, an unparsable tree) into one clear error naming
    the file. A checkpoint is a file: it is read as input, never trusted."""
    try:
        yield
    except BtlangError as e:
        raise BtlangError(f"{path}: damaged checkpoint: {str(e).splitlines()[0]}") from None
    except KeyError as e:
        raise BtlangError(f"{path}: damaged checkpoint: no {e} entry") from None
    except (TypeError, ValueError, AttributeError, IndexError, OverflowError, RecursionError) as e:
        raise BtlangError(f"{path}: damaged checkpoint: {type(e).__name__}: {str(e)[:120]}") from None


@dataclass
class GenerationSummary:
    generation: int
    experiment_time: float  # seconds of experiment time at the end of this generation
    wall_seconds: float
    simulations: int
    mean: list[float]  # per island: mean of this generation's fresh evaluations
    best: list[float]  # per island: the fittest individual's mean fitness
    segments: list[Segment] = field(default_factory=list)
    eval_seconds: float = 0.0  # wall time of the evaluations (and migration) alone
    remote_in: int = 0  # migrants heard from other processes' islands this generation
    rejected: int = 0  # migrant messages refused so far (network and islands), never fatal
    migrants_in: list[int] = field(default_factory=list)  # per island: migrants that entered (not saved)
    # Whether this generation's simulations went to the islands' elites (Island.racing: a generation of
    # the final race whose population was all evaluated; a shortened resume may evaluate first)
    raced: bool = False

    @property
    def ea_fitness(self) -> float:
        """The EA's fitness as the paper reports it (Table 2, Fig. 2a): the mean over islands
        of each island's fittest individual's mean fitness."""
        return float(np.mean(self.best)) if self.best else float("nan")

    @property
    def population_mean(self) -> float:
        """Mean of this generation's fresh evaluations over all islands."""
        return float(np.mean(self.mean)) if self.mean else float("nan")

    @property
    def sims_per_second(self) -> float:
        wall = self.eval_seconds or self.wall_seconds
        return self.simulations / wall if wall > 0 else 0.0

    def to_json(self) -> dict:
        return {"generation": self.generation, "experiment_time": self.experiment_time,
                "wall_seconds": self.wall_seconds, "eval_seconds": self.eval_seconds,
                "simulations": self.simulations, "mean": self.mean, "best": self.best,
                "remote_in": self.remote_in, "raced": self.raced}

    @classmethod
    def from_json(cls, d: dict) -> GenerationSummary:
        return cls(int(d["generation"]), float(d["experiment_time"]), float(d["wall_seconds"]),
                   int(d["simulations"]), [float(x) for x in d["mean"]], [float(x) for x in d["best"]],
                   eval_seconds=float(d.get("eval_seconds", 0.0)), remote_in=int(d.get("remote_in", 0)),
                   raced=d.get("raced") is True)


def write_atomic(path: Path, text: str) -> None:
    atomic_write(path, text)


class Evolution:
    """Islands evolving together in one process (see the module docstring).

    ``link``: an optional transport to islands in other processes (a
    ``ZmqTransport(bind, peers, -1)``); the hub is bridged to it in every ``step`` and
    ``close()`` closes it. ``network``: what the checkpoint keeps about that link
    (``{"bind", "peers", "pace"}``) so that ``btc evolve --resume`` reconnects."""

    def __init__(self, config: EAConfig, evaluate: Evaluate, islands: list[Island], *,
                 out_dir: str | Path | None = None, store: RunStore | None = None,
                 real_swarm: RealSwarm | None = None, generation: int = 0,
                 history: list[GenerationSummary] | None = None, link: Transport | None = None,
                 network: dict | None = None):
        from btlang.evolution.transport import HubBridge, InProcessHub, InProcessTransport

        self.config = config
        self.evaluate = evaluate
        self.islands = islands
        self.out_dir = Path(out_dir) if out_dir is not None else None
        self.store = store
        self.real_swarm = real_swarm
        self.generation = generation  # generations completed
        self.history = history or []
        self.hub = InProcessHub()
        self.transports = [InProcessTransport(self.hub, isl.index) for isl in islands]
        self.bridge = HubBridge(self.hub, link) if link is not None else None
        self.network = network
        self._starts = segment_starts(config) if real_swarm is not None else []

    # --- construction -----------------------------------------------------------------
    @classmethod
    def new(cls, config: EAConfig, evaluate: Evaluate | None = None, *, out_dir: str | Path | None = None,
            store: RunStore | None = None,
            operators: Operators | None = None, link: Transport | None = None,
            network: dict | None = None, host: str | None = None) -> Evolution:
        first = config.island_offset
        islands = [Island(k, config, operators=operators) for k in range(first, first + config.islands)]
        for isl in islands:
            isl.initialise()
        evaluate = evaluate or default_evaluator(config)
        real = _real_swarm(config, store)
        if store is not None:
            for isl in islands:
                store.add_island(isl.index, host)
        evo = cls(config, evaluate, islands, out_dir=out_dir, store=store, real_swarm=real, link=link,
                  network=network)
        if evo.out_dir is not None:
            evo.checkpoint()
        return evo

    @classmethod
    def resume(cls, out_dir: str | Path, evaluate: Evaluate | None = None, *, store: RunStore | None = None,
               operators: Operators | None = None, link: Transport | None = None,
               network: dict | None = None, **overrides: object) -> Evolution:
        """Continue the run checkpointed in ``out_dir``; ``overrides`` may only change how long it runs.
        ``link``/``network`` as for the constructor (``saved_network(out_dir)`` reads the
        checkpoint's; the caller opens the link)."""
        path = Path(out_dir) / CHECKPOINT
        try:
            state = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            hint = ""
            if (Path(out_dir) / "run.sqlite").exists():
                hint = (f"; if its start failed before the first checkpoint, `btc evolve --out {out_dir}` "
                        "starts it again in place")
            raise BtlangError(f"{out_dir}: no checkpoint here (expected {path}){hint}") from None
        except (OSError, ValueError) as e:
            raise BtlangError(f"{path}: unreadable checkpoint: {e}") from None
        state = upgraded_checkpoint(state)
        if not isinstance(state, dict) or type(state.get("format")) is not int \
                or state.get("format") != CHECKPOINT_FORMAT:
            found = state.get("format") if isinstance(state, dict) else type(state).__name__
            raise BtlangError(f"{path}: checkpoint format {found}, expected {CHECKPOINT_FORMAT}")
        allowed = {"generations", "minutes"}
        bad = sorted(k for k, v in overrides.items() if v is not None and k not in allowed)
        if bad:
            raise BtlangError(f"a resumed run keeps its own settings; cannot change {', '.join(bad)}")
        with damaged_checkpoint(path):
            config = EAConfig.from_dict(state["config"])
        if overrides.get("minutes") is not None and overrides.get("generations") is None:
            overrides["generations"] = None
            config = replace(config, generations=None)
        config = config.with_overrides(**overrides)  # a bad new length is the caller's error
        with damaged_checkpoint(path):
            islands = [Island.from_state(s, config, operators) for s in state["islands"]]
            segments = [Segment.from_json(s) for s in state["segments"]]
            history = [GenerationSummary.from_json(h) for h in state["history"]]
            generation = state["generation"]
            if type(generation) is not int or generation < 0 or len(islands) != config.islands:
                raise ValueError(f"generation {generation}, {len(islands)} islands for {config.islands}")
            numbers = [isl.index for isl in islands]
            if numbers != list(range(config.island_offset, config.island_offset + config.islands)):
                raise ValueError(f"islands numbered {numbers[:5]}, expected {config.island_offset}.."
                                 f"{config.island_offset + config.islands - 1}")
        evaluate = evaluate or default_evaluator(config)
        real = _real_swarm(config, store)
        if real is not None:
            real.replay(segments)
        return cls(config, evaluate, islands, out_dir=out_dir, store=store, real_swarm=real,
                   generation=generation, history=history, link=link, network=network)

    # --- one generation -------------------------------------------------------------------
    @property
    def done(self) -> bool:
        return self.generation >= self.config.total_generations

    def step(self) -> GenerationSummary:
        start = time.perf_counter()
        cfg = self.config
        raced = any(isl.racing() for isl in self.islands)
        trees = [t for isl in self.islands for t in isl.trees()]
        scenarios = np.concatenate([isl.scenario_ids() for isl in self.islands])
        fitness = np.asarray(self.evaluate(trees, scenarios), dtype=np.float64)
        lo = 0
        for isl in self.islands:
            n = sum(isl.evaluation_counts())
            isl.record_fitness(fitness[lo: lo + n])
            lo += n
        for isl, tr in zip(self.islands, self.transports, strict=True):
            tr.publish(isl.broadcast())
        remote_in = self.bridge.pump()[1] if self.bridge is not None else 0  # between publish and receive
        reports: list[GenerationReport] = []
        for isl, tr in zip(self.islands, self.transports, strict=True):
            isl.hear(tr.receive())
            reports.append(isl.report(isl.migrate()))
        wall = time.perf_counter() - start
        network = self.network_rejected()
        for rep in reports:
            self._record(rep, wall, len(trees) / wall if wall > 0 else 0.0, network)
        for isl in self.islands:
            isl.breed()
        self.generation += 1
        t_before = (self.generation - 1) * cfg.seconds_per_generation
        t_now = self.generation * cfg.seconds_per_generation
        segments = []
        for t in self._starts:
            if t_before < t <= t_now and self.real_swarm is not None:
                seg = self.real_swarm.run_segment(t, [isl.fittest().tree for isl in self.islands])
                segments.append(seg)
                if self.store is not None:
                    self.store.record_segment(seg.segment, seg.t_start, seg.t_end, seg.f_real, seg.trees,
                                              seg.log_path)
        rejected = sum(network.values()) + sum(sum(r.rejected.values()) for r in reports)
        summary = GenerationSummary(self.generation - 1, t_now, time.perf_counter() - start, len(trees),
                                    [r.mean_fitness for r in reports], [r.best.mean for r in reports],
                                    segments, eval_seconds=wall, remote_in=remote_in,
                                    rejected=rejected, migrants_in=[len(r.migrants_in) for r in reports],
                                    raced=raced)
        self.history.append(summary)
        if self.out_dir is not None:
            self.checkpoint()
        return summary

    def network_rejected(self) -> dict[str, int]:
        """Messages from the network refused before reaching any island, by reason (empty
        without ``--bind``/``--peer``)."""
        counts = getattr(self.bridge.transport, "rejected", {}) if self.bridge is not None else {}
        return dict(sorted(counts.items()))

    def _record(self, rep: GenerationReport, wall: float, sims_per_s: float,
                network: dict[str, int] | None = None) -> None:
        if self.store is None:
            return
        stats = dict(rep.stats, best_fitness=rep.best.mean, wall_time=wall, sims_per_s=sims_per_s)
        if network is not None and self.bridge is not None:
            stats["network_rejected"] = network
        self.store.record_generation(rep.island, rep.generation, rep.population, rep.best.id,
                                     rep.migrants_in, stats)

    def run(self, progress: Callable[[GenerationSummary], None] | None = None,
            should_stop: Callable[[], bool] | None = None, pace: float = 0.0) -> None:
        """Step until done or ``should_stop()``; ``pace``: spend at least that many wall
        seconds per generation (networked runs: keeps fast machines in step with slow ones;
        broadcasts that arrive meanwhile queue in the link)."""
        while not self.done and not (should_stop and should_stop()):
            start = time.perf_counter()
            summary = self.step()
            if progress is not None:
                progress(summary)
            while not self.done and not (should_stop and should_stop()):
                left = pace - (time.perf_counter() - start)
                if left <= 0:
                    break
                time.sleep(min(PACE_POLL_S, left))

    def close(self) -> None:
        """Close the network link, if any (the in-process hub needs nothing), and an evaluator
        that holds workers (``btlang.evolution.ray_engine.RayEvaluator``)."""
        if self.bridge is not None:
            self.bridge.close()
            self.bridge = None
        close = getattr(self.evaluate, "close", None)
        if callable(close):
            close()

    @property
    def clashes(self) -> set[int]:
        """Local island numbers that islands of another process also broadcast under."""
        return set(self.bridge.clashes) if self.bridge is not None else set()

    # --- results ----------------------------------------------------------------------------
    def fittest(self) -> Individual:
        """The overall result: across islands, the individual with the highest 95%
        lower-confidence fitness (so a lucky single evaluation does not win), among those
        with at least ``fittest_min_evals`` evaluations when any has that many."""
        best = overall_fittest([ind for isl in self.islands for ind in isl.population],
                               self.config.fittest_min_evals)
        return best if best is not None else self.islands[0].population[0]

    @property
    def segments(self) -> list[Segment]:
        return self.real_swarm.segments if self.real_swarm is not None else []

    # --- checkpoint ----------------------------------------------------------------------------
    def state(self) -> dict:
        for isl, tr in zip(self.islands, self.transports, strict=True):
            isl.hear(tr.receive())  # nothing is left pending in the hub
        state = {
            "format": CHECKPOINT_FORMAT,
            "config": self.config.to_dict(),
            "generation": self.generation,
            "islands": [isl.state() for isl in self.islands],
            "segments": [s.to_json() for s in self.segments],
            "history": [h.to_json() for h in self.history],
        }
        if self.network is not None:
            state["network"] = self.network
        return state

    def checkpoint(self) -> None:
        assert self.out_dir is not None
        self.out_dir.mkdir(parents=True, exist_ok=True)
        write_atomic(self.out_dir / CHECKPOINT, json.dumps(self.state()))


def upgraded_checkpoint(state: object) -> object:
    """A checkpoint's JSON in today's layout: one that ``btc island`` wrote before it ran as an
    ``Evolution`` of one island is converted, anything else is returned as it is."""
    if isinstance(state, dict) and state.get("kind") == "island":
        return _island_checkpoint_upgraded(state)
    return state


def _island_checkpoint_upgraded(state: dict) -> dict:
    """A checkpoint that ``btc island`` wrote before it ran as an ``Evolution`` of one island
    (``{"kind": "island", "config", "network", "island"}``), in today's layout; what is missing
    or malformed is left for the checks that follow."""
    island, config = state.get("island"), state.get("config")
    if not isinstance(island, dict) or not isinstance(config, dict):
        return {"format": state.get("format"), "config": config}  # refused: its islands are missing
    config = dict(config, islands=1, island_offset=island.get("index"))
    return {"format": state.get("format"), "config": config,
            "generation": island.get("generation"), "islands": [island], "segments": [], "history": [],
            "network": state.get("network")}


def saved_network(out_dir: str | Path) -> dict | None:
    """The network settings (``bind``, ``peers``, ``pace``) kept in ``out_dir``'s checkpoint, or None."""
    try:
        state = json.loads((Path(out_dir) / CHECKPOINT).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None  # Evolution.resume reports an unreadable checkpoint
    network = state.get("network") if isinstance(state, dict) else None
    if network is None:
        return None
    checked = checked_network(network)
    if checked is None:
        raise BtlangError(f"{Path(out_dir) / CHECKPOINT}: damaged checkpoint: its network settings "
                          f"{json.dumps(network)[:80]}")
    return checked


def checked_network(network: object) -> dict | None:
    """Saved network settings with their types checked (``bind`` and ``keys`` text, ``peers`` a
    list of text, ``pace`` a finite number >= 0), or None if they are not such settings."""
    if not isinstance(network, dict):
        return None
    bind, peers, keys, pace = network.get("bind"), network.get("peers", []), network.get("keys"), \
        network.get("pace", 0.0)
    ok = (isinstance(bind, str) and isinstance(peers, list) and all(isinstance(p, str) for p in peers)
          and (keys is None or isinstance(keys, str)) and type(pace) in (int, float) and math.isfinite(pace)
          and pace >= 0)
    return {"bind": bind, "peers": list(peers), "pace": float(pace), "keys": keys} if ok else None


def default_evaluator(config: EAConfig, fitness: Fitness | None = None) -> Evaluate:
    """The swarm simulator, sized for one generation of every island of ``config`` at once;
    ``fitness``: a function of each simulation's ``Episode`` replacing f_evo (None: the paper's)."""
    try:
        from btlang.evolution.evaluator import SimulatorEvaluator

        return SimulatorEvaluator(config, max_sims=config.batch, fitness=fitness)
    except ModuleNotFoundError as e:
        if e.name and e.name.startswith("runtime"):
            raise BtlangError(f"the swarm simulator is not available ({e.name} is missing)") from None
        raise


def _real_swarm(config: EAConfig, store: RunStore | None) -> RealSwarm | None:
    if not config.real_swarm:
        return None
    log_dir = store.logs_dir if store is not None else None
    return RealSwarm(config, log_dir)


def run_islands(config: EAConfig, evaluate: Evaluate | None = None, *, generations: int | None = None,
                operators: Operators | None = None) -> Evolution:
    """Run an in-process island model without a store or checkpoints (for scripts and tests)."""
    if generations is not None:
        config = config.with_overrides(generations=generations)
    evo = Evolution.new(config, evaluate, operators=operators)
    evo.run()
    return evo
