"""``btc``: the command-line driver. Each subcommand lives in its own module
``btlang.cli.cmd_<name>`` exposing ``add_arguments(parser)`` and ``run(args) -> int``.

Exit codes: 0 success, 1 bad input (a ``BtlangError``: printed as
``FILE:LINE:COL: error: MESSAGE`` or ``btc: error: MESSAGE``), 2 bad usage,
130 interrupted. A user never sees a traceback (set ``BTC_TRACEBACK=1`` to
debug btlang itself).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from typing import NoReturn

from btlang import __version__
from btlang.errors import BtlangError, UsageError, shown

# name -> (module, one-line help). Order is the order of `btc --help`.
COMMANDS: dict[str, tuple[str, str]] = {
    "fmt": ("btlang.cli.cmd_fmt", "print trees in canonical form (-i: rewrite files in place)"),
    "check": ("btlang.cli.cmd_check", "validate files and report node counts and depths"),
    "show": ("btlang.cli.cmd_show", "show a tree as a numbered outline or Graphviz DOT"),
    "tick": ("btlang.cli.cmd_tick", "tick a tree on given sensor values (single-robot debugger)"),
    "reduce": ("btlang.cli.cmd_reduce", "simplify a tree with identity rules (--explain)"),
    "explain": ("btlang.cli.cmd_explain", "state a tree as a piecewise control law (--check N verifies it)"),
    "equiv": ("btlang.cli.cmd_equiv", "check two trees behave identically in simulation"),
    "coverage": ("btlang.cli.cmd_coverage", "report nodes never ticked over many simulations"),
    "compile": ("btlang.cli.cmd_compile", "emit the specialised Taichi code for a tree"),
    "sim": ("btlang.cli.cmd_sim", "simulate a swarm running a tree and report fitness"),
    "render": ("btlang.cli.cmd_render", "draw robot and frisbee trails from a trajectory log"),
    "view": ("btlang.cli.cmd_view", "an interactive replay of a log or a run in the browser (one HTML file)"),
    "evolve": ("btlang.cli.cmd_evolve", "evolve frisbee-pushing controllers (island-model GP)"),
    "experiment": ("btlang.cli.cmd_experiment",
                   "the paper's experiment: N independent runs, then Table 2 and Figure 2 (--engine ray)"),
    "island": ("btlang.cli.cmd_island", "run one island that migrates over ZeroMQ"),
    "keys": ("btlang.cli.cmd_keys", "make the swarm's CURVE keys for authenticated migration"),
    "runs": ("btlang.cli.cmd_runs", "query a run store: list, show, best, export, group"),
    "report": ("btlang.cli.cmd_report",
               "one self-contained HTML page about a run (settings, fitness, segments, champion, "
               "explanation)"),
    "metrics": ("btlang.cli.cmd_metrics", "behaviour metrics of trajectory logs or a run's segments"),
    "som": ("btlang.cli.cmd_som", "cluster real-swarm segments on their metrics with a self-organising map"),
    "perturb": ("btlang.cli.cmd_perturb", "fitness against starting distance from the frisbee (Figure 4a)"),
    "scale": ("btlang.cli.cmd_scale", "fitness against swarm size (Figure 4b)"),
    "tune": ("btlang.cli.cmd_tune", "tune a tree's constants with CMA-ES and compare (Table 3)"),
}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        self.print_usage(sys.stderr)
        print(f"btc: error: {shown(message)}", file=sys.stderr)
        raise SystemExit(2)


def build_parser() -> tuple[argparse.ArgumentParser, dict[str, object]]:
    parser = _Parser(prog="btc", description="btlang: behaviour trees for swarm robots")
    parser.add_argument("--version", action="version", version=f"btc {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    modules: dict[str, object] = {}
    for name, (modname, help_) in COMMANDS.items():
        mod = importlib.import_module(modname)
        p = sub.add_parser(name, help=help_, description=help_)
        mod.add_arguments(p)  # type: ignore[attr-defined]
        modules[name] = mod
    return parser, modules


# options that name a file to write or read (a command's own dest names)
PATH_OPTIONS = ("output", "out", "log", "json", "csv", "model", "resume")


def main(argv: list[str] | None = None) -> int:
    parser, modules = build_parser()
    args = parser.parse_args(argv)
    if not args.command:
        parser.print_help()
        return 2
    for dest in PATH_OPTIONS:  # an empty path is no path: "-o ''" never means standard output
        if getattr(args, dest, None) == "":
            print(f"btc {args.command}: error: --{dest.replace('_', '-')} needs a path, not an empty one",
                  file=sys.stderr)
            return 2
    if sys.stdout is None or sys.stderr is None:  # started with a standard stream closed (>&-)
        if sys.stderr is not None:
            print(f"btc {args.command}: error: standard output is closed", file=sys.stderr)
        return 2
    try:
        return int(modules[args.command].run(args) or 0)  # type: ignore[attr-defined]
    except UsageError as e:
        print(f"btc {args.command}: error: {shown(str(e))}", file=sys.stderr)
        return 2
    except BtlangError as e:
        text = shown(str(e))
        print(text if ": error: " in text else f"btc {args.command}: error: {text}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"btc {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except OSError as e:  # the machine's, not btlang's: a full disk or device under an output, a stream gone
        where = f" {e.filename}:" if e.filename else ""
        print(f"btc {args.command}: error:{where} cannot write: {e.strerror or e}", file=sys.stderr)
        return 1
    except Exception as e:  # a bug in btlang: still no traceback unless asked for
        if os.environ.get("BTC_TRACEBACK"):
            raise
        print(f"btc {args.command}: internal error: {type(e).__name__}: {shown(str(e))} "
              "(set BTC_TRACEBACK=1 for details)", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
