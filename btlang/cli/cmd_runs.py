"""``btc runs``: query run stores (list, show, best, export, group).

Pipeline stage: after (or during) ``btc evolve`` / ``btc island``. RUN is a run
directory (holding ``run.sqlite``), the database file itself, or a folder of
per-island stores (``RUN/island-I/run.sqlite``, as ``btc island`` writes), which
are then read together.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from btlang.errors import BtlangError, UsageError, shown
from btlang.evolution import listing
from btlang.evolution.listing import aligned as _table
from btlang.evolution.listing import fmt as _fmt
from btlang.evolution.store import DB_NAME, RunStore, find_runs
from btlang.files import atomic_file
from btlang.outputs import guard_output

MAX_NUMBER = 2**62  # island and generation numbers a store can hold (SQLite's integers are 64-bit)


def _number(text: str) -> int:
    """An island or generation number: a whole number 0..MAX_NUMBER (larger ones match nothing)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if not 0 <= value <= MAX_NUMBER:
        raise argparse.ArgumentTypeError(f"expected 0..{MAX_NUMBER}, got {text[:30]}")
    return value

DEFAULT_RUNS_DIR = listing.DEFAULT_FOLDER

EXPORT_TABLES = {
    # table -> (columns, row source)
    "population": ("island generation slot individual_id n_evals mean var origin_island born_generation "
                   "operator parents tree").split(),
    "individuals": "id island born_generation operator parents tree".split(),
    "generations": "island generation best_id mean_fitness best_fitness wall_time sims_per_s pop_size "
                   "stats recorded".split(),
    "migrations": "generation to_island from_island individual_id source_generation n_evals mean var".split(),
    "segments": "segment t_start t_end f_real trees log_path".split(),
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="runs_command", metavar="ACTION")
    p = sub.add_parser("list", help="list the runs under folders (default runs/)")
    p.add_argument("dirs", nargs="*", metavar="DIR", help=f"folders to search (default {DEFAULT_RUNS_DIR}/)")
    p = sub.add_parser("show", help="a run's config and per-island generation table")
    p.add_argument("run", metavar="RUN")
    p.add_argument("--island", type=_number, help="only this island")
    p.add_argument("--last", type=int, metavar="N", help="only the last N generations of each island")
    p = sub.add_parser("best", help="print the fittest tree (a .bt text) of a run")
    p.add_argument("run", metavar="RUN")
    p.add_argument("--island", type=_number, help="this island's fittest (default: the fittest island)")
    p.add_argument("--generation", type=_number, help="at this generation (default: each island's last)")
    p.add_argument("--full", action="store_true", help="with the fixed prefix (sel avoiding ...)")
    p.add_argument("--fresh", type=int, metavar="N",
                   help="evaluate the run's candidates (final elites, every generation's champions) on N "
                        "held-out scenarios each now, record it in the store, and print the best by fresh "
                        "fitness (without --fresh: the stored fresh evaluation, if any)")
    p.add_argument("--start", choices=("random", "left"), default="random",
                   help="with --fresh: the robots' start distribution (default random)")
    p.add_argument("--json", action="store_true",
                   help='print {"id", "tree", "ea_fitness", "fresh": {"mean", "std", "ci95", "n", "seed", '
                        '"start"} or null}')
    p = sub.add_parser("export", help="write a run's history as CSV")
    p.add_argument("run", metavar="RUN")
    p.add_argument("--csv", action="store_true", required=True, help="CSV output (the only format)")
    p.add_argument("--table", choices=sorted(EXPORT_TABLES), default="population",
                   help="what to export (default population: every individual of every generation, "
                        "with its tree; individuals: each individual once)")
    p.add_argument("-o", "--output", metavar="FILE", help="write to FILE (atomically) instead of stdout")
    p = sub.add_parser("group", help="sort a segment's controllers into functionally identical groups")
    add_group_arguments(p)


def add_group_arguments(p: argparse.ArgumentParser) -> None:
    from btlang.cli.analysis_options import add_output_arguments
    from btlang.cli.arguments import duration
    from btlang.reducer import equiv

    p.add_argument("run", metavar="DIR", help="a run directory (btc evolve with the real swarm)")
    p.add_argument("--segment", type=int, metavar="K", help="the real-swarm segment (default: the last)")
    p.add_argument("--seeds", type=int, default=equiv.DEFAULT_SEEDS, metavar="N",
                   help=f"number of seeds (default {equiv.DEFAULT_SEEDS}, as btc equiv)")
    p.add_argument("--first-seed", type=int, default=0, metavar="S", help="seeds are S..S+N-1 (default 0)")
    p.add_argument("--seconds", type=duration, metavar="T",
                   help="simulated seconds per run (default: the run's swap_every, one segment)")
    p.add_argument("--robots", type=int, metavar="N", help="swarm size (default: the run's)")
    p.add_argument("--backend", default="bytecode", help="simulator backend (default bytecode)")
    p.add_argument("--status", action="store_true", help="also compare the root status of every robot")
    add_output_arguments(p, figure=None)


