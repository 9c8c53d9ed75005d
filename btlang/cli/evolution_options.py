"""Options and signal handling shared by ``btc evolve`` and ``btc island``.

Both commands run the same EA (``btlang.evolution``) and take the same settings for a
population and its evaluations; each adds its own options (islands and the real swarm
for ``evolve``; the island number for ``island``).
"""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType
from typing import TYPE_CHECKING

from btlang.cli.arguments import duration, positive_float
from btlang.errors import BtlangError, UsageError
from btlang.evolution.config import EA_PRESETS, RANKINGS, STARTS, EAConfig, scaled_to_pop
from runtime.taichi_env import ARCHES

if TYPE_CHECKING:
    from btlang.evolution.run import Evolution, GenerationSummary
    from btlang.evolution.store import RunStore
    from btlang.evolution.transport import ZmqTransport

DEFAULTS = EAConfig.preset("default")


def add_real_swarm_options(p: argparse.ArgumentParser, whose: str) -> None:
    """--swap-every and --real-swarm | --no-real-swarm (``whose``: "the in-swarm experiment's",
    "each run's")."""
    p.add_argument("--swap-every", type=float,
                   help=f"experiment seconds between real-swarm loads (default {DEFAULTS.swap_every:g})")
    real = p.add_mutually_exclusive_group()
    real.add_argument("--real-swarm", dest="real_swarm", action="store_true", default=None,
                      help=f"run {whose} real swarm (default)")
    real.add_argument("--no-real-swarm", dest="real_swarm", action="store_false", help="skip the real swarm")


def add_population_options(p: argparse.ArgumentParser, per: str = "") -> None:
    """--pop, --elite, --generations | --minutes, and the evaluation settings."""
    d = DEFAULTS
    p.add_argument("--pop", type=int, help=f"population{per} (default {d.pop})")
    p.add_argument("--elite", type=int, help=f"elite{per} (default {d.elite}; pop/4 with --pop)")
    p.add_argument("--migrants", type=int, metavar="N",
                   help=f"migration{per}: up to N least fit replaced each generation by the fittest "
                        f"heard from other islands (default {d.migrants}, with --pop at most pop - elite; "
                        "0..pop, beyond pop - elite they replace elite members; 0: isolated islands)")
    length = p.add_mutually_exclusive_group()
    length.add_argument("--generations", type=int, help="stop after this many generations")
    length.add_argument("--minutes", type=positive_float,
                        help=f"experiment minutes at {d.seconds_per_generation}s a generation "
                        f"(default {d.minutes:g})")
    p.add_argument("--ea", choices=sorted(EA_PRESETS),
                   help="the EA: default (btlang's, docs/evolution.md) or paper (the paper's algorithm "
                        "unchanged); the options below change single settings on top")
    p.add_argument("--evaluations", type=int, metavar="K",
                   help=f"simulations of every individual per generation (default {d.evaluations})")
    crn = p.add_mutually_exclusive_group()
    crn.add_argument("--crn", dest="crn", action="store_true", default=None,
                     help="common random numbers: an island's individuals share a generation's scenarios")
    crn.add_argument("--no-crn", dest="crn", action="store_false", help="every slot its own scenario")
    p.add_argument("--start", choices=STARTS,
                   help=f"robots' start in evaluations (default {d.start}; left: x < -0.6 m, the in-swarm "
                        "protocol; mixed: either, half the scenarios each)")
    p.add_argument("--p-replace", type=float, metavar="P",
                   help=f"chance that a non-elite slot gets a new individual (default {d.p_replace})")
    p.add_argument("--p-crossover", type=float, metavar="P",
                   help=f"share of new individuals made by crossover (default {d.p_crossover}; with "
                        "--p-mutant at most 1 together)")
    p.add_argument("--p-mutant", type=float, metavar="P",
                   help=f"share made by subtree mutation of a tournament winner (default {d.p_mutant}; "
                        "the rest are random trees)")
    p.add_argument("--fittest-min-evals", type=int, metavar="M",
                   help=f"the fittest is the best 95%% lower bound among individuals with at least M "
                        f"evaluations; 1: the first by mean (default {d.fittest_min_evals})")
    p.add_argument("--rank", choices=RANKINGS,
                   help=f"how an island ranks its population: by mean fitness, or by the 95%% lower bound "
                        f"(one evaluation counts half) (default {d.rank})")
    p.add_argument("--final-race", type=float, metavar="SHARE",
                   help=f"the last SHARE of the generations (0.1: the last tenth, rounded down) breed "
                        f"nothing: each island's elite shares their simulations, pop/elite evaluations "
                        f"each per generation; 0: off (default {d.final_race:g})")
    p.add_argument("--restart-every", type=int, metavar="P",
                   help=f"every P generations one island in turn restarts from random trees and takes no "
                        f"migrants for --restart-quarantine generations; 0: off (default {d.restart_every})")
    p.add_argument("--restart-quarantine", type=int, metavar="Q",
                   help=f"generations a restarted island takes no migrants (default {d.restart_quarantine})")
    p.add_argument("--seconds", type=duration, help=f"simulated seconds per evaluation (default {d.seconds})")
    p.add_argument("--robots", type=int, help=f"robots per swarm (default {d.robots})")
    p.add_argument("--seed", type=int, help=f"run seed, shared by all islands of a run (default {d.seed})")
    p.add_argument("--profile", help=f"physics profile of the evaluations (default {d.profile})")
    p.add_argument("--backend", choices=["bytecode", "specialised"],
                   help=f"simulator backend (default {d.backend})")
    p.add_argument("--arch", choices=ARCHES, help=f"Taichi arch (default {d.arch})")
    p.add_argument("--model", metavar="FILE",
                   help="a JSON model file overriding robot, arena, controller and physics numbers of "
                        "every simulation (docs/runtime.md; kept for --resume)")
    p.add_argument("--randomise", action="store_true",
                   help="domain randomisation: every scenario draws its friction, floor friction, wheel "
                        "noise and latency within documented ranges (kept for --resume)")


