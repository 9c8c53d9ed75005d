"""Ray for scale-out: the runs of an experiment as Ray tasks (``btc experiment --engine ray``),
the simulations of one run on Ray actors (``btc evolve --engine ray``, ``RayEvaluator``) and a
study's simulations in chunks (``btc perturb``, ``scale`` and ``tune --engine ray``: ``map_chunks``,
or ``ray_session`` and ``RaySession.map`` for a study that maps chunks many times).

With no address Ray starts locally on this machine's cores (and stops again at the end); with
one it joins a running cluster (``ray start --head`` on one machine, ``ray start --address``
on the others; every node needs btlang installed in the same environment and the experiment
folder on a shared file system). Each run is one task of one CPU that calls
``btlang.evolution.experiment.run_one`` in a worker process: the worker compiles its simulator
once (Taichi's offline cache makes later compiles quick) and keeps it for the whole run; Taichi
runs single-threaded there (``BTLANG_CPU_THREADS=1``), since Ray already puts one task on each
core. A worker that dies (killed, out of memory, its node lost) makes Ray run the task again,
up to ``RETRIES`` times: the run resumes from its last checkpoint, so what was recorded stays.
"""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import Any

import numpy as np

from btlang.errors import BtlangError
from btlang.evolution.config import EAConfig
from btlang.evolution.experiment import Plan, run_directory

RETRIES = 5
POLL_S = 1.0
PROBE_S = 5.0  # how long an --address may take to answer a TCP connect
SAVE_S = 30.0  # how long closing waits for the actors to save their compiled simulators
WORKER_ENV = {"BTLANG_CPU_THREADS": "1", "RAY_DEDUP_LOGS": "0"}


def _first_line(e: BaseException) -> str:
    text = str(e).strip()
    return text.splitlines()[0] if text else type(e).__name__


def _last_line(e: BaseException) -> str:
    text = str(e).strip()
    return text.splitlines()[-1] if text else type(e).__name__


def check_address(address: str, timeout_s: float = PROBE_S) -> None:
    """A BtlangError unless something listens at ``address`` (``HOST:PORT`` or
    ``ray://HOST:PORT``): Ray itself would wait minutes for a cluster that is not there."""
    import socket

    if address == "auto":
        return
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise BtlangError(f"--address {address}: expected HOST:PORT (e.g. 10.0.0.1:6379) or ray://HOST:PORT")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s):
            pass
    except OSError as e:
        raise BtlangError(f"cannot reach the Ray cluster at {address}: {e.strerror or _first_line(e)} "
                          "(is `ray start --head` running there?)") from None


def connect(address: str | None) -> int:
    """Start a local Ray (no ``address``) or join the cluster at ``address``; returns its CPUs.
    A cluster that cannot be reached, or has no CPU, is a BtlangError."""
    import ray

    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False, "logging_level": "ERROR"}
    if address:
        check_address(address)
    try:
        if address:
            ray.init(address=address, **kwargs)
        else:
            ray.init(address="local", num_cpus=os.cpu_count() or 1, **kwargs)  # never a cluster found here
    except (ConnectionError, RuntimeError, ValueError, TimeoutError, OSError) as e:
        where = f"the Ray cluster at {address}" if address else "a local Ray"
        raise BtlangError(f"cannot start or reach {where}: {_first_line(e)}") from None
    cpus = int(ray.cluster_resources().get("CPU", 0))
    if cpus < 1:
        ray.shutdown()
        raise BtlangError(f"the Ray cluster at {address or 'localhost'} offers no CPU to run on")
    # Ray installs its own SIGTERM handler (a crash dump); SIGTERM stops btlang's work as Ctrl-C does
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    return cpus


def _task() -> Any:
    """The remote function that runs one run to its end (defined here so that importing this
    module does not import Ray)."""
    import ray

    # max_calls=1: the worker process ends with its run, normally, so that Taichi writes what it
    # compiled to the offline cache, for the next run's worker (a worker Ray stops loses it)
    @ray.remote(num_cpus=1, max_retries=RETRIES, retry_exceptions=False, max_calls=1)
    def run_task(config: dict, directory: str, fresh: int, fitness: Any = None) -> str:
        from btlang.evolution.config import EAConfig
        from btlang.evolution.experiment import run_one

        return run_one(EAConfig.from_dict(config), Path(directory), fresh, fitness=fitness)

    return run_task.options(runtime_env={"env_vars": WORKER_ENV})


