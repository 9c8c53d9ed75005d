"""Evaluate every tree in a directory on fresh scenarios and write one CSV row per tree.

    python examples/drivers/evaluate_dir.py DIR [-o results.csv] [--sims 256] [--seed 1000003]
                                                [--robots 9] [--seconds 60] [--tiny]

Each ``*.bt`` file in DIR (sorted by name) runs as written on every robot (an evolved tree needs
its ``(sel avoiding ...)`` prefix, as ``best.bt`` files have it) in ``--sims`` scenarios of
``--seed`` (scenario ids 0..sims-1: ``btc sim FILE --sims N --seed S`` prints the same mean).
Pick a seed no run evolved on: the default is ``btc tune``'s comparison seed. Columns: ``file``,
``nodes``, ``sims``, ``seed``, ``mean`` (mean fitness f_raw), ``ci95`` (the 95% half-width of
the mean, Student's t), ``ci_low``, ``ci_high``, ``std`` (population, as ``btc sim``),
``median``. A file that does not parse is reported on stderr as ``FILE:LINE:COL: error: ...``
and skipped (exit code 1). ``--tiny``: 8 scenarios of 3 s (what the tests run). Uses only
``btlang.__all__`` (docs/api.md).
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import btlang

COLUMNS = ["file", "nodes", "sims", "seed", "mean", "ci95", "ci_low", "ci_high", "std", "median"]


def arguments(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("directory", metavar="DIR", help="a directory of .bt files")
    p.add_argument("-o", "--output", metavar="CSV", help="write the table here (default: standard output)")
    p.add_argument("--sims", type=int, default=256, help="fresh scenarios per tree (default 256)")
    p.add_argument("--seed", type=int, default=1000003, help="seed of the scenarios (default 1000003)")
    p.add_argument("--robots", type=int, default=9, help="swarm size (default 9)")
    p.add_argument("--seconds", type=float, default=60.0, help="simulated seconds per run (default 60)")
    p.add_argument("--tiny", action="store_true", help="8 scenarios of 3 s each (for tests)")
    args = p.parse_args(argv)
    if args.tiny:
        args.sims, args.seconds = 8, 3.0
    return args


def node_count(tree: btlang.Node) -> int:
    return 1 + sum(node_count(c) for c in tree.children)


def rows(directory: Path, world: btlang.SimConfig, sims: int, seed: int) -> tuple[list[dict], int]:
    """One row per tree that parses, and how many files did not."""
    files = sorted(directory.glob("*.bt"))
    if not files:
        raise btlang.BtlangError(f"{directory}: no .bt files here")
    trees, bad = {}, 0
    for path in files:
        try:
            trees[path] = btlang.load(path)
        except btlang.BtlangError as e:
            print(e, file=sys.stderr)
            bad += 1
    results = btlang.simulate(list(trees.values()), world, sims=sims, seed=seed) if trees else []
    out = []
    for path, sim in zip(trees, results, strict=True):
        out.append({"file": path.name, "nodes": node_count(sim.tree), "sims": sim.sims, "seed": seed,
                    "mean": sim.mean, "ci95": sim.ci95, "ci_low": sim.mean - sim.ci95,
                    "ci_high": sim.mean + sim.ci95, "std": sim.std, "median": sim.median})
    return out, bad


def main(argv: list[str] | None = None) -> int:
    args = arguments(argv)
    try:
        world = btlang.SimConfig(robots=args.robots, seconds=args.seconds)
        table, bad = rows(Path(args.directory), world, args.sims, args.seed)
    except btlang.BtlangError as e:
        print(f"evaluate_dir: error: {e}", file=sys.stderr)
        return 1
    out = open(args.output, "w", newline="") if args.output else sys.stdout
    try:
        writer = csv.DictWriter(out, fieldnames=COLUMNS, lineterminator="\n")
        writer.writeheader()
        writer.writerows(table)
    finally:
        if args.output:
            out.close()
    skipped = f"; {bad} file(s) skipped" if bad else ""
    print(f"evaluated {len(table)} trees on {args.sims} scenarios each (seed {args.seed}, "
          f"{args.robots} robots x {args.seconds:g} s){skipped}", file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
