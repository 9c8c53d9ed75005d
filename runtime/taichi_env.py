"""Taichi initialisation: once per process, with the settings every btlang kernel assumes.

Runtime stage. ``fast_math=False`` keeps float32 results identical across code
shapes (bytecode vs specialised) and equal to numpy; ``advanced_optimization`` is on
(``BTLANG_TI_ADVANCED_OPT=0`` turns it off, which compiles faster and runs slower); the
CPU loop settings let fewer than 1024 simulations use every core (docs/runtime.md,
"Taichi settings").
The offline cache lives in ``<cache>/ticache`` (``btlang.codegen.module.cache_dir``).
Arches: ``cpu`` (the reference), ``vulkan`` and ``cuda``; an arch Taichi cannot start here is an
error, not a silent fall-back to the CPU (docs/runtime.md, "Where it runs").
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
from pathlib import Path

from btlang.codegen.module import cache_dir
from btlang.errors import BtlangError

_ARCH: str | None = None
_SAVED = "saved"  # _ARCH once save_cache has ended Taichi in this process
ARCHES = ("cpu", "cuda", "vulkan")  # Taichi backends btlang runs on (docs/runtime.md, "Where it runs")


def arch_usable(arch: str) -> bool:
    """Whether ``ensure_init(arch)`` succeeds on this machine, probed in a new process (Taichi holds
    one arch per process, so this one's is left alone)."""
    probe = f"from runtime.taichi_env import ensure_init; ensure_init({arch!r})"
    root = Path(__file__).resolve().parents[1]
    done = subprocess.run([sys.executable, "-c", probe], cwd=root, capture_output=True, timeout=600)
    return done.returncode == 0


def ensure_init(arch: str = "cpu", cpu_threads: int | None = None) -> None:
    """Initialise Taichi for ``arch`` unless already done; a different arch is an error."""
    global _ARCH
    if arch not in ARCHES:
        raise BtlangError(f"unknown arch {arch!r} (choose from {', '.join(ARCHES)})")
    if _ARCH == _SAVED:
        raise BtlangError("Taichi was ended in this process (runtime.taichi_env.save_cache); start a new one")
    if _ARCH is not None:
        if _ARCH != arch:
            raise BtlangError(f"Taichi already runs on {_ARCH} in this process; start a new one for {arch}")
        return
    with contextlib.redirect_stdout(sys.stderr):  # Taichi's banners must not pollute --json output
        _init(arch, cpu_threads)
    _ARCH = arch


def save_cache() -> None:
    """Write what this process compiled to Taichi's offline cache now, and end Taichi here.

    Taichi writes its cache only when its program ends (at exit, or ``ti.reset``), so a process
    that is killed (as Ray stops its workers) loses what it compiled. After this, Taichi cannot be
    used in this process again (``ensure_init`` refuses): call it when the process is done."""
    global _ARCH
    if _ARCH is None or _ARCH == _SAVED:
        return
    import taichi as ti

    ti.reset()
    _ARCH = _SAVED


def _init(arch: str, cpu_threads: int | None) -> None:
    # Our stdout redirect above would make Taichi think it runs in a notebook shell and
    # buffer kernel prints; say it does not.
    os.environ.setdefault("TI_ENABLE_PYBUF", "0")
    import taichi as ti

    threads = cpu_threads or int(os.environ.get("BTLANG_CPU_THREADS", "0")) or None
    kwargs = {"cpu_max_num_threads": threads} if threads else {}
    ti.init(
        arch=getattr(ti, arch),
        default_fp=ti.f32,
        default_ip=ti.i32,
        fast_math=False,
        advanced_optimization=os.environ.get("BTLANG_TI_ADVANCED_OPT", "1") == "1",
        offline_cache=True,
        offline_cache_file_path=str(cache_dir() / "ticache"),
        make_cpu_multithreading_loop=False,
        default_cpu_block_dim=16,
        random_seed=0,
        log_level=ti.WARN,
        **kwargs,
    )
    if ti.lang.impl.current_cfg().arch != getattr(ti, arch):
        raise BtlangError(f"--arch {arch}: {_MISSING[arch]}; use --arch cpu")


_MISSING = {
    "cpu": "the CPU backend did not start",
    "cuda": "no usable CUDA GPU on this machine (Taichi fell back to the CPU)",
    "vulkan": "no usable Vulkan device on this machine (Debian's mesa-vulkan-drivers has a software one)",
}