def run_all(plan: Plan, out: Path, runs: list[int], address: str | None,
            tick: Callable[[], None] = lambda: None,
            fitness: Callable[[Any], object] | None = None) -> dict[int, str]:
    """Run ``runs`` (numbers 1..plan.runs) of the experiment in ``out`` on Ray, each evolving for
    ``fitness`` (None: the paper's; it travels to the workers as Ray pickles functions); ``tick()``
    is called about every second while they run. Ctrl-C cancels them (their checkpoints stay)."""
    import ray

    connect(address)
    try:
        task = _task()
        pending = {task.remote(plan.run_config(k).to_dict(), str(run_directory(out, k).resolve()),
                               plan.fresh, fitness): k for k in runs}
        done: dict[int, str] = {}
        try:
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1, timeout=POLL_S)
                for ref in ready:
                    k = pending.pop(ref)
                    try:
                        done[k] = ray.get(ref)
                    except ray.exceptions.RayError as e:
                        raise BtlangError(f"run {k} failed on Ray: {_last_line(e)}") from None
                tick()
        except BaseException:
            for ref in pending:
                ray.cancel(ref, force=True)
            time.sleep(0.5)  # let the cancelled workers go before Ray shuts down
            raise
        return done
    finally:
        ray.shutdown()


# --- one run's simulations on Ray actors (btc evolve --engine ray) --------------------------


def _actor_class() -> Any:
    """The actor that evaluates a group of islands' trees: it builds the run's simulator once and
    keeps it for the whole run. Ray restarts a dead actor and retries its call (``RETRIES``):
    an evaluation is a pure function of (trees, scenarios, seed), so the retry gives the same
    fitness."""
    import ray

    @ray.remote(num_cpus=1, max_restarts=RETRIES, max_task_retries=RETRIES)
    class IslandEvaluator:
        def __init__(self, config: dict, max_sims: int, fitness: Any = None) -> None:
            from btlang.evolution.config import EAConfig
            from btlang.evolution.evaluator import SimulatorEvaluator

            self.evaluate = SimulatorEvaluator(EAConfig.from_dict(config), max_sims, fitness=fitness)

        def __call__(self, trees: list, scenarios: Any) -> Any:
            return self.evaluate(trees, scenarios)

        def save_compiled(self) -> None:
            """Write the compiled simulator to Taichi's offline cache (the actor is done then)."""
            from runtime.taichi_env import save_cache

            save_cache()

    return IslandEvaluator.options(runtime_env={"env_vars": WORKER_ENV})  # type: ignore[attr-defined]


class RayEvaluator:
    """The EA's ``evaluate(trees, scenario_ids)`` with the simulations on ``actors`` Ray actors,
    each evaluating a contiguous group of islands (the driver passes every island's trees in
    island order, ``islands * pop * evaluations`` of them). Selection, migration, breeding, the
    real swarm, the store and the checkpoints stay in the driver process, so a run on Ray is
    the same computation as in one process: the simulator's randomness is keyed by (seed,
    scenario, robot, tick), not by the batch a simulation runs in."""

    def __init__(self, config: EAConfig, address: str | None, actors: int | None = None,
                 fitness: Callable[[Any], object] | None = None) -> None:
        import ray

        cpus = connect(address)
        n = actors if actors is not None else min(config.islands, cpus)
        if not 1 <= n <= config.islands:
            ray.shutdown()
            raise BtlangError(f"--actors must be 1..{config.islands} (the islands), got {n}")
        if n > cpus:
            ray.shutdown()
            raise BtlangError(f"the Ray cluster offers {cpus} CPUs, fewer than the {n} actors asked for "
                              f"(give --actors {cpus} or fewer)")
        self.config = config
        self.groups = [list(g) for g in np.array_split(np.arange(config.islands), n)]
        per_island = config.pop * config.evaluations
        actor = _actor_class()
        # a fitness of the caller's own travels to the actors as Ray pickles functions (cloudpickle:
        # by value when defined in a script or notebook, by reference to an importable module)
        self.actors = [actor.remote(config.to_dict(), max(1, len(g) * per_island), fitness)
                       for g in self.groups]
        self.simulations = 0
        self.seconds = 0.0

    def __call__(self, trees: list, scenario_ids: np.ndarray) -> np.ndarray:
        import ray

        scenarios = np.asarray(scenario_ids, dtype=np.uint32)
        if len(trees) != len(scenarios) or len(trees) % self.config.islands:
            raise ValueError(f"{len(trees)} trees for {len(scenarios)} scenarios of "
                             f"{self.config.islands} islands")
        per_island = len(trees) // self.config.islands
        refs = []
        for actor, group in zip(self.actors, self.groups, strict=True):
            lo, hi = group[0] * per_island, (group[-1] + 1) * per_island
            refs.append(actor.__call__.remote(trees[lo:hi], scenarios[lo:hi]))
        start = time.perf_counter()
        try:
            parts = ray.get(refs)
        except ray.exceptions.RayError as e:
            raise BtlangError(f"an evaluation failed on Ray: {_last_line(e)}") from None
        self.seconds += time.perf_counter() - start
        self.simulations += len(trees)
        return np.concatenate(parts).astype(np.float64)

    def close(self) -> None:
        """Stop the actors, each saving its compiled simulator first (a later run or --resume
        then loads it from Taichi's offline cache), and Ray."""
        import ray

        saving = [a.save_compiled.remote() for a in self.actors]
        ray.wait(saving, num_returns=len(saving), timeout=SAVE_S)
        for a in self.actors:
            ray.kill(a)
        self.actors = []
        ray.shutdown()


