"""Progress of long studies, and stopping them cleanly.

``progress(total, what)`` is a rich progress bar on standard error (shown only when standard
error is a terminal, so logs and tests stay clean); its ``advance(n)`` moves it. ``stoppable()``
turns SIGTERM into ``KeyboardInterrupt`` for the block, so ``kill`` stops a study as Ctrl-C does:
the command prints "interrupted", exits 130 and writes nothing (every output is written whole, at
the end).
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Protocol


class Advance(Protocol):
    def __call__(self, n: int = 1) -> None: ...


@contextmanager
def progress(total: int, what: str, enabled: bool | None = None) -> Iterator[Advance]:
    """A bar of ``total`` steps labelled ``what``; yields ``advance(n=1)``."""
    if enabled is None:
        enabled = sys.stderr.isatty()
    if not enabled:
        yield lambda n=1: None
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn())
    with Progress(*columns, console=Console(stderr=True), transient=True) as bar:
        task = bar.add_task(what, total=total)
        yield lambda n=1: bar.advance(task, n)


@contextmanager
def stoppable() -> Iterator[None]:
    """SIGTERM raises KeyboardInterrupt inside the block (main thread only; elsewhere a no-op)."""
    def stop(signum: int, frame: FrameType | None) -> None:
        raise KeyboardInterrupt

    try:
        previous = signal.signal(signal.SIGTERM, stop)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