def open_stores(run: str) -> list[RunStore]:
    """The store(s) of RUN; several for a folder of per-island stores."""
    path = Path(run)
    if not path.exists():
        raise BtlangError(f"{run}: no such file or directory")
    if path.is_file() or (path / DB_NAME).is_file():
        return [RunStore.open(path)]
    nested = [d for d in find_runs(path, max_depth=1) if d != path]
    if not nested:
        raise BtlangError(f"{run}: not a run (no {DB_NAME} in it or its sub-folders)")
    return [RunStore.open(d) for d in nested]


def _close(stores: list[RunStore]) -> None:
    for s in stores:
        s.close(status=None)


def cmd_list(args: argparse.Namespace) -> int:
    dirs = args.dirs or [DEFAULT_RUNS_DIR]
    entries = listing.list_runs(dirs, warn=lambda problem: print(f"btc runs: warning: {shown(problem)}",
                                                                  file=sys.stderr))
    if not entries:
        print(shown(listing.nothing_found(dirs)), file=sys.stderr)
        return 0
    print(listing.table(entries))
    return 0


def cmd_show(args: argparse.Namespace) -> int:
    stores = open_stores(args.run)
    try:
        if args.island is not None and not any(args.island in s.island_ids() for s in stores):
            known = sorted({i for s in stores for i in s.island_ids()})
            raise BtlangError(f"{args.run}: no island {args.island} in this run "
                              f"(islands: {', '.join(map(str, known)) or 'none'})")
        for store in stores:
            info = store.info()
            print(f"run {info['directory']}: {info['status']}, started {info['started']}, "
                  f"updated {info['updated']}, seed {_fmt(info['seed'])}")
            print(f"  {info['individuals']} individuals, {info['generations']} island-generations, "
                  f"{info['migrations']} migrations, {info['segments']} real-swarm segments")
            print("config:")
            for key, value in sorted(info["config"].items()):
                print(f"  {key} = {json.dumps(value)}")
            if info["config"].get("fitness") is not None:
                print(f"fitness: {_fmt(info['config']['fitness'])[:120]} (a Python function: the EA and "
                      "fresh figures of this run are its numbers; the real swarm's f_real is the paper's)")
            hosts = {i["island"]: i["host"] for i in store.islands()}
            migrants: dict[tuple[int, int], int] = {}
            for m in store.migrations(args.island):
                k = (m["to_island"], m["generation"])
                migrants[k] = migrants.get(k, 0) + 1
            for island in store.island_ids():
                if args.island is not None and island != args.island:
                    continue
                gens = store.generations(island)
                if args.last is not None:
                    gens = gens[-args.last:] if args.last > 0 else []
                total = len(store.generations(island))
                print(f"island {island} ({hosts.get(island, 'unregistered')}): {total} generations")
                rows = [[str(g["generation"]), _fmt(g["mean_fitness"]), _fmt(g["best_fitness"]),
                         str(g["best_id"]), _fmt(g["wall_time"], 2), _fmt(g["sims_per_s"], 1),
                         str(migrants.get((island, g["generation"]), 0)), str(g["pop_size"])] for g in gens]
                print(_indent(_table(rows, ["gen", "mean", "best", "best id", "wall s", "sims/s", "migr in",
                                            "pop"])))
            segs = store.segments()
            if segs:
                print("real-swarm segments:")
                rows = [[str(s["segment"]), _fmt(s["t_start"], 1), _fmt(s["t_end"], 1), _fmt(s["f_real"]),
                         s["log_path"] or "-"] for s in segs]
                print(_indent(_table(rows, ["segment", "t start", "t end", "f_real", "log"])))
    finally:
        _close(stores)
    return 0


def _indent(text: str) -> str:
    return "\n".join("  " + line for line in text.splitlines())


def _refuse_custom_fresh(store: RunStore) -> None:
    """A run evolved for a Python fitness function is evaluated afresh with that function
    (``btlang.evolve``); ranking it here by f_raw would mix two fitnesses in its store."""
    named = store.config.get("fitness")
    if named is not None:
        raise BtlangError(f"{store.directory}: evolved for a Python fitness function ({str(named)[:80]}), "
                          "which the run store cannot hold; --fresh would rank its candidates by f_raw "
                          "instead (measure a tree with btc sim)")


