"""Argument types shared by the subcommands: a bad value is bad usage (exit 2), said the same
way by every command (``argument --seconds: expected ...``)."""

from __future__ import annotations

import argparse
import math

from btlang.api.arguments import CONTROL_STEP_S, MAX_SECONDS


def positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected at least 1, got {v}")
    return v


def seed(text: str) -> int:
    """A random seed: a whole number in 0..2**32-1 (argparse type)."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if not 0 <= v < 2**32:
        raise argparse.ArgumentTypeError(f"a seed must be in 0..{2**32 - 1}, got {v}")
    return v


def swarm_size(text: str) -> int:
    """A number of robots: a whole number in 1..MAX_ROBOTS (argparse type)."""
    from runtime.config import MAX_ROBOTS

    v = positive_int(text)
    if v > MAX_ROBOTS:
        raise argparse.ArgumentTypeError(f"expected at most {MAX_ROBOTS} robots, got {v}")
    return v


def positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"expected a positive, finite number, got {text}")
    return v


def duration(text: str) -> float:
    """Simulated seconds: finite, at least one control step."""
    v = positive_float(text)
    if not CONTROL_STEP_S <= v <= MAX_SECONDS:
        raise argparse.ArgumentTypeError(f"expected at least one control step ({CONTROL_STEP_S:g} s) "
                                         f"and at most {MAX_SECONDS:g} s, got {text}")
    return v
