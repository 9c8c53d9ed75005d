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
robot's sensors would (docs/language.md).
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

from btlang.ast import FlatNode, flatten
from btlang.errors import BtlangError, UsageError
from btlang.f32math import REG_LIMIT, cos_sin_deg
from btlang.interpreter import Interpreter, Sensors, TickResult
from btlang.nodes import STATUS_NAMES, WRITABLE
from btlang.parser import parse_file
from runtime.config import RobotModel
from runtime.world import blue_table

f32 = np.float32
VECTOR_KEYS = ("vblue", "vup", "vattr", "vprox")
SENSOR_KEYS = (*VECTOR_KEYS, "prox", "blue")
LIMIT = float(REG_LIMIT)  # sensor components are bounded like registers, so nothing overflows


def fmt(x: np.float32) -> str:
    """Shortest text that reads back as the same float32."""
    return np.format_float_positional(f32(x), unique=True, trim="-")


def _bad(index: int | None, message: str) -> BtlangError:
    where = "--sensors" if index is None else f"--sensors entry {index}"
    return BtlangError(f"{where}: {message}")


def _numbers(value: object, n: int, key: str, index: int | None) -> list[float]:
    if isinstance(value, list) and len(value) == n:
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) and abs(v) <= LIMIT for v in value):
            return [float(v) for v in value]
    found = json.dumps(value)
    raise _bad(index, f"'{key}' must be a list of {n} numbers within +-{LIMIT:g}, found {found}")


def derived_vprox(prox: tuple[np.float32, ...], model: RobotModel) -> tuple[np.float32, np.float32]:
    """Sum of P_i * (cos q_i, sin q_i) over the IR sensors, in float32."""
    x = y = f32(0.0)
    for p, q in zip(prox, model.ir_angles, strict=True):
        cos_q, sin_q = cos_sin_deg(q)
        x = f32(x + f32(p * cos_q))
        y = f32(y + f32(p * sin_q))
    return x, y


def derived_vblue(blue: tuple[bool, bool, bool], model: RobotModel) -> tuple[np.float32, np.float32]:
    """vblue as the simulator derives it from the lit camera thirds (left, centre, right)."""
    xs, ys = blue_table(model.camera_third_centres)
    bits = sum(1 << i for i, seen in enumerate(blue) if seen)
    return f32(xs[bits]), f32(ys[bits])


def sensors_from_json(d: object, index: int | None = None, model: RobotModel | None = None) -> Sensors:
    model = model or RobotModel()
    if not isinstance(d, dict):
        raise _bad(index, f"expected a JSON object of sensor values, found {json.dumps(d)[:40]}")
    unknown = [k for k in d if k not in SENSOR_KEYS]
    if unknown:
        raise _bad(index, f"unknown sensor '{unknown[0]}' (expected {', '.join(SENSOR_KEYS)})")
    s = Sensors()
    for key in VECTOR_KEYS:
        if key in d:
            x, y = _numbers(d[key], 2, key, index)
            setattr(s, key, (f32(x), f32(y)))
    if "prox" in d:
        readings = _numbers(d["prox"], 8, "prox", index)
        if not all(0.0 <= p <= 1.0 for p in readings):
            raise _bad(index, f"'prox' readings must be in [0, 1], found {json.dumps(d['prox'])}")
        s.prox = tuple(f32(p) for p in readings)
        if "vprox" not in d:
            s.vprox = derived_vprox(s.prox, model)
    if "blue" in d:
        flags = d["blue"]
        if not (isinstance(flags, list) and len(flags) == 3 and all(v in (0, 1) for v in flags)):
            found = json.dumps(flags)
            raise _bad(index, f"'blue' must be a list of 3 flags (true/false or 1/0), found {found}")
        s.blue = tuple(bool(v) for v in flags)  # type: ignore[assignment]
        if "vblue" not in d:
            s.vblue = derived_vblue(s.blue, model)
    return s


def read_sensors(text: str) -> list[Sensors]:
    """The ``--sensors`` value: inline JSON or a path to a JSON file."""
    stripped = text.lstrip()
    if not stripped.startswith(("{", "[")):
        if not os.path.isfile(text):
            raise BtlangError(f"--sensors: expected a JSON object or list, or a .json file; found '{text}'")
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
    if isinstance(value, list):
        if not value:
            raise BtlangError("--sensors: the list of ticks is empty")
        return [sensors_from_json(v, i) for i, v in enumerate(value)]
    return [sensors_from_json(value)]


def memory_text(flat: tuple[FlatNode, ...], memory: dict[int, int]) -> str:
    """The memory of every seqm/selm/repeat node, by outline line (as ``btc show`` numbers
    them): ``4:seqm@2`` resumes at its 2nd child, ``7:repeat 1/3`` has counted 1 of 3."""
    parts = []
    for f in flat:
        if not f.node.kind.memory:
            continue
        m = memory.get(f.index, 0)
        if f.node.op == "repeat":
            parts.append(f"{f.index + 1}:repeat {m}/{int(f.node.args[0])}")
        else:
            parts.append(f"{f.index + 1}:{f.node.op}@{m + 1}")
    return " ".join(parts)


def tick_line(t: int, r: TickResult, ops: list[str], memory: str = "") -> str:
    regs = "  ".join(f"{name} ({fmt(r.regs[name][0])}, {fmt(r.regs[name][1])})" for name in WRITABLE)
    acting = f"{r.acting + 1}:{ops[r.acting]}" if r.acting >= 0 else "-"
    return (
        f"tick {t}  status {STATUS_NAMES[r.status]}  left {fmt(r.left)}  right {fmt(r.right)}  "
        f"{regs}  acting {acting}" + (f"  memory {memory}" if memory else "")
    )


def _num(x: np.float32) -> float:
    """The float64 whose shortest text is the float32's (0.13, not 0.12999999523)."""
    return float(fmt(x))


def tick_json(t: int, r: TickResult, memory: dict[int, int] | None = None) -> str:
    return json.dumps(
        {
            "tick": t,
            "status": STATUS_NAMES[r.status],
            "left": _num(r.left),
            "right": _num(r.right),
            **{name: [_num(r.regs[name][0]), _num(r.regs[name][1])] for name in WRITABLE},
            "acting": r.acting,
            **({"memory": {str(i): v for i, v in sorted(memory.items())}} if memory else {}),
        }
    )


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
    ticks = args.ticks if args.ticks is not None else len(inputs)
    interp = Interpreter(tree)
    state = interp.new_state()
    flat = flatten(tree)
    ops = [f.node.op for f in flat]
    for t in range(ticks):
        result = interp.tick(state, inputs[min(t, len(inputs) - 1)], seed=args.seed, tick=t)
        if args.json:
            print(tick_json(t, result, state.memory))
        else:
            print(tick_line(t, result, ops, memory_text(flat, state.memory)))
    sys.stdout.flush()
    return 0
