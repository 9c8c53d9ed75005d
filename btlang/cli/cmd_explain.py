"""``btc explain FILE [--json] [--check N [--ticks T] [--seed S]]``: a tree as a control law.

Reduces the tree, then prints it as a piecewise control law (``btlang.explainer``): each
behaviour with its conditions, in words and as formulas, and the ``vgoal`` and ``vscr`` it
leaves. ``--json`` prints the same law as one JSON object. ``--check N`` draws N random sensor
histories of T ticks and confirms that the law gives the interpreter's registers, wheel speeds,
status and acting node at every tick (exact float32 equality); it prints the first
counterexample and exits 1 otherwise. A law that cannot be stated exactly is an error (exit 1).
"""

from __future__ import annotations

import argparse
import json
import sys

from btlang.errors import UsageError
from btlang.explainer.check import SensorModel, check_law, sensors_json
from btlang.explainer.law import comment_names, explain_tree
from btlang.explainer.report import law_json, law_lines
from btlang.parser.parser import decode, display_name, parse_program, read_source
from runtime.config import RobotModel
from runtime.world import blue_table


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="FILE", help="a .bt file ('-' for stdin)")
    p.add_argument("--json", action="store_true", help="print the law as one JSON object")
    p.add_argument("--check", type=int, default=None, metavar="N",
                   help="check the law against the interpreter on N random sensor histories")
    p.add_argument("--ticks", type=int, default=20, metavar="T", help="ticks per history (default 20)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random histories (default 0)")


def sensor_model(model: RobotModel | None = None) -> SensorModel:
    """The sensors a robot of ``model`` (default: the paper's) gives, for ``--check``."""
    model = model or RobotModel()
    xs, ys = blue_table(model.camera_third_centres)
    return SensorModel(tuple(model.ir_angles), tuple(zip(xs, ys, strict=True)))


def run(args: argparse.Namespace) -> int:
    if args.check is not None and args.check < 1:
        raise UsageError(f"--check must be at least 1, found {args.check}")
    if args.ticks < 1:
        raise UsageError(f"--ticks must be at least 1, found {args.ticks}")
    if not 0 <= args.seed < 2**32:
        raise UsageError(f"--seed must be in 0..2^32-1, found {args.seed}")
    name = display_name(args.file)
    source = decode(read_source(args.file), name)
    tree = parse_program(source, name).root
    law = explain_tree(tree, comment_names(source))
    if args.check is None:
        if args.json:
            print(json.dumps(law_json(law, name), indent=1))
        else:
            print("\n".join(law_lines(law, name)))
        return 0
    result = check_law(law, args.check, args.ticks, args.seed, sensor_model())
    c = result.counterexample
    if c is None:
        text = f"checked {args.check} histories x {args.ticks} ticks: the law matches the interpreter"
        if args.json:
            print(json.dumps({"file": name, "histories": args.check, "ticks": args.ticks, "seed": args.seed,
                              "ok": True}))
        else:
            print(text)
        return 0
    history = [sensors_json(s) for s in c.sensors]
    if args.json:
        print(json.dumps({"file": name, "histories": args.check, "ticks": args.ticks, "seed": args.seed,
                          "ok": False, "history": c.history, "tick": c.tick, "what": c.what,
                          "interpreter": c.interpreter, "law": c.law, "sensors": history,
                          "tick_seed": c.seed}))
    else:
        print(f"counterexample: history {c.history}, tick {c.tick}: {c.what}: the interpreter gives "
              f"{c.interpreter}, the law {c.law}")
        print(f"replay: btc tick {name} --seed {c.seed} --sensors '{json.dumps(history)}'")
    sys.stdout.flush()
    return 1
