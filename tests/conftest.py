"""Shared test set-up.

The suite runs one test process per core (pytest-xdist, ``-n auto`` in pyproject.toml, at most
``MAX_WORKERS``), each file's tests together in one process, and every Taichi in it (the test
processes, the ``btc`` processes they start, Ray's workers) single-threaded
(``BTLANG_CPU_THREADS=1``): compiling is single-threaded anyway, so two processes keep two cores
busy where one two-threaded process left one idle, and one thread count means one Taichi
offline-cache entry per module for all of them (the thread count is part of its key). Tests that
start a local Ray are one group (``xdist_group("ray")``), run in one process one after
another, and hold a lock while they run (``ray_alone``): they count Ray's processes.

Under mutmut (``make mutate``, docs/testing.md) every mutated function is called through a
trampoline, which triples the stack depth of the parser's recursive descent: the 200-level
nesting tests would overflow Python's default recursion limit there, and only there.
"""

import fcntl
import os
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

os.environ.setdefault("BTLANG_CPU_THREADS", "1")
if "MUTANT_UNDER_TEST" in os.environ:
    sys.setrecursionlimit(20_000)


import pytest  # noqa: E402

MAX_WORKERS = 4  # more test processes than this only wait on each other's subprocesses and disks


def pytest_xdist_auto_num_workers(config) -> int:
    return max(1, min(MAX_WORKERS, len(os.sched_getaffinity(0))))


@pytest.hookimpl(wrapper=True)
def pytest_collection_modifyitems(items) -> Iterator[None]:
    """``--dist loadgroup`` (pyproject.toml): a test's group is its file, so a file's tests (and
    its module fixtures) stay in one process, unless the test names its group: every test that
    starts a local Ray is in group ``ray``, which runs in one process, one test after another.

    pytest-xdist 3.8 tells its scheduler a test's group by writing ``test@group`` into
    ``item._nodeid``, which pytest 9 no longer reads (a node's id is ``item._id``), so without the
    copy below every test was scheduled on its own: module fixtures were built in both processes
    and the Ray tests ran in both, each waiting on the other's lock."""
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(item.path.stem))
    yield  # xdist's own hook runs here
    for item in items:
        grouped = item.__dict__.get("_nodeid")
        if isinstance(grouped, str) and grouped != item.nodeid:
            item._id = type(item._id).parse(grouped)


@pytest.fixture
def ray_alone() -> Iterator[None]:
    """Hold the machine's Ray test lock for this test: no other test process (of this session or
    another one on this machine) runs a local Ray meanwhile."""
    with open(Path(tempfile.gettempdir()) / "btlang-tests-ray.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


@pytest.fixture(scope="session")
def real_swarm_run(tmp_path_factory):
    """One small `btc evolve` run with the real swarm on (about a dozen segments, each with its
    trajectory log), shared by the analysis tests; tests that change a run work on a copy.

    The run is made once per test session: the first test process to need it evolves it (under a
    lock), and every process gets its own copy of it, as if it had evolved it itself (the run is
    deterministic; a private copy means no process ever sees another one's open store)."""
    import shutil

    from btlang.cli.main import main

    base = tmp_path_factory.getbasetemp()
    shared = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base  # the session's folder
    made, done = shared / "real_swarm_made" / "run", shared / "real_swarm_made.done"
    with open(shared / "real_swarm_made.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            if not done.exists():
                shutil.rmtree(made.parent, ignore_errors=True)  # what a failed try left
                assert main(["evolve", "--islands", "2", "--pop", "16", "--seconds", "10", "--robots", "4",
                             "--generations", "20", "--swap-every", "20", "--out", str(made), "--quiet",
                             "--fresh", "0"]) == 0
                done.touch()
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
    out = tmp_path_factory.mktemp("real_swarm") / "run"
    shutil.copytree(made, out)
    return out
