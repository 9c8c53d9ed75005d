"""Benchmark: the EAs side by side, each champion judged on fresh scenarios (issue 9).

For every EA (``--ea``, default ``paper`` and ``default``) and every seed (default 1 2 3) it
runs ``btc evolve`` exactly as a user would (paper defaults unless told otherwise: 9 islands
x 256, 9 robots x 60 s, 84 generations, the real swarm on), then measures:

- **wall**: minutes of the whole ``btc evolve`` (compile, evolution, real swarm, fresh step);
- **EA fitness**: the EA's own figure at the last generation (the mean over islands of each
  island's fittest's mean f_evo), which flatters the controllers;
- **fresh champion**: ``best.bt`` (the run's pick by its fresh step) over ``--runs`` (1000)
  held-out 60 s runs from random and from left starts, mean +- 95% interval, on scenarios
  under ``MEASURE_SEED``, which neither the EA nor the fresh step ever simulates;
- **real swarm**: f_real per segment, the paper's Table 2 layout (paper, mean of 9 runs:
  0.019 0.038 0.055 0.060 0.067 0.078 0.085);
- **r(elite)**: the Pearson correlation between the recorded EA mean (f_evo: with the size
  derating and the no-motion penalty, as the EA ranks) and the fresh mean (f_raw over
  ``--elite-runs`` held-out runs each) across the final elites of all islands (each island's
  ``elite`` best by the EA's lower bound, as the fresh step's candidates). The fresh runs start
  as the EA's evaluations did (its ``--start``: ``mixed`` for the default EA, ``random`` for the
  paper's), so both figures measure the same task; ``r_random`` beside it is the correlation with
  fresh runs from random starts. The elite's fresh means can differ by as little as 0.01 (s.d.;
  0.009 to 0.063 over the paper-default seeds of 2026-12-24), so the fresh side needs hundreds of
  runs per tree before its own noise stops hiding that spread.

Prints a table (markdown) and writes ``benchmarks/results/evolution.json``; every run
directory stays under ``--work`` for ``btc runs show``. The README's main job, for example,
against one other setting of the default EA:

    python benchmarks/evolution.py --ea default --variant mixed "--ea default --start mixed" \
        --islands 6 --pop 128 --generations 79 --seeds 1 2 3 4 5 \
        --out benchmarks/results/evolution_readme.json
"""

from __future__ import annotations

import argparse
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy import stats

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.common import machine, write_result  # noqa: E402
from btlang.evolution.config import EAConfig  # noqa: E402
from btlang.evolution.fresh import candidates, evaluate_candidates, simulator_simulate  # noqa: E402
from btlang.evolution.store import RunStore  # noqa: E402
from btlang.parser import parse_file  # noqa: E402
from btlang.stats import mean_ci95  # noqa: E402
from runtime import api  # noqa: E402
from runtime.config import SimConfig  # noqa: E402

MEASURE_SEED = 4242  # fresh champions are measured here; the fresh step uses fresh_seed(run seed)
PAPER_TABLE2 = [0.019, 0.038, 0.055, 0.060, 0.067, 0.078, 0.085]  # mean of 9 runs per segment
PAPER = {"evolved_806768": 0.27, "tuned_806768": 0.30, "real_last_segment": 0.085}
BTC = [sys.executable, "-m", "btlang.cli.main"]


def evolve(ea: str, seed: int, args, work: Path) -> tuple[Path, float]:
    out = work / f"{ea}-s{seed}"
    if (out / "best.bt").exists() and args.reuse:
        return out, float("nan")
    cmd = [*BTC, "evolve", *args.variants[ea], "--seed", str(seed), "--out", str(out), "--quiet",
           "--islands", str(args.islands), "--pop", str(args.pop), "--seconds", f"{args.seconds:g}",
           "--generations", str(args.generations), "--fresh", str(args.fresh)]
    if args.no_real_swarm:
        cmd.append("--no-real-swarm")
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return out, time.perf_counter() - t0


def measure(tree, start: str, args) -> dict:
    res = api.simulate(tree, SimConfig(robots=9, seconds=args.seconds, start=start), sims=args.runs,
                       seed=MEASURE_SEED)
    mean, std, ci = mean_ci95(np.asarray(res.f_raw, np.float64))
    return {"mean": mean, "std": std, "ci95": ci, "n": args.runs}