# What a progress line adds in a generation of the final race (EAConfig.final_race).
RACE_NOTE = "  final race (the elite only; population mean: the elite's)"

# The options of add_population_options that a resumed run keeps from its checkpoint.
KEPT_ON_RESUME = ("pop", "elite", "migrants", "seconds", "robots", "seed", "profile", "backend", "arch",
                  "model", "ea", "evaluations", "crn", "start", "p_replace", "p_crossover", "p_mutant",
                  "fittest_min_evals", "rank", "final_race", "restart_every", "restart_quarantine")


def refuse_changes_on_resume(args: argparse.Namespace, also: tuple[str, ...] = ()) -> None:
    """UsageError naming the first given option (``also``, then ``KEPT_ON_RESUME``, then
    --randomise) that --resume cannot change."""
    changed = [name for name in also + KEPT_ON_RESUME if getattr(args, name) is not None]
    if getattr(args, "randomise", False):
        changed.append("randomise")
    if changed:
        flag = "--" + changed[0].replace("_", "-")
        raise UsageError(f"--resume keeps the run's settings; cannot change {flag}")


@contextmanager
def flag_values() -> Iterator[None]:
    """Settings built from command-line flags: a value they refuse is bad usage (exit 2)."""
    try:
        yield
    except UsageError:
        raise
    except BtlangError as e:
        raise UsageError(str(e)) from None


def base_config(args: argparse.Namespace) -> EAConfig:
    """The preset named by --ea (default: "default")."""
    return EAConfig.preset(args.ea or "default")


