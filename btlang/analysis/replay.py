"""An interactive replay of a trajectory log in the browser (``btc view``; docs/view.md).

One self-contained HTML file: the page (``replay.html`` beside this module, its script and style
inline) with the log's arrays embedded as base64 typed arrays, and the tree each robot ran as an
outline (line N = preorder node N-1, the index of the log's ``acting`` array). The page draws the
arena, animates robots and frisbee, colours trails by the acting node, and lights the acting node
of the selected robot in its tree. Nothing is fetched: it opens offline from a file.

Frame t (0..T) shows the poses ``poses[t]``; for t < T also what tick t did from there (the acting
node ``acting[t]``, the root status, the wheel speeds); trails hold the marks of ticks before t,
each at the pose it led to, coloured by its acting node, as ``btc render`` draws them.
"""

from __future__ import annotations

import base64
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from btlang.ast import Node, iter_with_paths, node_count
from btlang.errors import BtlangError

if TYPE_CHECKING:
    from runtime.trajlog import TrajectoryLog

TEMPLATE = Path(__file__).with_name("replay.html")
DATA_MARK = "@@REPLAY_DATA@@"
EXPLAIN_MAX_NODES = 64  # larger trees (unreduced champions) are shown without behaviour names


@dataclass(frozen=True)
class Replay:
    """What one page shows: a log, the distinct trees its robots ran (``robot_tree[r]`` indexes
    ``trees``; -1: unknown), a title and where the log came from."""

    log: TrajectoryLog
    trees: tuple[Node, ...]
    robot_tree: tuple[int, ...]
    title: str
    source: str


def tree_problem(tree: Node, log: TrajectoryLog, robots: Sequence[int]) -> str | None:
    """Why ``tree`` cannot be the tree the ``robots`` of ``log`` ran (an acting index beyond its
    nodes), or None."""
    acting = log.acting[:, list(robots)]
    top = int(acting.max()) if acting.size else -1
    n = node_count(tree)
    if top >= n:
        return f"the log's acting array names node {top}, but the tree has {n} nodes (0..{n - 1})"
    return None


def for_log(log: TrajectoryLog, tree: Node | None, title: str, source: str) -> Replay:
    """Every robot of ``log`` ran ``tree`` (None: the log names no tree the page can show)."""
    if tree is None:
        return Replay(log, (), (-1,) * log.robots, title, source)
    return Replay(log, (tree,), (0,) * log.robots, title, source)


def for_robots(log: TrajectoryLog, robot_trees: Sequence[Node | None], title: str, source: str) -> Replay:
    """Robot r of ``log`` ran ``robot_trees[r]`` (a real-swarm segment: each robot its own)."""
    if len(robot_trees) != log.robots:
        raise BtlangError(f"{source}: {len(robot_trees)} trees recorded for a log of {log.robots} robots")
    trees: list[Node] = []
    index: list[int] = []
    for t in robot_trees:
        if t is None:
            index.append(-1)
            continue
        if t not in trees:
            trees.append(t)
        index.append(trees.index(t))
    return Replay(log, tuple(trees), tuple(index), title, source)


def _b64(array: np.ndarray, dtype: str) -> str:
    return base64.b64encode(np.ascontiguousarray(array, dtype=dtype).tobytes()).decode("ascii")


def _rows(tree: Node) -> list[tuple[int, str]]:
    from btlang.parser import node_label

    return [(len(path), node_label(n)) for path, n in iter_with_paths(tree)]


def _positive(meta: dict[str, Any], key: str, default: float) -> float:
    """``meta[key]`` when it is a positive finite number (a log's meta is not trusted), else
    ``default``."""
    v = meta.get(key)
    if not isinstance(v, (int, float)) or isinstance(v, bool):
        return default
    try:
        f = float(v)
    except OverflowError:  # an integer of hundreds of digits
        return default
    return f if math.isfinite(f) and f > 0 else default


def behaviour_names(tree: Node) -> dict[int, str]:
    """The behaviours of ``tree``'s control law (``btc explain``, on the tree as run, unreduced,
    so the indices are the log's) acting through each node: {preorder index: "B1/B3"}; {} when
    the tree is larger than ``EXPLAIN_MAX_NODES`` or its law cannot be stated exactly."""
    from btlang.explainer.law import explain_tree

    if node_count(tree) > EXPLAIN_MAX_NODES:
        return {}
    try:
        law = explain_tree(tree, reduce=False)
    except BtlangError:
        return {}
    names: dict[int, list[str]] = {}
    for b in law.behaviours:
        if b.acting >= 0:
            names.setdefault(b.acting, []).append(b.name)
    return {k: "/".join(v) for k, v in names.items()}


def page_data(replay: Replay) -> dict[str, Any]:
    """The JSON the page reads (docs/view.md lists its fields)."""
    from runtime.config import SimConfig

    log = replay.log
    world = SimConfig()
    meta = log.meta
    return {
        "title": replay.title,
        "source": replay.source,
        "ticks": log.ticks,
        "robots": log.robots,
        "dt": _positive(meta, "dt", world.dt),
        "arena": {"half_x": world.arena.half_x, "half_y": world.arena.half_y},
        "robot_radius": _positive(meta, "robot_radius", world.robot.radius),
        "frisbee_radius": _positive(meta, "frisbee_radius", world.arena.frisbee_radius),
        "poses": _b64(log.poses, "<f4"),
        "frisbee": _b64(log.frisbee, "<f4"),
        "wheels": _b64(log.wheels, "<f4"),
        "acting": _b64(log.acting, "<i2"),
        "status": _b64(log.status, "i1"),
        "relocated": _b64(log.relocated, "u1"),
        "trees": [{"rows": _rows(t), "nodes": node_count(t),
                   "behaviours": {str(k): v for k, v in behaviour_names(t).items()}} for t in replay.trees],
        "robot_tree": list(replay.robot_tree),
    }