def cmd_best(args: argparse.Namespace) -> int:
    from btlang.ast import with_prefix
    from btlang.evolution import fresh as fr
    from btlang.parser import parse, to_text

    if args.fresh is not None and args.fresh < 1:
        raise UsageError("--fresh N needs N >= 1 held-out scenarios")
    if args.fresh is not None and (args.island is not None or args.generation is not None):
        raise UsageError("--fresh evaluates the whole run's candidates; drop --island/--generation")
    stores = open_stores(args.run)
    results: list[fr.FreshResult] = []
    try:
        found = [b for s in stores if (b := s.best(args.island, args.generation)) is not None]
        if args.island is None and args.generation is None:
            for s in stores:
                if args.fresh is not None:
                    _refuse_custom_fresh(s)
                    results += fr.fresh_evaluate(s, n=args.fresh, start=args.start)
                else:
                    results += fr.stored(s)
    finally:
        _close(stores)
    if not found:
        where = "" if args.island is None else f" on island {args.island}"
        where += "" if args.generation is None else f" at generation {args.generation}"
        raise BtlangError(f"{args.run}: no recorded generation{where}")
    best_fresh = fr.ranked(results)[0] if results else None
    if best_fresh is not None:
        tree = parse(best_fresh.tree, f"{args.run}#{best_fresh.id}")
        ident, ea = best_fresh.id, best_fresh.ea_fitness
        comment = (f"; best of {args.run} by fresh fitness: id {ident} ({best_fresh.source}), "
                   f"{best_fresh.describe()}; {best_fresh.describe_ea()}")
    else:
        best = max(found, key=lambda b: -float("inf") if b["best_fitness"] is None else b["best_fitness"])
        tree = parse(best["tree"], f"{args.run}#{best['id']}")
        ident, ea = best["id"], best["best_fitness"]
        comment = (f"; best of {args.run}: island {best['island']} generation {best['generation']} "
                   f"id {best['id']} EA fitness {_fmt(best['best_fitness'])} (mean of "
                   f"{_fmt(best['n_evals'])} EA evaluations), operator {best['operator']}; no fresh "
                   f"evaluation (btc runs best {args.run} --fresh 256)")
    text = to_text(with_prefix(tree) if args.full else tree)
    if args.json:
        print(json.dumps({"id": ident, "tree": text, "ea_fitness": ea,
                          "fresh": best_fresh.fresh_json() if best_fresh is not None else None}))
        return 0
    print(comment)
    print(text)
    return 0


def _export_rows(store: RunStore, table: str) -> Iterator[dict]:
    if table == "population":
        for r in store.history():
            r["parents"] = " ".join(str(p) for p in json.loads(r["parents"]))
            yield r
    elif table == "individuals":
        for r in store.all_individuals():
            r["parents"] = " ".join(str(p) for p in json.loads(r["parents"]))
            yield r
    elif table == "generations":
        for r in store.generations():
            r["stats"] = json.dumps(r["stats"], sort_keys=True)
            yield r
    elif table == "migrations":
        yield from store.migrations()
    else:
        for r in store.segments():
            r["trees"] = json.dumps(r["trees"])
            yield r


def _write_csv(stores: list[RunStore], table: str, out: IO[str]) -> None:
    writer = csv.DictWriter(out, fieldnames=EXPORT_TABLES[table], extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    for store in stores:
        writer.writerows(_export_rows(store, table))


def cmd_export(args: argparse.Namespace) -> int:
    if args.output is not None:
        guard_output(args.output)
    stores = open_stores(args.run)
    try:
        if args.output is None:
            _write_csv(stores, args.table, sys.stdout)
            return 0
        try:
            with atomic_file(args.output, newline="") as f:
                _write_csv(stores, args.table, f)
        except OSError as e:
            raise BtlangError(f"{args.output}: cannot write: {e.strerror}") from None
    finally:
        _close(stores)
    print(shown(f"wrote {args.output}"), file=sys.stderr)
    return 0


def cmd_group(args: argparse.Namespace) -> int:
    from btlang.analysis import group
    from btlang.analysis.progress import progress, stoppable
    from btlang.cli.analysis_options import check_outputs, write_outputs

    if args.seeds < 1 or (args.robots is not None and args.robots < 1) or \
            (args.seconds is not None and args.seconds <= 0):
        raise UsageError("--seeds and --robots must be at least 1 and --seconds positive")
    check_outputs(args, [args.run])
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    segment = group.read_segment(args.run, args.segment)
    with stoppable(), progress(len(segment.controllers) * len(seeds), "simulating controllers") as advance:
        found = group.group(segment, seeds, args.seconds, args.robots, args.backend, args.status, advance)
    write_outputs(args, group.group_rows(found), group.COLUMNS, title=group.title(found),
                  **group.description(found))
    return 0


def run(args: argparse.Namespace) -> int:
    actions = {"list": cmd_list, "show": cmd_show, "best": cmd_best, "export": cmd_export, "group": cmd_group}
    if args.runs_command is None:
        raise UsageError("expected an action: list, show RUN, best RUN, export RUN --csv or group DIR")
    return actions[args.runs_command](args)
