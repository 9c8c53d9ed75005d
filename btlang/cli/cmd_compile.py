"""``btc compile FILE -o OUT.py``: emit the specialised Taichi simulator for one tree (code generation).

OUT.py is a complete, importable module (import it after ``ti.init``): the
physics and sensors of the default configuration (or ``--robots``/``--profile``, and
``--model FILE``'s robot, arena, controller and physics numbers)
and one ``ti.func`` per tree node, with a header naming the tree and the tool
that produced it (``runtime.world.tree_module_source``, which ``btlang.generated_code``
calls too). Without ``-o`` the source goes to standard output.
"""

from __future__ import annotations

import argparse
import sys

from btlang.errors import UsageError
from btlang.outputs import guard_output, write_text_atomic
from btlang.parser import parse_file
from runtime.config import MAX_ROBOTS, PROFILES, SimConfig, load_model
from runtime.world import COMPILE_SLOTS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", metavar="FILE", help="a .bt file")
    parser.add_argument("-o", "--output", metavar="OUT.py", help="where to write the source (default stdout)")
    parser.add_argument("--robots", type=int, default=SimConfig().robots, help="swarm size (default 9)")
    parser.add_argument("--profile", choices=sorted(PROFILES), default="fast", help="physics profile")
    parser.add_argument("--sims", type=int, default=COMPILE_SLOTS,
                        help=f"simulation slots to allocate (default {COMPILE_SLOTS})")
    parser.add_argument("--model", metavar="FILE",
                        help="a JSON model file overriding robot, arena, controller and physics numbers")


def run(args: argparse.Namespace) -> int:
    from runtime.world import tree_module_source

    if args.output:
        guard_output(args.output, [args.file, args.model])
    tree = parse_file(args.file).root
    if not 1 <= args.robots <= MAX_ROBOTS or args.sims < 1:
        raise UsageError(f"--robots must be 1..{MAX_ROBOTS} and --sims at least 1")
    model = load_model(args.model) if args.model else None
    config = SimConfig(robots=args.robots, profile=args.profile).with_model(model)
    src = tree_module_source(tree, config, args.sims, args.file, args.model)
    if not args.output:
        sys.stdout.write(src)
        return 0
    write_text_atomic(args.output, src)
    print(f"wrote {args.output} ({src.count(chr(10))} lines)")
    return 0