def build_page(replay: Replay) -> str:
    """The whole page as one string (the data embedded in the template)."""
    template = TEMPLATE.read_text(encoding="utf-8")
    data = json.dumps(page_data(replay), separators=(",", ":"), allow_nan=False)
    # inside <script type="application/json"> no text may open or close markup ("</script>",
    # "<!--"): every <, > and & is written as its JSON escape, which JSON.parse reads back
    safe = data.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")
    return template.replace(DATA_MARK, safe, 1)


def _describe(log: TrajectoryLog) -> str:
    dt = _positive(log.meta, "dt", 0.1)
    text = f"{log.robots} robots, {log.ticks} ticks ({log.ticks * dt:g} s)"
    sum_dx = log.meta.get("sum_dx")
    if isinstance(sum_dx, float) and math.isfinite(sum_dx):
        text += f", sum dx = {sum_dx:.3f} m"
    return text


def source_run(source: str) -> Path | None:
    """The run directory ``source`` names (a directory holding run.sqlite, or that file), or None
    for a log file; a BtlangError for a path that does not exist or a folder that is not a run."""
    import os

    from btlang.analysis.segments import is_run, run_directory

    if not os.path.exists(source):
        raise BtlangError(f"{source}: no such file or directory")
    if is_run(source):
        return run_directory(source)
    if os.path.isdir(source):
        raise BtlangError(f"{source}: not a run directory (no run.sqlite in it)")
    return None


def of_log(path: str, tree_file: str | None = None) -> Replay:
    """The replay of the trajectory log at ``path`` (``btc sim --log``, a run's segment log):
    the tree from ``tree_file`` when given (it must fit the log), else the one its meta names
    (none when that does not parse or does not fit)."""
    from btlang.parser import parse_file
    from runtime.trajlog import TrajectoryLog

    log = TrajectoryLog.load(path)
    tree = None
    if tree_file is not None:
        tree = parse_file(tree_file).root
        problem = None if log.robots == 0 else tree_problem(tree, log, range(log.robots))
        if problem:
            raise BtlangError(f"{tree_file}: does not fit {path}: {problem}")
    return of_trajectory(log, tree, path)


def of_trajectory(log: TrajectoryLog, tree: Node | None = None, source: str = "<log>") -> Replay:
    """The replay of ``log`` (``source``: where it came from, for the page's title): every robot
    ran ``tree`` when given (it must fit the log), else the tree the log's meta names (none when
    that does not parse or does not fit)."""
    from btlang.parser import parse

    if log.robots == 0:
        raise BtlangError(f"{source}: a log of 0 robots has nothing to replay")
    robots = range(log.robots)
    if tree is not None:
        problem = tree_problem(tree, log, robots)
        if problem:
            raise BtlangError(f"the tree does not fit {source}: {problem}")
    elif isinstance(log.meta.get("tree"), str):
        try:
            tree = parse(log.meta["tree"], f"{source} (its meta's tree)")
        except BtlangError:
            tree = None
        if tree is not None and tree_problem(tree, log, robots):
            tree = None
    return for_log(log, tree, f"{Path(source).name}: {_describe(log)}", source)


def of_run(run: str, segment: int | None = None) -> Replay:
    """The replay of a run's real-swarm segment ``segment`` (default: the last one whose log the
    run kept, ``logs/segment_NN.npz``), each robot with the evolved tree it ran (prefix added)."""
    from btlang.analysis.segments import SegmentRecord
    from btlang.ast import with_prefix
    from btlang.evolution.store import LOGS_DIR, RunStore
    from btlang.parser import parse
    from runtime.trajlog import TrajectoryLog

    directory = Path(run)
    store = RunStore.open(directory)  # only the segment rows: the other segments' logs are not read
    try:
        rows = store.segments()
    finally:
        store.close(status=None)
    segments = [SegmentRecord(run, int(r["segment"]), float(r["t_start"]), float(r["t_end"]),
                              None if r["f_real"] is None else float(r["f_real"]),
                              tuple(str(t) for t in r["trees"]), ()) for r in rows]
    kept = [s for s in segments if (directory / LOGS_DIR / f"segment_{s.segment:02d}.npz").is_file()]
    if segment is None:
        if not kept:
            raise BtlangError(f"{run}: the run kept no real-swarm segment log ({LOGS_DIR}/segment_NN.npz); "
                              "view a simulation instead: btc sim TREE --log LOG, then btc view LOG")
        chosen = kept[-1]
    else:
        found = [s for s in kept if s.segment == segment]
        if not found:
            have = ", ".join(str(s.segment) for s in kept) or "none"
            raise BtlangError(f"{run}: no log of segment {segment} (segments with a log: {have})")
        chosen = found[0]
    path = directory / LOGS_DIR / f"segment_{chosen.segment:02d}.npz"
    log = TrajectoryLog.load(str(path))
    trees: list[Node | None] = []
    for r, text in enumerate(chosen.trees):
        try:
            tree: Node | None = with_prefix(parse(text, f"{run} segment {chosen.segment} robot {r}"))
        except BtlangError:
            tree = None
        if tree is not None and tree_problem(tree, log, [r]):
            tree = None
        trees.append(tree)
    if len(trees) != log.robots:  # a store that disagrees with its own log: show no trees
        trees = [None] * log.robots
    f_real = "" if chosen.f_real is None else f", f_real = {chosen.f_real:.4f}"
    title = (f"{directory.resolve().name}, real-swarm segment {chosen.segment} "
             f"({chosen.t_start:g}–{chosen.t_end:g} s){f_real}: {_describe(log)}")
    return for_robots(log, trees, title, str(path))
