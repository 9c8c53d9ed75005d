"""One robot's tree ticked on given sensor values (``btc tick``, ``btlang.tick``): the single-robot
debugger.

The reference interpreter (``btlang.interpreter``) ticks the tree; each tick gives a ``Tick``: the
root status, the wheel speeds, the writable registers, the acting node (the last one that wrote
``vgoal``, by preorder index) and the memory of the ``seqm``/``selm``/``repeat`` nodes, with
``btc tick``'s line (``text``) and JSON object (``data()``).

Sensor values are one tick's inputs (a mapping, used for every tick) or a list of them (one per
tick; the last is held when more ticks are asked for). Keys, all optional: ``vblue``, ``vup``,
``vattr``, ``vprox`` (``[x, y]``), ``prox`` (8 IR readings in [0, 1]) and ``blue`` (3 flags: left,
centre, right camera thirds). Missing values are zero, except ``vup`` = [1, 0] (facing +x); when
``prox`` or ``blue`` is given without ``vprox`` or ``vblue``, the vector is derived from it as the
robot's sensors would (docs/language.md). Bad values are a ``BtlangError`` naming ``where`` they
came from (``--sensors``, or ``sensors entry 2`` for the third tick's).
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from btlang.ast import FlatNode, Node, flatten
from btlang.errors import BtlangError
from btlang.f32math import REG_LIMIT, cos_sin_deg
from btlang.interpreter import Interpreter, Sensors, TickResult
from btlang.nodes import STATUS_NAMES, WRITABLE
from runtime.config import RobotModel
from runtime.world import blue_table

f32 = np.float32
VECTOR_KEYS = ("vblue", "vup", "vattr", "vprox")
SENSOR_KEYS = (*VECTOR_KEYS, "prox", "blue")
LIMIT = float(REG_LIMIT)  # sensor components are bounded like registers, so nothing overflows
WHERE = "--sensors"  # what btc tick calls the sensor values in its messages


def fmt(x: np.float32) -> str:
    """Shortest text that reads back as the same float32."""
    return np.format_float_positional(f32(x), unique=True, trim="-")


def _num(x: np.float32) -> float:
    """The float64 whose shortest text is the float32's (0.13, not 0.12999999523)."""
    return float(fmt(x))


def _shown(value: object) -> str:
    try:
        return json.dumps(value)
    except (TypeError, ValueError):  # not a JSON value (only from Python, never from btc tick)
        return repr(value)


def _bad(index: int | None, message: str, where: str) -> BtlangError:
    place = where if index is None else f"{where} entry {index}"
    return BtlangError(f"{place}: {message}")


def _is_list(value: object, n: int) -> bool:
    return isinstance(value, (list, tuple)) and len(value) == n


def _bounded(v: object) -> bool:
    """A number (not a bool) within the register bounds."""
    if isinstance(v, (np.integer, np.floating)):
        v = v.item()
    return isinstance(v, (int, float)) and not isinstance(v, bool) and abs(v) <= LIMIT


def _numbers(value: object, n: int, key: str, index: int | None, where: str) -> list[float]:
    if isinstance(value, (list, tuple)) and len(value) == n and all(_bounded(v) for v in value):
        return [float(v) for v in value]
    found = _shown(value)
    raise _bad(index, f"'{key}' must be a list of {n} numbers within +-{LIMIT:g}, found {found}", where)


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


def sensors_from_json(d: object, index: int | None = None, model: RobotModel | None = None,
                      where: str = WHERE) -> Sensors:
    """One tick's ``Sensors`` from a mapping of sensor values (tick ``index`` of a list)."""
    model = model or RobotModel()
    if not isinstance(d, Mapping):
        raise _bad(index, f"expected a JSON object of sensor values, found {_shown(d)[:40]}", where)
    unknown = [k for k in d if k not in SENSOR_KEYS]
    if unknown:
        raise _bad(index, f"unknown sensor '{unknown[0]}' (expected {', '.join(SENSOR_KEYS)})", where)
    s = Sensors()
    for key in VECTOR_KEYS:
        if key in d:
            x, y = _numbers(d[key], 2, key, index, where)
            setattr(s, key, (f32(x), f32(y)))
    if "prox" in d:
        readings = _numbers(d["prox"], 8, "prox", index, where)
        if not all(0.0 <= p <= 1.0 for p in readings):
            raise _bad(index, f"'prox' readings must be in [0, 1], found {_shown(d['prox'])}", where)
        s.prox = tuple(f32(p) for p in readings)
        if "vprox" not in d:
            s.vprox = derived_vprox(s.prox, model)
    if "blue" in d:
        flags = d["blue"]
        if not (_is_list(flags, 3) and all(v in (0, 1) for v in flags)):
            found = _shown(flags)
            raise _bad(index, f"'blue' must be a list of 3 flags (true/false or 1/0), found {found}", where)
        s.blue = tuple(bool(v) for v in flags)  # type: ignore[assignment]
        if "vblue" not in d:
            s.vblue = derived_vblue(s.blue, model)
    return s


