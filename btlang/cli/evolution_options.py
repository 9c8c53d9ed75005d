"""Options and signal handling shared by ``btc evolve`` and ``btc island``.

Both commands run the same EA (``btlang.evolution``) and take the same settings for a
population and its evaluations; each adds its own options (islands and the real swarm
for ``evolve``; the island number for ``island``).
"""

from __future__ import annotations

import argparse
import signal
import sys

from btlang.evolution.config import EAConfig

DEFAULTS = EAConfig()


def add_population_options(p: argparse.ArgumentParser, per: str = "") -> None:
    """--pop, --elite, --generations | --minutes, and the evaluation settings."""
    d = DEFAULTS
    p.add_argument("--pop", type=int, help=f"population{per} (default {d.pop})")
    p.add_argument("--elite", type=int, help=f"elite{per} (default {d.elite}; pop/4 with --pop)")
    length = p.add_mutually_exclusive_group()
    length.add_argument("--generations", type=int, help="stop after this many generations")
    length.add_argument("--minutes", type=float,
                        help=f"experiment minutes at {d.seconds_per_generation}s a generation "
                        f"(default {d.minutes:g})")
    p.add_argument("--seconds", type=float, help=f"simulated seconds per evaluation (default {d.seconds})")
    p.add_argument("--robots", type=int, help=f"robots per swarm (default {d.robots})")
    p.add_argument("--seed", type=int, help=f"run seed, shared by all islands of a run (default {d.seed})")
    p.add_argument("--profile", help=f"physics profile of the evaluations (default {d.profile})")
    p.add_argument("--backend", choices=["bytecode", "specialised"],
                   help=f"simulator backend (default {d.backend})")
    p.add_argument("--arch", choices=["cpu", "cuda"], help=f"Taichi arch (default {d.arch})")
    p.add_argument("--model", metavar="FILE",
                   help="a JSON model file overriding robot, arena, controller and physics numbers of "
                        "every simulation (docs/runtime.md; kept for --resume)")
    p.add_argument("--randomise", action="store_true",
                   help="domain randomisation: every scenario draws its friction, floor friction, wheel "
                        "noise and latency within documented ranges (kept for --resume)")


def population_overrides(args: argparse.Namespace) -> dict:
    """EAConfig overrides from the shared options; the elite and the migration count
    scale with --pop when they are not given (the paper's 64/256 and 8/256)."""
    pop, elite = args.pop, args.elite
    if pop is not None and elite is None:
        elite = max(1, round(pop * DEFAULTS.elite / DEFAULTS.pop))
    migrants = None
    model = None
    if args.model:
        from runtime.config import load_model

        model = load_model(args.model)
    if getattr(args, "randomise", False):
        from runtime.config import randomised

        model = randomised(model)
    if pop is not None:
        migrants = min(DEFAULTS.migrants, max(1, pop - (elite or 1)))
    return dict(
        pop=pop, elite=elite, migrants=migrants, generations=args.generations, minutes=args.minutes,
        seconds=args.seconds, robots=args.robots, seed=args.seed, profile=args.profile,
        backend=args.backend, arch=args.arch, model=model,
    )


class Stopper:
    """A signal handler: the first Ctrl-C (or SIGTERM) asks to stop after the generation
    in progress; a second Ctrl-C stops now (KeyboardInterrupt)."""

    def __init__(self, message: str) -> None:
        self.message = message
        self.requested = False

    def __call__(self, signum, frame) -> None:
        if self.requested and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.requested = True
        print(f"\n{self.message}", file=sys.stderr)
