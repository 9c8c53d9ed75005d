"""Re-run each mutant that mutmut reports as survived, in a fresh process, against the whole test selection.

mutmut forks its workers from a process that has already imported the code under test, and runs
only the tests that its coverage pass saw calling the mutated function. Mutants in code that runs
at import time (btlang's rule tables, built when `btlang.reducer.rules` is imported) are therefore
never active in a worker and are reported as survivors, whatever the tests do. Here each survivor
runs in a new interpreter with ``MUTANT_UNDER_TEST`` set before anything is imported, against the
test files of ``[tool.mutmut]`` that own its module (``OWNERS``; all of them for other modules), so
a survivor that is left is one those tests really miss. The tests are first copied again into
``mutants/``, so tests written since ``mutmut run`` count.

    .venv/bin/python tools/recheck_survivors.py [--jobs 2] [--timeout 600] [PATTERN]

Run after ``mutmut run`` (``make mutate`` does both). Prints each mutant killed on recheck and
each that still survives, and writes ``mutants/recheck-PATTERN.json``.
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import os
import re
import shutil
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parents[1]
MUTANTS = ROOT / "mutants"


def survivors(pattern: str, unchecked: bool = False) -> list[str]:
    """Names of the mutants that ``mutmut results`` lists as survived (and, with ``unchecked``, those
    it has not run yet), matching ``pattern``."""
    out = subprocess.run([sys.executable, "-m", "mutmut", "results", "--all", "true"], cwd=ROOT,
                         capture_output=True, text=True, check=True).stdout
    wanted = {"survived", "not checked"} if unchecked else {"survived"}
    names = []
    for line in out.splitlines():
        name, _, status = line.strip().rpartition(": ")
        if status in wanted and fnmatch.fnmatchcase(name, pattern):
            names.append(name)
    return names


# The test files that own a module, by the module's name: a survivor is re-run against these
# (a mutant they miss counts as surviving, even if some other file would kill it).
OWNERS = {"btlang.reducer.": ("test_reducer_",), "btlang.parser.": ("test_parser_",),
          "btlang.errors": ("test_parser_",), "btlang.f32math": ("test_f32math",),
          "btlang.evolution.": ("test_evolution_", "test_migrant_", "test_island_", "test_checkpoint_",
                                "test_transport_"),
          "runtime.fitness": ("test_runtime_fitness",)}


# A quick first look for modules with many survivors: the cheap exact tests of one file (the law
# table against the docs, every law's positive and negative case). A mutant they kill is killed;
# one they miss runs the owners' whole files.
QUICK = {"btlang.reducer.": ("tests/test_reducer_laws.py", "not random_context")}


def mutmut_settings() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["mutmut"]


def pytest_command(name: str) -> list[str]:
    """The test run of ``[tool.mutmut]`` (its extra arguments, then its test selection) narrowed to
    the files that own the mutated module, when there are such files."""
    conf = mutmut_settings()
    files = conf.get("pytest_add_cli_args_test_selection", [])
    prefixes = next((v for k, v in OWNERS.items() if name.startswith(k)), ())
    owned = [f for f in files if Path(f).name.startswith(prefixes)] if prefixes else []
    owned.sort(key=lambda f: (ROOT / f).stat().st_size)  # small files first: -x stops at the first failure
    return [sys.executable, "-m", "pytest", "-p", "no:cacheprovider", *conf.get("pytest_add_cli_args", []),
            *(owned or files)]


def check(name: str, timeout: float) -> tuple[str, str, float]:
    """Run the tests with mutant ``name`` active: ("killed" | "survived" | "timeout", name, seconds)."""
    env = {**os.environ, "MUTANT_UNDER_TEST": name, "PYTHONDONTWRITEBYTECODE": "1"}
    t0 = time.perf_counter()
    commands = [pytest_command(name)]
    quick = next((v for k, v in QUICK.items() if name.startswith(k)), None)
    if quick is not None:
        base = [sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "-p", "no:randomly", "-n", "0",
                "-q", "-x"]
        commands.insert(0, [*base, quick[0], "-k", quick[1]])
    try:
        for command in commands:
            if subprocess.run(command, cwd=MUTANTS, env=env, capture_output=True, timeout=timeout).returncode:
                return "killed", name, time.perf_counter() - t0
    except subprocess.TimeoutExpired:
        return "timeout", name, time.perf_counter() - t0
    return "survived", name, time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("pattern", nargs="?", default="*", help="only the mutants whose names match (fnmatch)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="mutants run at once")
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds per mutant (default 600)")
    ap.add_argument("--unchecked", action="store_true",
                    help="also run the mutants mutmut has not run yet (an interrupted mutmut run)")
    args = ap.parse_args()
    if not MUTANTS.is_dir():
        print("recheck_survivors: no mutants/ folder: run `mutmut run` first", file=sys.stderr)
        return 1
    names = survivors(args.pattern, args.unchecked)
    # The tests as they are now (mutmut copied them when it started; tests are never mutated).
    shutil.copytree(ROOT / "tests", MUTANTS / "tests", dirs_exist_ok=True)
    print(f"rechecking {len(names)} survivors in fresh processes, {args.jobs} at a time", flush=True)
    results: dict[str, list[str]] = {"killed": [], "survived": [], "timeout": []}
    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        futures = [pool.submit(check, n, args.timeout) for n in names]
        for i, fut in enumerate(futures, 1):
            status, name, seconds = fut.result()
            results[status].append(name)
            print(f"[{i}/{len(names)}] {status:8} {name} ({seconds:.0f} s)", flush=True)
    stem = re.sub(r"[^A-Za-z0-9_.]+", "_", args.pattern).strip("_") or "all"
    (MUTANTS / f"recheck-{stem}.json").write_text(json.dumps(results, indent=1), encoding="utf-8")
    print(f"killed on recheck {len(results['killed'])}, timed out {len(results['timeout'])}, "
          f"still surviving {len(results['survived'])} (mutants/recheck-{stem}.json)")
    for name in results["survived"]:
        print(f"    {name}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
