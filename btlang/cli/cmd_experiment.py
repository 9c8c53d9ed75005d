"""``btc experiment --runs N --out DIR [EVOLVE OPTIONS] [--engine ray [--address ADDR]]``: the
paper's experiment in one command (``btlang.evolution.experiment``; docs/evolution.md,
"Experiments").

N independent runs of the island-model EA (run k in DIR/run-KK with seed SEED + k - 1, every
other setting shared), each ending like ``btc evolve`` with the fresh evaluation and best.bt;
then Table 2 over all runs (f_EA and f_real per segment, the champion's fresh fitness, mean and
σ) and Figure 2's curves. ``--engine ray`` runs them as Ray tasks, locally on this machine's
cores or, with ``--address``, on a cluster. Ctrl-C (or SIGTERM) stops; ``btc experiment --resume
DIR`` continues, keeping every finished run and resuming the others from their checkpoints.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path

from btlang.cli.evolution_options import (
    DEFAULTS,
    Stopper,
    add_population_options,
    add_real_swarm_options,
    base_config,
    flag_values,
    population_overrides,
    refuse_changes_on_resume,
)
from btlang.errors import BtlangError, UsageError
from btlang.evolution.experiment import (
    ENGINES,
    FRESH,
    RUNS,
    Plan,
    create_plan,
    pending_runs,
    read_plan,
    run_directory,
    run_pending,
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    d = DEFAULTS
    p.add_argument("--runs", type=int, help=f"independent runs (default {RUNS}, as the paper's Table 2)")
    p.add_argument("--islands", type=int, help=f"islands per run (default {d.islands})")
    add_population_options(p, per=" per island")
    add_real_swarm_options(p, "each run's")
    p.add_argument("--fresh", type=int, metavar="N",
                   help="held-out scenarios per candidate in each run's fresh evaluation "
                        f"(default {FRESH}; 0: skip)")
    p.add_argument("--out", metavar="DIR", help="a new (or empty) folder for the experiment")
    p.add_argument("--resume", metavar="DIR", help="continue the experiment in DIR")
    p.add_argument("--engine", choices=ENGINES, default="local",
                   help="local: the runs one after another in this process (default); ray: as Ray tasks")
    p.add_argument("--address", metavar="ADDR",
                   help="with --engine ray: join the Ray cluster at ADDR (e.g. 10.0.0.1:6379) instead of "
                        "starting a local one")
    p.add_argument("-o", "--output", metavar="FIG", help="Figure 2, .png or .svg (default DIR/figure2.png)")
    p.add_argument("--json", metavar="PATH", help="Table 2 as JSON (default DIR/table2.json)")
    p.add_argument("--csv", metavar="PATH", help="also write Table 2 as CSV")
    p.add_argument("--quiet", action="store_true", help="no progress lines")


def _plan(args: argparse.Namespace) -> tuple[Path, Plan]:
    from btlang.cli.cmd_evolve import _check_simulation

    if args.resume:
        if args.out and Path(args.out) != Path(args.resume):
            raise UsageError("--resume DIR continues in DIR; do not give --out as well")
        refuse_changes_on_resume(args, also=("runs", "islands", "swap_every", "real_swarm", "fresh"))
        out = Path(args.resume)
        return out, read_plan(out)
    if not args.out:
        raise UsageError("give --out DIR for a new experiment (or --resume DIR)")
    overrides = population_overrides(args)
    with flag_values():
        config = base_config(args).with_overrides(islands=args.islands, swap_every=args.swap_every,
                                                  real_swarm=args.real_swarm, **overrides)
        plan = Plan(RUNS if args.runs is None else args.runs, config,
                    FRESH if args.fresh is None else args.fresh)
    _check_simulation(config)
    out = Path(args.out)
    create_plan(out, plan)
    return out, plan


def _outputs(args: argparse.Namespace, out: Path) -> None:
    from btlang.analysis.figures import figure_format
    from btlang.outputs import guard_output

    args.output = args.output or str(out / "figure2.png")
    args.json = args.json or str(out / "table2.json")
    args.no_figure = False
    figure_format(args.output)
    paths = [p for p in (args.output, args.json, args.csv) if p]
    for path in paths:
        guard_output(path, [str(out / "experiment.json")])
        folder = Path(path).resolve().parent
        if not folder.is_dir() and folder != out.resolve():  # the experiment folder is made first
            raise UsageError(f"{path}: its folder {folder} does not exist")


def _run_local(out: Path, plan: Plan, pending: list[int], quiet: bool) -> bool:
    """Run ``pending`` one after another; False when Ctrl-C or SIGTERM stopped them."""
    stopper = Stopper("btc experiment: stopping after this generation (Ctrl-C again to abandon it)")
    previous = {s: signal.signal(s, stopper) for s in (signal.SIGINT, signal.SIGTERM)}

    def starting(k: int) -> None:
        if not quiet:
            print(f"btc experiment: run {k}/{plan.runs} (seed {plan.run_config(k).seed}) -> "
                  f"{run_directory(out, k)}", flush=True)

    try:
        return run_pending(out, plan, pending, should_stop=lambda: stopper.requested, on_run=starting)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _run_ray(out: Path, plan: Plan, pending: list[int], address: str | None, quiet: bool) -> None:
    from btlang.analysis.experiment import run_results

    total = plan.runs * plan.config.total_generations
    last = [-1, time.monotonic()]

    def tick() -> None:
        if quiet or time.monotonic() - last[1] < 10:
            return
        rows = run_results(out, plan)
        gens = sum(r["generations"] for r in rows)
        finished = sum(r["state"] == "finished" for r in rows)
        if gens != last[0]:
            print(f"btc experiment: {gens}/{total} generations, {finished}/{plan.runs} runs finished",
                  flush=True)
        last[0], last[1] = gens, time.monotonic()

    if not quiet:
        print(f"btc experiment: {len(pending)} runs as Ray tasks on "
              f"{'the cluster at ' + address if address else 'a local Ray'} ...", flush=True)
    previous = signal.signal(signal.SIGTERM, signal.default_int_handler)  # SIGTERM stops as Ctrl-C does
    try:
        run_pending(out, plan, pending, engine="ray", address=address, tick=tick)
    finally:
        signal.signal(signal.SIGTERM, previous)


def run(args: argparse.Namespace) -> int:
    from btlang.analysis.experiment import figure2, run_results, table2
    from btlang.analysis.tables import write_csv, write_json

    if args.address and args.engine != "ray":
        raise UsageError("--address needs --engine ray")
    if args.fresh is not None and args.fresh < 0:
        raise UsageError("--fresh must be 0 (skip) or a number of held-out scenarios")
    out = Path(args.resume or args.out or "")
    if args.resume and not (out / "experiment.json").is_file():
        raise BtlangError(f"{out}: not an experiment folder (no experiment.json)")
    _outputs(args, out)
    if args.address:
        from btlang.evolution.ray_engine import check_address

        check_address(args.address)  # before the experiment folder is made
    out, plan = _plan(args)
    c = plan.config
    pending = pending_runs(out, plan)
    if pending and plan.fitness is not None:
        raise BtlangError(f"{out}: its runs evolve for a Python fitness function ({plan.fitness[:80]}), "
                          "which the plan names but cannot hold, so btc experiment cannot continue it "
                          "(btlang.experiment(..., fitness=f) can)")
    if not args.quiet:
        print(f"btc experiment: {plan.runs} runs of {c.ea} EA, {c.islands} islands x {c.pop}, "
              f"{c.total_generations} generations, seeds {c.seed}..{c.seed + plan.runs - 1}; "
              f"{plan.runs - len(pending)} finished, {len(pending)} to run -> {out}", flush=True)
    try:
        if args.engine == "ray" and pending:
            _run_ray(out, plan, pending, args.address, args.quiet)
        elif pending and not _run_local(out, plan, pending, args.quiet):
            raise KeyboardInterrupt
    except KeyboardInterrupt:
        print(f"btc experiment: stopped; continue with btc experiment --resume {out}", file=sys.stderr)
        return 130
    rows = run_results(out, plan)
    columns, table = table2(rows)
    from btlang.analysis.tables import format_table

    print(f"Table 2: {plan.runs} runs (f_EA: the EA's own fitness at the last generation; f_real k: the "
          "real swarm in segment k; fresh: best.bt on held-out scenarios)")
    print(format_table(table, columns, 3))
    figure2(rows, args.output)
    print(f"wrote {args.output}")
    write_json(args.json, table, columns, runs=[{k: v for k, v in r.items() if k != "curve"} for r in rows])
    print(f"wrote {args.json}")
    if args.csv:
        write_csv(args.csv, table, columns)
        print(f"wrote {args.csv}")
    return 0
