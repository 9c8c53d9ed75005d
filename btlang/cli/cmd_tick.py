"""``btc tick FILE --sensors JSON [--ticks N] [--seed S]``: a single-robot debugger.

Ticks the file's tree with the reference interpreter (``btlang.interpreter``) on
given sensor values and prints, per tick, the root status, the wheel speeds,
the writable registers and the acting node (the last one that wrote ``vgoal``,
as ``LINE:op`` with ``LINE`` the line of ``btc show``'s outline) and, for a tree
with memory nodes, their memory (``4:seqm@2``: resumes at its 2nd child;
``7:repeat 1/3``: has counted 1 success of 3).

Sensor values are a JSON object (one tick's inputs, used for every tick) or a
JSON list of objects (one per tick; the last one is held if ``--ticks`` asks
for more), given inline or as a path to a ``.json`` file. Keys, all optional:
``vblue``, ``vup``, ``vattr``, ``vprox`` (``[x, y]``), ``prox`` (8 IR readings
in [0, 1]) and ``blue`` (3 flags: left, centre, right camera thirds). Missing
values are zero, except ``vup`` = [1, 0] (facing +x); when ``prox`` or ``blue``
is given without ``vprox`` or ``vblue``, the vector is derived from it as the
robot's sensors would (docs/language.md). Checking the values and ticking are
``btlang.analysis.ticks``'s, which ``btlang.tick`` calls too.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

from btlang.analysis.ticks import sensor_inputs, ticked
from btlang.errors import BtlangError, UsageError
from btlang.interpreter import Sensors
from btlang.parser import parse_file


def read_sensors(text: str) -> list[Sensors]:
    """The ``--sensors`` value: inline JSON or a path to a JSON file."""
    stripped = text.lstrip()
    if not stripped.startswith(("{", "[")):
        if not os.path.isfile(text):
            if os.path.isdir(text):
                what = f"'{text}' is a directory"
            elif text.endswith(".json") or os.sep in text:
                what = f"no such file '{text}'"
            else:
                what = f"found '{text}'"
            raise BtlangError(f"--sensors: expected a JSON object or list, or a .json file; {what}")
        try:
            with open(text, encoding="utf-8") as f:
                stripped = f.read()
        except (OSError, UnicodeDecodeError) as e:
            raise BtlangError(f"--sensors: cannot read '{text}': {e}") from None
    try:
        value = json.loads(stripped)
    except json.JSONDecodeError as e:
        raise BtlangError(f"--sensors: invalid JSON at line {e.lineno} column {e.colno}: {e.msg}") from None
    except (ValueError, RecursionError) as e:  # nested too deeply, an integer of 5000 digits
        why = str(e).splitlines()[0] if str(e) else "nested too deeply"
        raise BtlangError(f"--sensors: unreadable JSON: {why}") from None
    return sensor_inputs(value)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", metavar="FILE", help="a btlang file ('-' for stdin)")
    parser.add_argument("--sensors", default="{}", metavar="JSON", help="sensor values: JSON or a .json file")
    parser.add_argument("--ticks", type=int, default=None, help="ticks (default: one per sensor entry)")
    parser.add_argument("--seed", type=int, default=0, help="random seed for prob/ifprob (default 0)")
    parser.add_argument("--json", action="store_true", help="print one JSON object per tick")


def run(args: argparse.Namespace) -> int:
    if args.ticks is not None and args.ticks < 1:
        raise UsageError(f"--ticks must be at least 1, found {args.ticks}")
    if not 0 <= args.seed < 2**32:
        raise UsageError(f"--seed must be in 0..2^32-1, found {args.seed}")
    tree = parse_file(args.file).root
    inputs = read_sensors(args.sensors)
    for tick in ticked(tree, inputs, args.ticks, args.seed):
        print(json.dumps(tick.data()) if args.json else tick.text)
    sys.stdout.flush()
    return 0