def elite_correlation(store, config: EAConfig, n: int) -> dict:
    """Recorded EA mean vs fresh mean over the final elites (scenarios above the fresh step's),
    the fresh runs from the EA's own start distribution (``r``) and from random starts (``r_random``)."""
    elites = [c for c in candidates(store, config)
              if c.source.startswith("elite") and c.ea_fitness is not None]
    ea = np.array([c.ea_fitness for c in elites])
    out: dict = {"trees": len(elites), "n": n, "start": config.start,
                 "median_evals": float(np.median([c.ea_n_evals or 0 for c in elites])) if elites else 0.0}
    for key, start in (("r", config.start), ("r_random", "random")):
        if key == "r_random" and start == config.start:
            out[key] = out["r"]
            continue
        fresh = evaluate_candidates(elites, config, n, first=100_000,
                                    simulate=simulator_simulate(config, start))
        fr = np.array([r.mean for r in fresh])
        varied = len(fresh) > 2 and ea.std() > 0 and fr.std() > 0
        out[key] = float(stats.pearsonr(ea, fr).statistic) if varied else float("nan")
        out[f"{key}_spearman"] = float(stats.spearmanr(ea, fr).statistic) if varied else float("nan")
        out[f"fresh_sd_{start}"] = float(fr.std()) if len(fr) else float("nan")
        if key == "r":
            top = int(np.argmax(ea)) if len(fr) else 0
            out["best_fresh"] = float(fr.max()) if len(fr) else float("nan")
            out["top_recorded_fresh"] = float(fr[top]) if len(fr) else float("nan")
    return out


def one_run(ea: str, seed: int, args, work: Path) -> dict:
    out, wall = evolve(ea, seed, args, work)
    store = RunStore.open(out)
    try:
        config = EAConfig.from_dict(store.config)
        last = [g for g in store.generations() if g["generation"] == config.total_generations - 1]
        ea_fitness = float(np.mean([g["best_fitness"] for g in last])) if last else float("nan")
        segments = [float(s["f_real"]) for s in store.segments()]
        corr = elite_correlation(store, config, args.elite_runs) if args.elite_runs else {}
    finally:
        store.close(None)
    tree = parse_file(str(out / "best.bt")).root
    row = {"ea": ea, "seed": seed, "dir": str(out), "wall_min": wall / 60.0, "ea_fitness": ea_fitness,
           "fresh_random": measure(tree, "random", args), "fresh_left": measure(tree, "left", args),
           "segments": segments, "elite": corr}
    print(f"  {ea} seed {seed}: {row['wall_min']:.1f} min, EA fitness {ea_fitness:+.3f}, fresh random "
          f"{row['fresh_random']['mean']:+.4f}, left {row['fresh_left']['mean']:+.4f}, "
          f"r(elite) {corr.get('r', float('nan')):.2f} ({corr.get('start')} starts), "
          f"{corr.get('r_random', float('nan')):.2f} (random)", flush=True)
    return row


def fmt(m: dict) -> str:
    return f"{m['mean']:+.3f} ± {m['ci95']:.3f}"


