"""One look for every figure of the analysis suite (matplotlib, written atomically).

A figure is written in the format its file name says: ``.png`` (raster, 150 dpi) or ``.svg``
(vector). Axes carry their quantity and unit; the style (sizes, grid, colours) is set here once.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

from btlang.errors import BtlangError, UsageError
from btlang.files import atomic_file

if TYPE_CHECKING:
    from matplotlib.figure import Figure

FORMATS = {".png": "png", ".svg": "svg"}
DPI = 150
STYLE: dict[str, Any] = {
    "font.size": 9,
    "axes.titlesize": 10,
    "axes.labelsize": 9,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "legend.fontsize": 8,
    "figure.figsize": (6.4, 4.4),
    "svg.hashsalt": "btlang",  # the same figure gives the same SVG bytes
}
# Colours of the trees of one figure, in order (matplotlib's tab10).
COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink",
           "tab:gray", "tab:olive", "tab:cyan")


def figure_format(path: str) -> str:
    """The matplotlib format for ``path`` (bad usage for another suffix)."""
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise UsageError(f"{path}: a figure is written as .png or .svg, not {suffix or 'no suffix'!r}")
    return FORMATS[suffix]


@contextmanager
def new_figure(ncols: int = 1, nrows: int = 1, width: float | None = None,
               height: float | None = None) -> Iterator[tuple[Figure, Any]]:
    """``(figure, axes)`` in the suite's style (``axes`` is one Axes or an array of them); the
    figure is closed when the block ends."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w, h = STYLE["figure.figsize"]
    with plt.rc_context(STYLE):  # type: ignore[arg-type]
        fig, axes = plt.subplots(nrows, ncols, figsize=(width or w * ncols, height or h * nrows),
                                 squeeze=True)
        try:
            yield fig, axes
        finally:
            plt.close(fig)


def save_figure(fig: Figure, path: str) -> None:
    """Write ``fig`` to ``path`` (format from the suffix) in one step."""
    fmt = figure_format(path)
    fig.tight_layout()
    try:
        with atomic_file(path, binary=True) as f:
            fig.savefig(f, format=fmt, dpi=DPI, metadata={"Date": None} if fmt == "svg" else None)
    except OSError as e:
        raise BtlangError(f"{path}: cannot write figure: {e.strerror}") from None