def sensor_inputs(value: object, where: str = WHERE) -> list[Sensors]:
    """Every tick's ``Sensors`` from one mapping of sensor values or a non-empty list of them."""
    if isinstance(value, (list, tuple)):
        if not value:
            raise BtlangError(f"{where}: the list of ticks is empty")
        return [sensors_from_json(v, i, where=where) for i, v in enumerate(value)]
    return [sensors_from_json(value, where=where)]


@dataclass(frozen=True)
class Tick:
    """One tick of one robot's tree. ``status``: ``S``, ``F`` or ``R``; ``left`` and ``right``: the
    wheel speeds (m/s); ``vgoal`` and ``vscr``: the writable registers after the tick; ``acting``:
    the preorder index of the last node that wrote ``vgoal`` (-1: none), line ``acting + 1`` of
    ``btc show``'s outline; ``memory``: ``{preorder index: value}`` of the memory nodes that hold
    one (a seqm/selm's child to resume at, from 0; a repeat's successes counted). Numbers are the
    float32 values as their shortest text reads (0.13, not 0.12999999523). ``text``: ``btc
    tick``'s line (``str()``); ``data()``: ``btc tick --json``'s object."""

    tick: int
    status: str
    left: float
    right: float
    vgoal: tuple[float, float]
    vscr: tuple[float, float]
    acting: int
    memory: Mapping[int, int] = field(hash=False)
    text: str = field(repr=False, compare=False)

    def data(self) -> dict[str, Any]:
        """The JSON object ``btc tick --json`` prints for this tick."""
        return {"tick": self.tick, "status": self.status, "left": self.left, "right": self.right,
                "vgoal": list(self.vgoal), "vscr": list(self.vscr), "acting": self.acting,
                **({"memory": {str(i): v for i, v in self.memory.items()}} if self.memory else {})}

    def __str__(self) -> str:
        return self.text


def memory_text(flat: tuple[FlatNode, ...], memory: Mapping[int, int]) -> str:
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


def tick_line(t: int, r: TickResult, ops: Sequence[str], memory: str = "") -> str:
    """``btc tick``'s line for tick ``t``."""
    regs = "  ".join(f"{name} ({fmt(r.regs[name][0])}, {fmt(r.regs[name][1])})" for name in WRITABLE)
    acting = f"{r.acting + 1}:{ops[r.acting]}" if r.acting >= 0 else "-"
    return (
        f"tick {t}  status {STATUS_NAMES[r.status]}  left {fmt(r.left)}  right {fmt(r.right)}  "
        f"{regs}  acting {acting}" + (f"  memory {memory}" if memory else "")
    )


def ticked(tree: Node, inputs: Sequence[Sensors], ticks: int | None = None, seed: int = 0) -> Iterator[Tick]:
    """``tree`` ticked ``ticks`` times (default one per input) from a fresh robot state, tick t on
    ``inputs[t]`` (the last one held), ``prob``/``ifprob`` drawn with ``seed``."""
    interp = Interpreter(tree)
    state = interp.new_state()
    flat = flatten(tree)
    ops = [f.node.op for f in flat]
    for t in range(len(inputs) if ticks is None else ticks):
        r = interp.tick(state, inputs[min(t, len(inputs) - 1)], seed=seed, tick=t)
        vgoal, vscr = ((_num(r.regs[name][0]), _num(r.regs[name][1])) for name in ("vgoal", "vscr"))
        yield Tick(t, STATUS_NAMES[r.status], _num(r.left), _num(r.right), vgoal, vscr, r.acting,
                   dict(sorted(state.memory.items())), tick_line(t, r, ops, memory_text(flat, state.memory)))
