"""Robot and frisbee trails of a trajectory log, drawn like the paper's Figure 3 (``btc render``,
``btc report``).

The arena, one mark per robot per control tick coloured by the tree node that was acting (last
wrote vgoal; grey: none), the frisbee's path in black (relocations break the line), and the final
poses. ``labels`` names each acting node in the legend (``btc render``: the node's text; ``btc
report``: the behaviours of the champion's law that end in it).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from btlang.errors import BtlangError

if TYPE_CHECKING:
    from runtime.trajlog import TrajectoryLog


def node_labels(log: TrajectoryLog) -> dict[int, str]:
    """The text (40 characters at most) of each leaf of the log's tree (its meta ``tree``), by
    preorder index; {} when the log names no tree or it does not parse."""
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


def draw_trails(ax: Any, log: TrajectoryLog, labels: Mapping[int, str] | None = None,
                title: str | None = None) -> None:
    """Draw ``log``'s trails onto the matplotlib axes ``ax`` (legend entries ``[k] LABEL``)."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Rectangle

    from runtime.config import SimConfig

    labels = labels or {}
    cfg = SimConfig()
    hx, hy = cfg.arena.half_x, cfg.arena.half_y
    ax.add_patch(Rectangle((-hx, -hy), 2 * hx, 2 * hy, fill=False, lw=2, color="k"))
    acting = log.acting
    kinds = sorted(set(np.unique(acting).tolist()) - {-1})
    cmap = plt.get_cmap("tab10" if len(kinds) <= 10 else "tab20")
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
    if title is None:
        sum_dx = log.meta.get("sum_dx", float("nan"))
        title = f"{log.robots} robots, {log.ticks} ticks, sum dx = {sum_dx:.3f} m"
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=7, markerscale=4)