def table(rows: list[dict], baseline: dict) -> str:
    segs = max((len(r["segments"]) for r in rows), default=0)
    head = ["EA", "seed", "wall min", "EA fitness", "fresh random", "fresh left", "r(elite)",
            "r(elite), random starts"]
    head += [f"real {k + 1}" for k in range(segs)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [r["ea"], str(r["seed"]), f"{r['wall_min']:.1f}", f"{r['ea_fitness']:+.3f}",
                 fmt(r["fresh_random"]), fmt(r["fresh_left"]), f"{r['elite'].get('r', float('nan')):.2f}",
                 f"{r['elite'].get('r_random', float('nan')):.2f}"]
        cells += [f"{x:+.3f}" for x in r["segments"]] + [""] * (segs - len(r["segments"]))
        lines.append("| " + " | ".join(cells) + " |")
    for ea in dict.fromkeys(r["ea"] for r in rows):
        mine = [r for r in rows if r["ea"] == ea]
        mean = {k: float(np.mean([r[k]["mean"] for r in mine])) for k in ("fresh_random", "fresh_left")}
        cells = [f"**{ea}, mean of {len(mine)}**", "", f"{np.mean([r['wall_min'] for r in mine]):.1f}",
                 f"{np.mean([r['ea_fitness'] for r in mine]):+.3f}", f"{mean['fresh_random']:+.3f}",
                 f"{mean['fresh_left']:+.3f}",
                 f"{np.nanmean([r['elite'].get('r', np.nan) for r in mine]):.2f}",
                 f"{np.nanmean([r['elite'].get('r_random', np.nan) for r in mine]):.2f}"]
        cells += [f"{np.mean([r['segments'][k] for r in mine if len(r['segments']) > k]):+.3f}"
                  for k in range(segs)]
        lines.append("| " + " | ".join(cells) + " |")
    if segs:
        cells = ["paper (Table 2)", "", "", "0.21", "0.27 (806768)", "", "", ""]
        cells += [f"{x:+.3f}" for x in PAPER_TABLE2[:segs]] + [""] * (segs - len(PAPER_TABLE2[:segs]))
        lines.append("| " + " | ".join(cells) + " |")
    lines.append(f"| examples/pusher.bt | | | | {fmt(baseline['random'])} | {fmt(baseline['left'])} | | |"
                 + " |" * segs)
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--ea", nargs="+", default=None, help="EAs to compare (default: paper default)")
    p.add_argument("--variant", nargs=2, action="append", default=[], metavar=("LABEL", "ARGS"),
                   help='a further setting to compare, named LABEL: btc evolve ARGS, e.g. '
                        '--variant mixed "--ea default --start mixed" (repeatable)')
    p.add_argument("--seeds", nargs="+", type=int, default=[1, 2, 3])
    p.add_argument("--islands", type=int, default=9)
    p.add_argument("--pop", type=int, default=256)
    p.add_argument("--seconds", type=float, default=60.0)
    p.add_argument("--generations", type=int, default=84)
    p.add_argument("--no-real-swarm", action="store_true")
    p.add_argument("--fresh", type=int, default=256, help="the runs' own fresh step (btc evolve --fresh)")
    p.add_argument("--runs", type=int, default=1000, help="held-out runs per champion and start")
    p.add_argument("--elite-runs", type=int, default=512,
                   help="held-out runs per final-elite tree and start (0: skip)")
    p.add_argument("--work", type=Path, default=None, help="where the runs go (default: a temporary folder)")
    p.add_argument("--reuse", action="store_true", help="measure runs already in --work instead of evolving")
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "evolution.json")
    args = p.parse_args(argv)
    if args.ea is None:
        args.ea = [] if args.variant else ["paper", "default"]
    args.variants = {ea: ["--ea", ea] for ea in args.ea}
    args.variants |= {label: shlex.split(a) for label, a in args.variant}
    if len(args.variants) < len(args.ea) + len(args.variant):
        p.error("every EA and --variant needs its own label")
    args.ea = list(args.variants)
    work = args.work or Path(tempfile.mkdtemp(prefix="btlang-evolution-"))
    work.mkdir(parents=True, exist_ok=True)
    print(f"{len(args.ea)} EAs x {len(args.seeds)} seeds: {args.islands} islands x {args.pop}, "
          f"{args.seconds:g} s, {args.generations} generations; runs in {work}", flush=True)
    pusher = parse_file(str(ROOT / "examples" / "pusher.bt")).root
    baseline = {"random": measure(pusher, "random", args), "left": measure(pusher, "left", args)}
    rows = [one_run(ea, seed, args, work) for seed in args.seeds for ea in args.ea]
    rows.sort(key=lambda r: (args.ea.index(r["ea"]), r["seed"]))
    text = table(rows, baseline)
    print()
    print(f"fresh: best.bt over {args.runs} held-out {args.seconds:g} s runs (seed {MEASURE_SEED}), "
          f"mean ± 95% CI; r(elite) over {args.elite_runs} runs per final-elite tree, "
          "from the EA's own starts and from random starts")
    print(text)
    write_result(args.out, {
        "machine": machine(), "python": sys.version.split()[0],
        "settings": {k: (str(v) if isinstance(v, Path) else v)
                     for k, v in vars(args).items() if k != "variant"},
        "measure_seed": MEASURE_SEED, "pusher": baseline, "paper": PAPER, "paper_table2": PAPER_TABLE2,
        "runs": rows, "table": text})
    return 0


if __name__ == "__main__":
    sys.exit(main())
