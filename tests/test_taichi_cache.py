"""Taichi's offline cache and processes that are killed: Taichi writes what a process compiled
only when its program ends, so a killed process (a Ray worker, stopped by Ray) loses it unless
``runtime.taichi_env.save_cache`` wrote it first; Taichi is then ended in that process."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from runwatch import cached_kernels

ROOT = Path(__file__).resolve().parent.parent

COMPILE_THEN_DIE = """
import os, signal, sys
import taichi as ti
from runtime.taichi_env import ensure_init, save_cache
from btlang.errors import BtlangError
ensure_init("cpu")
total = ti.field(ti.i32, shape=())
@ti.kernel
def count(n: ti.i32):
    for i in range(n):
        total[None] += i
count(10)
assert total[None] == 45
if sys.argv[1] == "save":
    save_cache()
    save_cache()  # a second call does nothing
    try:
        ensure_init("cpu")
    except BtlangError as e:
        print(e, file=sys.stderr)
os.kill(os.getpid(), signal.SIGKILL)
"""




def killed_after_compiling(cache: Path, how: str) -> str:
    env = dict(os.environ, BTLANG_CACHE=str(cache))
    script = cache.parent / f"{cache.name}.py"  # Taichi reads a kernel's source from its file
    script.write_text(COMPILE_THEN_DIE)
    done = subprocess.run([sys.executable, str(script), how], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == -9, done.stderr
    return done.stderr


def test_a_killed_process_keeps_what_it_compiled_only_after_save_cache(tmp_path):
    killed_after_compiling(tmp_path / "lost", "kill")
    assert cached_kernels(tmp_path / "lost") == []
    err = killed_after_compiling(tmp_path / "kept", "save")
    assert cached_kernels(tmp_path / "kept")
    assert ("Taichi was ended in this process (runtime.taichi_env.save_cache); start a new one"
            in err)
