"""A run's real-swarm segments with their behaviour metrics (``btc metrics RUN``, ``btc som``).

Each segment is one ``swap_every`` stretch of the in-swarm experiment (docs/evolution.md): its
real fitness, the evolved tree each robot ran (with the smallest id of an individual that has it,
the paper's way of naming controllers) and, where the run kept its trajectory log
(``logs/segment_NN.npz``), the five metrics of that log.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from btlang.analysis.metrics import Geometry, behaviour_metrics
from btlang.errors import BtlangError
from btlang.evolution.config import EAConfig
from btlang.evolution.store import DB_NAME, LOGS_DIR, RunStore


@dataclass(frozen=True)
class SegmentRecord:
    run: str  # the run directory as given
    segment: int  # 1, 2, ...
    t_start: float  # experiment seconds
    t_end: float
    f_real: float | None
    trees: tuple[str, ...]  # the evolved tree of each robot, robot order
    ids: tuple[int | None, ...]  # the smallest individual id of each robot's tree
    metrics: dict[str, float] | None = field(default=None, compare=False)  # None: no log kept


def is_run(path: str | Path) -> bool:
    """A run directory (holding run.sqlite) or its run.sqlite itself."""
    p = Path(path)
    return (p / DB_NAME).is_file() or (p.name == DB_NAME and p.is_file())


def run_directory(run: str | Path) -> Path:
    """The run directory ``run`` names (a directory holding run.sqlite, or that file itself); a
    BtlangError for a path that does not exist or is not a run."""
    p = Path(run)
    if not p.exists():
        raise BtlangError(f"{run}: no such file or directory")
    if not is_run(p):
        raise BtlangError(f"{run}: not a run directory (no run.sqlite in it)")
    return p.parent if p.is_file() else p


def run_segments(run: str | Path) -> list[SegmentRecord]:
    """Every segment of the run in ``run`` (a run directory), metrics where its log exists."""
    store = RunStore.open(run)
    try:
        world = EAConfig.from_dict(store.config).reality()
        default = Geometry(world.robot.radius, world.arena.frisbee_radius, world.dt)
        out = []
        for row in store.segments():
            trees = tuple(str(t) for t in row["trees"])
            ids = tuple(store.first_id_of_tree(t) for t in trees)
            metrics = None
            log = _segment_log(store.directory, row.get("log_path"))
            if log is not None:
                metrics = log_metrics(log, default)
            out.append(SegmentRecord(str(run), int(row["segment"]), float(row["t_start"]),
                                     float(row["t_end"]),
                                     None if row["f_real"] is None else float(row["f_real"]),
                                     trees, ids, metrics))
        return out
    finally:
        store.close(status=None)


def _segment_log(run: Path, recorded: str | None) -> Path | None:
    """The segment's log inside the run's own logs folder (the run may have moved since it
    recorded an absolute path), or None when it was not kept."""
    if not recorded:
        return None
    path = run / LOGS_DIR / Path(str(recorded)).name
    return path if path.is_file() else None


def log_metrics(path: str | Path, default: Geometry | None = None) -> dict[str, float]:
    """The behaviour metrics of the trajectory log at ``path`` (sizes from its meta, else
    ``default``, else the built-in world's)."""
    from runtime.config import SimConfig
    from runtime.trajlog import TrajectoryLog

    if default is None:
        world = SimConfig()
        default = Geometry(world.robot.radius, world.arena.frisbee_radius, world.dt)
    log = TrajectoryLog.load(str(path))
    try:
        geometry = Geometry.of_log(log.meta, default)
    except BtlangError as e:
        raise BtlangError(f"{path}: {e}") from None
    return behaviour_metrics(log.poses, log.frisbee, log.wheels, geometry)