def population_overrides(args: argparse.Namespace) -> dict:
    """EAConfig overrides from the shared options; the elite and the migration count
    scale with --pop when they are not given (the paper's 64/256 and 8/256)."""
    pop, elite, migrants = args.pop, args.elite, args.migrants
    if pop is not None:
        scaled = scaled_to_pop(pop, elite, migrants)
        elite, migrants = scaled.get("elite", elite), scaled.get("migrants", migrants)
    model = None
    if args.model:
        from runtime.config import load_model

        model = load_model(args.model)
    if getattr(args, "randomise", False):
        from runtime.config import randomised

        model = randomised(model)
    return dict(
        evaluations=args.evaluations, crn=args.crn, start=args.start, p_replace=args.p_replace,
        p_crossover=args.p_crossover, p_mutant=args.p_mutant, fittest_min_evals=args.fittest_min_evals,
        rank=args.rank, final_race=args.final_race, restart_every=args.restart_every,
        restart_quarantine=args.restart_quarantine,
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

    def __call__(self, signum: int, frame: FrameType | None) -> None:
        if self.requested and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.requested = True
        print(f"\n{self.message}", file=sys.stderr)


def run_until_stopped(evo: Evolution, store: RunStore, progress: Callable[[GenerationSummary], None],
                      command: str) -> str:
    """Step ``evo`` (a ``btlang.evolution.run.Evolution``) to its end, or until Ctrl-C or SIGTERM
    asks it to stop after the generation in progress (a second Ctrl-C abandons that generation);
    then close its link and ``store`` with the run's status, which is returned: "finished",
    "interrupted" or "failed"."""
    stopper = Stopper(f"btc {command}: stopping after this generation (Ctrl-C again to abandon it)")
    previous = {s: signal.signal(s, stopper) for s in (signal.SIGINT, signal.SIGTERM)}
    status = "finished"
    try:
        pace = float(evo.network["pace"]) if evo.network else 0.0
        evo.run(progress=progress, should_stop=lambda: stopper.requested, pace=pace)
        if not evo.done:
            status = "interrupted"
    except KeyboardInterrupt:
        status = "interrupted"
        raise
    except BaseException:
        status = "failed"
        raise
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        evo.close()
        store.close(status)
    return status


def hostname() -> str:
    import socket

    return socket.gethostname()


def network_settings(args: argparse.Namespace, saved: dict | None) -> dict | None:
    """A networked run's settings (``bind``, ``peers``, ``pace``, ``keys``): --bind/--peer/--pace/--keys,
    else (on --resume) the saved ones; None without a bind address. Bad values are usage errors."""
    if args.pace is not None and args.pace < 0:
        raise UsageError("--pace must be 0 or more seconds")
    saved = saved or {}
    bind = args.bind or saved.get("bind")
    peers = list(args.peers) or list(saved.get("peers") or [])
    pace = args.pace if args.pace is not None else float(saved.get("pace") or 0.0)
    keys = args.keys or saved.get("keys")
    if not bind:
        if args.peers:
            raise UsageError("--peer needs --bind ADDR (the address this process publishes on)")
        if args.pace is not None:
            raise UsageError("--pace is for networked runs; give --bind ADDR as well")
        if args.keys:
            raise UsageError("--keys is for networked runs; give --bind ADDR as well")
        return None
    from btlang.evolution.network import Network

    return Network(bind, tuple(peers), pace, keys).settings()


def add_keys_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--keys", metavar="DIR",
                   help="the swarm's CURVE keys (made by btc keys DIR, copied to every machine): only "
                        "holders can send this process migrants (kept for --resume)")


def open_transport(network: dict, island: int, command: str) -> ZmqTransport:
    """The ZeroMQ transport of a networked run (``btlang.evolution.network.open_link``), with the
    warning of an open link printed as ``btc COMMAND``'s."""
    from btlang.evolution.network import open_link

    def warn(message: str) -> None:
        print(f"btc {command}: warning: {message}", file=sys.stderr, flush=True)

    return open_link(network, island, warn)
