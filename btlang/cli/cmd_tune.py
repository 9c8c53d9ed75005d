"""``btc tune TREE -o TUNED``: tune a tree's constants with CMA-ES on common random numbers, then
compare before and after on fresh runs with Welch's t-test (the paper's section 4.3, Table 3;
docs/analysis.md). A thin layer: the flags go to ``btlang.analysis.tune.plan_tuning`` and
``run_tuning`` (what ``btlang.tune`` runs too); this module writes the tuned tree with its header,
Table 3, the JSON report and the figure."""

from __future__ import annotations

import argparse
import textwrap
import time
from typing import Any

import numpy as np

from btlang.analysis.tables import Row
from btlang.analysis.tune import (
    COMPARE_RUNS,
    COMPARE_SEED,
    EVALS,
    SIGMA,
    SIMS,
    Comparison,
    TunePlan,
    Tuning,
    plan_tuning,
    run_tuning,
)
from btlang.ast import Node
from btlang.cli.analysis_options import (
    add_engine_arguments,
    add_output_arguments,
    check_engine,
    check_outputs,
    write_outputs,
)
from btlang.cli.arguments import duration, positive_float, positive_int
from btlang.errors import UsageError
from runtime.taichi_env import ARCHES


def _nodes(text: str) -> list[int]:
    try:
        nodes = [int(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected node numbers like 5,6,8 (btc show's), got {text!r}") from None
    if not nodes:
        raise argparse.ArgumentTypeError("expected at least one node number")
    return nodes


def _weight(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number in [0, 1], got {text!r}") from None
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"expected a number in [0, 1], got {text}")
    return v


def _seed(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if not 0 <= v < 2**32 - 1:
        raise argparse.ArgumentTypeError(f"expected 0..{2**32 - 2}, got {v}")
    return v


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", metavar="TREE", help="a .bt file (a full tree, run as written)")
    parser.add_argument("-o", "--output", metavar="TUNED", required=True,
                        help="where to write the tuned tree (.bt, with a header saying how it was made)")
    parser.add_argument("--nodes", type=_nodes, metavar="N,N,...",
                        help="tune only the constants of these nodes (btc show's numbers; default all)")
    parser.add_argument("--evals", type=positive_int, default=EVALS,
                        help=f"CMA-ES evaluation budget, whole generations (default {EVALS})")
    parser.add_argument("--sims", type=positive_int, default=SIMS,
                        help=f"scenarios per evaluation (default {SIMS})")
    parser.add_argument("--resample", action="store_true",
                        help="new common scenarios each generation (default: every generation on "
                             "scenarios 0..SIMS-1)")
    parser.add_argument("--popsize", type=positive_int,
                        help="candidates per CMA-ES generation (default cma's, 4 + floor(3 ln n))")
    parser.add_argument("--sigma", type=positive_float, default=SIGMA,
                        help=f"initial step, in units of each constant's scale (default {SIGMA:g})")
    parser.add_argument("--single-weight", type=_weight, default=0.0, metavar="W",
                        help="objective (1-W)*f(ROBOTS) + W*f(1 robot) (default 0)")
    parser.add_argument("--seed", type=_seed, default=0,
                        help="CMA-ES seed and the tuning scenarios' seed (default 0)")
    parser.add_argument("--robots", type=positive_int, default=9, help="swarm size (default 9)")
    parser.add_argument("--seconds", type=duration, default=60.0, help="simulated time per run (default 60)")
    parser.add_argument("--compare-seed", type=_seed, default=COMPARE_SEED,
                        help=f"seed of the fresh comparison's scenarios (default {COMPARE_SEED})")
    parser.add_argument("--compare-runs", type=positive_int, default=COMPARE_RUNS,
                        help=f"fresh runs per tree in the comparison (default {COMPARE_RUNS})")
    parser.add_argument("--arch", choices=ARCHES, default="cpu",
                        help="Taichi architecture (default cpu)")
    parser.add_argument("--figure", metavar="FIG", default="tune.png",
                        help="figure to write, .png or .svg: convergence and before/after fitness "
                             "(default tune.png)")
    parser.add_argument("--no-figure", action="store_true", help="write no figure")
    add_engine_arguments(parser)
    add_output_arguments(parser, figure=None)


def _outputs(args: argparse.Namespace) -> argparse.Namespace:
    """The shared output flags as ``analysis_options`` reads them (its ``-o`` is our ``--figure``)."""
    return argparse.Namespace(output=args.figure, no_figure=args.no_figure, json=args.json, csv=args.csv)


def _flag(name: str) -> str:
    """A tuning setting's flag (``btlang.analysis.tune.plan_tuning`` names settings by it)."""
    return "--" + name.replace("_", "-")


def _plan(args: argparse.Namespace, tree: Node) -> TunePlan:
    """The checked tuning (BtlangError for the tree, UsageError for a flag) and distinct outputs,
    before any simulation."""
    plan = plan_tuning(tree, args.robots, nodes=args.nodes, evals=args.evals, sims=args.sims,
                       popsize=args.popsize, sigma=args.sigma, seed=args.seed,
                       single_weight=args.single_weight, resample=args.resample,
                       compare_seed=args.compare_seed, compare_runs=args.compare_runs, source=args.file,
                       name=_flag)
    outs = [p for p in (args.output, None if args.no_figure else args.figure, args.json, args.csv) if p]
    if len(set(outs)) != len(outs):
        raise UsageError("-o, --figure, --json and --csv must name different files")
    return plan


def _header(args: argparse.Namespace, constants: list[Any], tuned: list[float], popsize: int,
            cmp: Any) -> str:
    from btlang.parser import format_number

    lines = [
        f"{args.output}: {args.file} with its constants tuned by btc tune (docs/analysis.md): CMA-ES "
        f"(seed {args.seed}, population {popsize}, {args.evals} evaluations, step {args.sigma:g}), each on "
        f"{args.sims} scenarios of tuning seed {args.seed}, {args.robots} robots, {args.seconds:g} s"
        + (f", single-robot weight {args.single_weight:g}" if args.single_weight else "") + ".",
    ]
    for c, v in zip(constants, tuned, strict=True):
        lines.append(f"{c.name} ({c.op} {c.code}): {format_number(c.value)} -> {format_number(v)}")
    lines.append(f"Fresh comparison ({args.compare_runs} runs, seed {args.compare_seed}, {args.robots} "
                 f"robots): {cmp.mean_before:.4f} +- {cmp.std_before:.4f} -> {cmp.mean_after:.4f} +- "
                 f"{cmp.std_after:.4f} (std), Welch p = {cmp.p:.3g}.")
    lines += ["", f"  btc sim {args.output} --sims {args.compare_runs} --seed {args.compare_seed}"
              + (f" --robots {args.robots}" if args.robots != 9 else "")
              + (f" --seconds {args.seconds:g}" if args.seconds != 60 else "")]
    out = []
    for ln in lines:
        if not ln or ln.startswith("  "):
            out.append(f"; {ln}".rstrip())
        else:
            out += textwrap.wrap(ln, 94, initial_indent="; ", subsequent_indent=";   ",
                                 break_on_hyphens=False)
    return "\n".join(out) + "\n"


def _draw(path: str, history: list[Any], before: np.ndarray, after: np.ndarray) -> None:
    from btlang.analysis.figures import COLOURS, new_figure, save_figure

    with new_figure(ncols=2) as (fig, (ax1, ax2)):
        evals = [g.evals for g in history]
        ax1.plot(evals, [g.best for g in history], color=COLOURS[0], label="best of generation")
        ax1.plot(evals, [g.mean for g in history], color=COLOURS[1], label="mean of generation")
        ax1.set_xlabel("CMA-ES evaluations")
        ax1.set_ylabel("tuning objective (f_raw, dimensionless)")
        ax1.set_title("convergence (tuning scenarios)")
        ax1.legend()
        lo = float(min(before.min(), after.min()))
        hi = float(max(before.max(), after.max()))
        bins = np.linspace(lo, hi if hi > lo else lo + 1e-6, 40)
        ax2.hist(before, bins=bins, alpha=0.6, color=COLOURS[0], label=f"original (mean {before.mean():.3f})")
        ax2.hist(after, bins=bins, alpha=0.6, color=COLOURS[1], label=f"tuned (mean {after.mean():.3f})")
        ax2.set_xlabel("fitness f_raw (dimensionless)")
        ax2.set_ylabel("fresh runs")
        ax2.set_title("fresh comparison")
        ax2.legend()
        save_figure(fig, path)


def run(args: argparse.Namespace) -> int:
    from btlang.analysis.progress import progress, stoppable
    from btlang.outputs import guard_output, write_text_atomic
    from btlang.parser import parse_file, to_text
    from runtime.config import SimConfig

    outputs = _outputs(args)
    guard_output(args.output, [args.file])
    check_outputs(outputs, [args.file])
    plan = _plan(args, parse_file(args.file).root)
    check_engine(args)
    started = time.monotonic()
    with stoppable(), progress(plan.generations + 1, "tuning") as advance:
        tuning = run_tuning(plan, SimConfig(seconds=args.seconds), arch=args.arch, single=True,
                            on_generation=lambda generation: advance(), engine=args.engine,
                            address=args.address)
        advance()
    wall = time.monotonic() - started
    write_text_atomic(args.output, _header(args, list(plan.constants), list(tuning.tuned), plan.popsize,
                                           tuning.comparison) + to_text(tuning.tree) + "\n")
    print(f"wrote {args.output}")
    extra = _report(args, tuning, wall)
    write_outputs(outputs, _rows(args, tuning), ["parameter", "original", "tuned"],
                  title=_title(args, tuning, wall),
                  draw=lambda path: _draw(path, tuning.result.history, tuning.before, tuning.after), **extra)
    print(extra["verdict"])
    return 0


def _rows(args: argparse.Namespace, tuning: Tuning) -> list[Row]:
    """Table 3's rows: each constant before and after, then each comparison's figures."""
    rows: list[Row] = [{"parameter": f"{c.name} ({c.op} {c.code})", "original": c.value, "tuned": v}
                       for c, v in zip(tuning.plan.constants, tuning.tuned, strict=True)]
    for label, c in ((f"{args.robots} robots", tuning.comparison), ("1 robot", tuning.single)):
        if c is None:
            continue
        rows += [
            {"parameter": f"fitness mean, {label}", "original": c.mean_before, "tuned": c.mean_after},
            {"parameter": f"fitness σ, {label}", "original": c.std_before, "tuned": c.std_after},
            {"parameter": f"95% CI ±, {label}", "original": c.ci95_before, "tuned": c.ci95_after},
            {"parameter": f"Welch t, {label}", "original": None, "tuned": c.t},
            {"parameter": f"Welch p, {label}", "original": None, "tuned": f"{c.p:.3g}"},
        ]
    return rows


def _title(args: argparse.Namespace, tuning: Tuning, wall: float) -> str:
    return (f"{args.file}: {len(tuning.plan.constants)} constants tuned by CMA-ES ({tuning.result.evals} "
            f"evaluations x {args.sims} scenarios, seed {args.seed}, {wall:.0f} s); fresh comparison: "
            f"{args.compare_runs} runs, seed {args.compare_seed}, {args.robots} robots, {args.seconds:g} s")


def _report(args: argparse.Namespace, tuning: Tuning, wall: float) -> dict[str, Any]:
    """What --json holds beside the table."""
    plan, result = tuning.plan, tuning.result
    return {
        "file": args.file,
        "output": args.output,
        "constants": [{"name": c.name, "node": c.node, "arg": c.arg, "kind": c.code, "op": c.op,
                       "original": c.value, "tuned": v}
                      for c, v in zip(plan.constants, tuning.tuned, strict=True)],
        "settings": {"evals": args.evals, "sims": args.sims, "popsize": plan.popsize, "sigma": args.sigma,
                     "seed": args.seed, "single_weight": args.single_weight, "robots": args.robots,
                     "resample": args.resample,
                     "seconds": args.seconds, "compare_seed": args.compare_seed,
                     "compare_runs": args.compare_runs, "arch": args.arch},
        "comparison": _fields(tuning.comparison),
        "comparison_1_robot": None if tuning.single is None else _fields(tuning.single),
        "fitness_before": tuning.before.tolist(),
        "fitness_after": tuning.after.tolist(),
        "history": [_fields(g) for g in result.history],
        "evals": result.evals,
        "stop": result.stop,
        "simulations": tuning.simulations,
        "wall_seconds": wall,
        "verdict": verdict(tuning.comparison),
    }


def verdict(cmp: Comparison, alpha: float = 0.05) -> str:
    """One line a user acts on: is the tuned tree fitter on the fresh runs?"""
    if cmp.mean_after > cmp.mean_before and cmp.p < alpha:
        return f"verdict: the tuned tree is fitter on fresh runs (Welch p = {cmp.p:.2g})"
    if cmp.mean_after > cmp.mean_before:
        return (f"verdict: not significantly fitter on fresh runs (Welch p = {cmp.p:.2g} >= {alpha:g}): "
                "the gain may be the tuning scenarios' luck")
    return (f"verdict: the tuned tree is NOT fitter on fresh runs ({cmp.mean_after:.4f} against "
            f"{cmp.mean_before:.4f}, Welch p = {cmp.p:.2g}): keep the original")


def _fields(obj: Any) -> dict[str, Any]:
    from dataclasses import asdict

    return asdict(obj)
