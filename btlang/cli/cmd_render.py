"""``btc render LOG -o trails.png``: draw robot and frisbee trails from a trajectory log (analysis output).

Like the paper's Figure 3: the arena, one mark per robot per control tick
coloured by the tree node that was acting (last wrote vgoal; grey: none), the
frisbee's path in black (relocations break the line), and the final poses.
"""

from __future__ import annotations

import argparse
import os
from typing import TYPE_CHECKING

from btlang.analysis.figures import figure_format
from btlang.cli.arguments import positive_int
from btlang.errors import BtlangError
from btlang.files import atomic_file
from btlang.outputs import guard_output

if TYPE_CHECKING:
    from runtime.trajlog import TrajectoryLog


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("log", metavar="LOG", help="a trajectory log (.npz) from `btc sim --log`")
    parser.add_argument("-o", "--output", metavar="IMAGE", default="trails.png",
                        help="image to write: .png or .svg (default trails.png)")
    parser.add_argument("--dpi", type=_dpi, default=120,
                        help=f"resolution of a .png (1..{MAX_DPI}, default 120)")


MAX_DPI = 1200  # 8 x 6.4 inches at 1200 dpi is 74 megapixels: past that, memory runs out


def _dpi(text: str) -> int:
    dpi = positive_int(text)
    if dpi > MAX_DPI:
        raise argparse.ArgumentTypeError(f"expected at most {MAX_DPI}, got {dpi}")
    return dpi


def render(log: TrajectoryLog, path: str, dpi: int = 120) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from btlang.analysis.trails import draw_trails, node_labels

    fig, ax = plt.subplots(figsize=(8, 6.4))
    try:
        draw_trails(ax, log, node_labels(log))
        with atomic_file(path, binary=True) as f:
            fig.savefig(f, dpi=dpi, format=figure_format(path))
    finally:
        plt.close(fig)


def run(args: argparse.Namespace) -> int:
    from runtime.trajlog import TrajectoryLog

    if not os.path.exists(args.log):
        raise BtlangError(f"{args.log}: no such file")
    guard_output(args.output, [args.log])
    figure_format(args.output)  # a suffix it cannot write is bad usage, before anything is read
    log = TrajectoryLog.load(args.log)
    try:
        render(log, args.output, args.dpi)
    except OSError as e:
        raise BtlangError(f"{args.output}: cannot write image: {e.strerror}") from None
    print(f"wrote {args.output}")
    return 0