# --- a study's simulations in chunks (btc perturb, scale, tune --engine ray) -----------------


class RaySession:
    """A connected Ray (``ray_session``) that runs a study's chunks, as often as the study needs
    (``btc tune``: once per CMA-ES generation), on a pool of worker actors (one CPU each, at most
    one per CPU of the cluster, made as the chunks need them). An actor keeps what it compiled for
    the whole session, and saves it to Taichi's offline cache when the session closes, so later
    sessions load their simulators rather than compile them in every worker again (Ray stops
    its workers, and a stopped Taichi process writes nothing to the cache)."""

    def __init__(self, cpus: int) -> None:
        self.cpus = cpus  # the cluster's CPUs when it was joined
        self._workers: list[Any] = []

    def _pool(self, wanted: int) -> list[Any]:
        """The worker actors, more of them made up to ``wanted`` (at most one per CPU)."""
        worker = _chunk_worker_class()
        while len(self._workers) < min(wanted, self.cpus):
            self._workers.append(worker.remote())
        return list(self._workers)

    def map(self, function: Callable[..., Any], chunks: list[tuple],
            done: Callable[[int], None] = lambda i: None) -> list[Any]:
        """``[function(*chunk) for chunk in chunks]``, each call on a free worker, in order;
        ``done(i)`` as chunk i comes back. ``function`` goes to the workers by reference (a
        module-level function). Whatever stops it (a failed chunk, Ctrl-C, SIGTERM) stops the
        workers, with the chunks in progress."""
        import ray

        free = self._pool(len(chunks))
        waiting = list(enumerate(chunks))
        running: dict[Any, tuple[int, Any]] = {}
        out: list[Any] = [None] * len(chunks)
        try:
            while waiting or running:
                while waiting and free:
                    i, chunk = waiting.pop(0)
                    worker = free.pop()
                    running[worker.run.remote(function, chunk)] = (i, worker)
                ready, _ = ray.wait(list(running), num_returns=1, timeout=POLL_S)
                for ref in ready:
                    i, worker = running.pop(ref)
                    try:
                        out[i] = ray.get(ref)
                    except ray.exceptions.RayError as e:
                        raise BtlangError(f"a chunk failed on Ray: {_last_line(e)}") from None
                    free.append(worker)
                    done(i)
        except BaseException:
            self._stop()
            raise
        return out

    def close(self) -> None:
        """Each worker saves what it compiled (waiting at most ``SAVE_S``), then stops."""
        import ray

        if self._workers:
            saving = [w.save_compiled.remote() for w in self._workers]
            ray.wait(saving, num_returns=len(saving), timeout=SAVE_S)
        self._stop()

    def _stop(self) -> None:
        import ray

        for w in self._workers:
            ray.kill(w)
        self._workers = []


def _chunk_worker_class() -> Any:
    """The actor that runs a study's chunks (``RaySession``): a function call each, in a process
    that keeps its compiled simulators between calls. Ray restarts a dead worker and retries its
    call (``RETRIES``): a chunk's result depends only on its arguments."""
    import ray

    @ray.remote(num_cpus=1, max_restarts=RETRIES, max_task_retries=RETRIES)
    class ChunkWorker:
        def run(self, function: Callable[..., Any], chunk: tuple) -> Any:
            return function(*chunk)

        def save_compiled(self) -> None:
            from runtime.taichi_env import save_cache

            save_cache()

    return ChunkWorker.options(runtime_env={"env_vars": WORKER_ENV})  # type: ignore[attr-defined]


@contextmanager
def ray_session(address: str | None) -> Iterator[RaySession]:
    """A local Ray (no ``address``) or the cluster at ``address``, joined for the block and left
    at its end however it ends (a local Ray stops; SIGTERM's handler is put back)."""
    import ray

    before = signal.getsignal(signal.SIGTERM)
    try:
        session = RaySession(connect(address))
        yield session
        session.close()  # not when the block failed: its workers were stopped with it
    finally:
        ray.shutdown()  # nothing to do when connect failed
        if before is not None:
            with suppress(ValueError):  # not the main thread
                signal.signal(signal.SIGTERM, before)


def map_chunks(function: Callable[..., Any], chunks: list[tuple], address: str | None,
               done: Callable[[int], None] = lambda i: None) -> list[Any]:
    """``[function(*chunk) for chunk in chunks]`` with every call on a Ray worker of one CPU (a
    local Ray, or the cluster at ``address``, joined for this call: ``RaySession.map``), in order;
    ``done(i)`` as chunk i comes back. ``function`` must be a module-level function (Ray sends it
    by reference) whose result depends only on its arguments, so that the study's result is the
    local one whatever ran where."""
    with ray_session(address) as session:
        return session.map(function, chunks, done)
