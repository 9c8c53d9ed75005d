"""``btc render LOG -o trails.png``: draw robot and frisbee trails from a trajectory log (analysis output).

Like the paper's Figure 3: the arena, one mark per robot per control tick
coloured by the tree node that was acting (last wrote vgoal; grey: none), the
frisbee's path in black (relocations break the line), and the final poses.
"""

from __future__ import annotations

import argparse
import os
from typing import TYPE_CHECKING

import numpy as np

from btlang.cli.outputs import guard_output
from btlang.errors import BtlangError
from btlang.files import atomic_file

if TYPE_CHECKING:
    from runtime.trajlog import TrajectoryLog


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("log", metavar="LOG", help="a trajectory log (.npz) from `btc sim --log`")
    parser.add_argument("-o", "--output", metavar="PNG", default="trails.png", help="image to write")
    parser.add_argument("--dpi", type=int, default=120)


def _node_labels(log: TrajectoryLog) -> dict[int, str]:
    text = log.meta.get("tree")
    if not text:
        return {}
    try:
        from btlang.ast import iter_preorder
        from btlang.parser import parse, to_text

        nodes = list(iter_preorder(parse(text)))
    except BtlangError:
        return {}
    return {i: to_text(n, width=1000).replace("\n", " ")[:40] for i, n in enumerate(nodes) if not n.children}


def render(log: TrajectoryLog, path: str, dpi: int = 120) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Rectangle

    from runtime.config import SimConfig

    cfg = SimConfig()
    hx, hy = cfg.arena.half_x, cfg.arena.half_y
    fig, ax = plt.subplots(figsize=(8, 6.4))
    ax.add_patch(Rectangle((-hx, -hy), 2 * hx, 2 * hy, fill=False, lw=2, color="k"))
    acting = log.acting
    kinds = sorted(set(np.unique(acting).tolist()) - {-1})
    cmap = plt.get_cmap("tab10" if len(kinds) <= 10 else "tab20")
    labels = _node_labels(log)
    pts = log.poses[1:]
    for r in range(log.robots):
        ax.plot(log.poses[:, r, 0], log.poses[:, r, 1], lw=0.3, color="0.7", zorder=1)
    none = acting == -1
    ax.scatter(pts[..., 0][none], pts[..., 1][none], s=2, color="0.6", label="no vgoal write", zorder=2)
    for n, k in enumerate(kinds):
        m = acting == k
        ax.scatter(
            pts[..., 0][m],
            pts[..., 1][m],
            s=2,
            color=cmap(n % cmap.N),
            label=f"[{k}] {labels.get(k, '')}",
            zorder=2,
        )
    fr = log.frisbee.astype(float).copy()
    jumps = np.nonzero(log.relocated)[0] + 1
    for seg in np.split(np.arange(len(fr)), jumps):
        ax.plot(fr[seg, 0], fr[seg, 1], color="k", lw=1.5, zorder=3)
    ax.add_patch(Circle(tuple(fr[-1]), cfg.arena.frisbee_radius, color="tab:blue", alpha=0.5, zorder=3))
    for r in range(log.robots):
        x, y, th = log.poses[-1, r]
        ax.add_patch(Circle((x, y), cfg.robot.radius, fill=False, color="k", lw=0.8, zorder=4))
        ax.plot([x, x + cfg.robot.radius * np.cos(th)], [y, y + cfg.robot.radius * np.sin(th)], "k-", lw=0.8)
    ax.set_xlim(-hx - 0.05, hx + 0.05)
    ax.set_ylim(-hy - 0.05, hy + 0.05)
    ax.set_aspect("equal")
    ax.set_title(
        f"{log.robots} robots, {log.ticks} ticks, sum dx = {log.meta.get('sum_dx', float('nan')):.3f} m"
    )
    ax.legend(loc="upper right", fontsize=7, markerscale=4)
    try:
        with atomic_file(path, binary=True) as f:
            fig.savefig(f, dpi=dpi, format="png")
    finally:
        plt.close(fig)


def run(args: argparse.Namespace) -> int:
    from runtime.trajlog import TrajectoryLog

    if not os.path.exists(args.log):
        raise BtlangError(f"{args.log}: no such file")
    guard_output(args.output, [args.log])
    log = TrajectoryLog.load(args.log)
    try:
        render(log, args.output, args.dpi)
    except OSError as e:
        raise BtlangError(f"{args.output}: cannot write image: {e.strerror}") from None
    print(f"wrote {args.output}")
    return 0
