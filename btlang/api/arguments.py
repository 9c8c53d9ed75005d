"""Checks of what a caller hands the public API (``btlang.api``): a value of the wrong kind or out
of range is a ``UsageError`` naming the argument, raised before any work is done, so that a script
never sees an ``AttributeError`` or ``KeyError`` from deep inside a stage."""

from __future__ import annotations

import math
import os
from typing import TYPE_CHECKING, Any

from btlang.ast import Node
from btlang.errors import UsageError

if TYPE_CHECKING:
    from runtime.config import SimConfig

CONTROL_STEP_S = 0.1  # runtime.config.SimConfig.dt: the shortest run is one control step
MAX_SECONDS = 1e7  # about four months of simulated time: far beyond any run


def tree(name: str, value: Any) -> Node:
    """``value`` if it is a tree (``btlang.parse``/``btlang.load`` make them)."""
    if not isinstance(value, Node):
        raise UsageError(f"{name} must be a tree (from btlang.parse or btlang.load), "
                         f"got {type(value).__name__}")
    return value


def whole(name: str, value: Any, low: int = 1, high: int | None = None) -> int:
    """``value`` if it is an int (not a bool) in ``low..high``."""
    if type(value) is not int:
        raise UsageError(f"{name} must be a whole number, got {value!r:.40}")
    if value < low or (high is not None and value > high):
        span = f"{low}..{high}" if high is not None else f"{low} or more"
        raise UsageError(f"{name} must be {span}, got {value}")
    return value


def seed(name: str, value: Any) -> int:
    """``value`` if it is a seed: a whole number in 0..2**32-1 (the simulator's random keys)."""
    return whole(name, value, low=0, high=2**32 - 1)


def number(name: str, value: Any, low: float, high: float) -> float:
    """``value`` as a float if it is a real number in ``[low, high]``."""
    if type(value) not in (int, float) or not low <= value <= high:
        raise UsageError(f"{name} must be a number in [{low:g}, {high:g}], got {value!r:.40}")
    return float(value)


def finite(name: str, value: Any) -> float:
    """``value`` as a float if it is a finite real number."""
    if type(value) not in (int, float) or not math.isfinite(value):
        raise UsageError(f"{name} must be a finite number, got {value!r:.40}")
    return float(value)


def positive(name: str, value: Any) -> float:
    """``value`` as a float if it is a finite real number above 0."""
    if type(value) not in (int, float) or not (math.isfinite(value) and value > 0):
        raise UsageError(f"{name} must be a positive number, got {value!r:.40}")
    return float(value)


def flag(name: str, value: Any) -> bool:
    """``value`` if it is True or False."""
    if type(value) is not bool:
        raise UsageError(f"{name} must be True or False, got {value!r:.40}")
    return value


def world(config: Any) -> SimConfig:
    """``config`` if it is a ``SimConfig``; ``SimConfig()`` (nine robots, 60 s, the built-in model)
    for None."""
    from runtime.config import SimConfig

    return SimConfig() if config is None else instance("config", config, SimConfig, "btlang.SimConfig(...)")


def path(name: str, value: Any) -> str:
    """``value`` as a path string (a ``str`` or ``os.PathLike``)."""
    if not isinstance(value, (str, os.PathLike)):
        raise UsageError(f"{name} must be a path (str or pathlib.Path), got {type(value).__name__}")
    return os.fspath(value)


def figure_path(value: Any) -> str:
    """``value`` as the path of a figure to write: a ``.png`` or ``.svg`` path that is neither a
    file of a run folder nor an SQLite database (``btlang.outputs.guard_output``), and writable."""
    from btlang.analysis.figures import figure_format
    from btlang.outputs import check_writable, guard_output

    where = path("path", value)
    figure_format(where)
    guard_output(where)
    check_writable(where)
    return where


def instance(name: str, value: Any, kind: type, how: str) -> Any:
    """``value`` if it is a ``kind`` (``how``: what to build one with)."""
    if not isinstance(value, kind):
        raise UsageError(f"{name} must be a {kind.__name__} ({how}), got {type(value).__name__}")
    return value


def engine(engine: Any, address: Any, engines: tuple[str, ...] = ("local", "ray")) -> str:
    """``engine`` if it is one of ``engines``, checked with its ``address`` (a ``str``, and only
    with ``engine="ray"``)."""
    if engine not in engines:
        raise UsageError(f"engine must be one of {', '.join(map(repr, engines))}, got {engine!r:.40}")
    if address is not None:
        if not isinstance(address, str):
            raise UsageError(f"address must be a str (HOST:PORT), got {type(address).__name__}")
        if engine != "ray":
            raise UsageError("address needs engine='ray'")
    return engine


def reachable_engine(value: Any, address: Any) -> str:
    """``engine(value, address)``, then, with an address, that a cluster answers there (a
    ``BtlangError`` before any work otherwise): the checks of a study's ``engine=``/``address=``."""
    chosen = engine(value, address)
    if address is not None:
        from btlang.evolution.ray_engine import check_address

        check_address(address)
    return chosen
