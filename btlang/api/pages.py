"""The HTML pages: a simulation's or a run segment's replay (``btlang.view``, docs/view.md) and a
run's report (``btlang.report``; docs/api.md).

``btc view`` and ``btc report`` without the terminal: the same self-contained pages
(``btlang.analysis.replay``, ``btlang.analysis.report``), for a ``TrajectoryLog`` in memory
(``simulate(..., logs=1).logs[0]``), a ``.npz`` log or a run.
"""

from __future__ import annotations

import os
from pathlib import Path

from btlang.api import arguments as check
from btlang.api.runs import Run
from btlang.ast import Node
from btlang.errors import BtlangError, UsageError
from runtime.trajlog import TrajectoryLog

__all__ = ["report", "view"]


def view(source: TrajectoryLog | Run | str | os.PathLike[str], path: str | os.PathLike[str], *,
         tree: Node | None = None, segment: int | None = None) -> Path:
    """Write ``btc view``'s replay page of ``source`` to ``path`` (one self-contained .html file:
    the arena, the trails, each robot's tree with the node acting highlighted, a time slider) and
    return its path. ``source``: a ``TrajectoryLog``, the path of a ``.npz`` log, or a run (a
    ``Run`` or its directory: the real-swarm segment ``segment``, default the last one whose log
    the run kept, each robot with its own evolved tree). ``tree``: for a log, the tree every robot
    ran (default: the one the log names). Raises ``UsageError`` for bad arguments and
    ``BtlangError`` for a source that cannot be shown."""
    from btlang.analysis.replay import build_page, of_log, of_run, of_trajectory, source_run
    from btlang.outputs import check_writable, guard_output, guard_page

    out = check.path("path", path)
    if tree is not None:
        check.tree("tree", tree)
    if segment is not None:
        check.whole("segment", segment)
    if isinstance(source, Run):
        source = source.directory
    if isinstance(source, TrajectoryLog):
        if segment is not None:
            raise UsageError("segment is for a run")
        guard_output(out)
        check_writable(out)
        replay = of_trajectory(source, tree)
    else:
        where = check.path("source", source)
        directory = source_run(where)
        if directory is not None:
            if tree is not None:
                raise UsageError("tree is for a log; a run names each robot's tree itself")
            guard_page(out, directory, [where], "the replay")
            replay = of_run(str(directory), segment)
        else:
            if segment is not None:
                raise UsageError("segment is for a run")
            guard_output(out, [where])
            check_writable(out)
            replay = of_log(where) if tree is None else of_trajectory(TrajectoryLog.load(where), tree, where)
    return _written(out, build_page(replay))


def report(run: Run | str | os.PathLike[str], path: str | os.PathLike[str], *, simulate: bool = True) -> Path:
    """Write ``btc report``'s page about ``run`` (a ``Run`` or its directory) to ``path`` (one
    self-contained .html file: settings, the EA's and the real swarm's curves, Table 2's rows, the
    champion's tree diagram, reduction and explanation, its behaviour and studies) and return its
    path. ``simulate=False`` (``--no-sim``) leaves out what needs new simulations. Raises
    ``BtlangError`` for a directory that is not a run."""
    from btlang.analysis.report import build_report
    from btlang.analysis.segments import run_directory
    from btlang.evolution.store import DB_NAME
    from btlang.outputs import guard_page

    out = check.path("path", path)
    check.flag("simulate", simulate)
    directory = run_directory(run.directory if isinstance(run, Run) else check.path("run", run))
    guard_page(out, directory, [str(directory / DB_NAME)], "the report")
    return _written(out, build_report(directory, simulate=simulate))


def _written(out: str, page: str) -> Path:
    from btlang.files import atomic_write

    try:
        atomic_write(out, page)
    except OSError as e:
        raise BtlangError(f"{out}: cannot write: {e.strerror}") from None
    return Path(out)
