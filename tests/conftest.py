"""Shared test set-up.

Under mutmut (``make mutate``, docs/testing.md) every mutated function is called through a
trampoline, which triples the stack depth of the parser's recursive descent: the 200-level
nesting tests would overflow Python's default recursion limit there, and only there.
"""

import os
import sys

if "MUTANT_UNDER_TEST" in os.environ:
    sys.setrecursionlimit(20_000)


import pytest  # noqa: E402


@pytest.fixture(scope="session")
def real_swarm_run(tmp_path_factory):
    """One small `btc evolve` run with the real swarm on (about a dozen segments, each with its
    trajectory log), shared by the analysis tests; tests that change a run work on a copy."""
    from btlang.cli.main import main

    out = tmp_path_factory.mktemp("real_swarm") / "run"
    assert main(["evolve", "--islands", "2", "--pop", "16", "--seconds", "10", "--robots", "4",
                 "--generations", "20", "--swap-every", "20", "--out", str(out), "--quiet",
                 "--fresh", "0"]) == 0
    return out
