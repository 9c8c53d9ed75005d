"""Assemble, cache and import generated simulator modules (code generation stage).

A module is a template (the runtime's world model, ``runtime/world_template.py``)
with its CONSTANTS block replaced by generated numbers and its CONTROLLER block
by a tree controller: the bytecode interpreter or specialised code. The source is
content-addressed (``sim_<sha>.py`` in the cache folder) and imported with
importlib, because Taichi re-reads kernel source from real files. The folder
is ``$BTLANG_CACHE`` or ``.cache/`` at the repository root; Taichi's offline
cache lives beside it in ``ticache/``, so a second process skips the backend
compile.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
from pathlib import Path
from types import ModuleType

from btlang.files import atomic_write

CONST_BEGIN = "# ==== BEGIN CONSTANTS"
CONST_END = "# ==== END CONSTANTS ===="
CTRL_BEGIN = "# ==== BEGIN CONTROLLER"
CTRL_END = "# ==== END CONTROLLER ===="


def cache_dir() -> Path:
    env = os.environ.get("BTLANG_CACHE")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2] / ".cache"


def build_source(template: str, consts: dict[str, object], controller: str, header: str = "") -> str:
    """``template`` with its CONSTANTS block set to ``consts`` and its CONTROLLER block to
    ``controller``, under ``header`` as comment lines."""
    text = template
    a, b = text.index(CONST_BEGIN), text.index(CONST_END)
    block = "# ==== CONSTANTS (generated) ====\n" + "".join(f"{k} = {v!r}\n" for k, v in consts.items())
    text = text[:a] + block + text[b:]
    a, b = text.index(CTRL_BEGIN), text.index(CTRL_END)
    text = text[:a] + "# ==== CONTROLLER (generated) ====\n" + controller.rstrip() + "\n\n\n" + text[b:]
    if header:
        text = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines()) + text
    return text


def load_generated(src: str, prefix: str = "bt_sim") -> ModuleType:
    """Write ``src`` to the cache folder (atomically, content-addressed) and import it.

    A cached file is used only if its content is ``src`` exactly (the hash in its name is
    the hash of what it must hold): a truncated, stale or tampered file is written again.
    The module is compiled from ``src`` itself, never from a cached ``.pyc``; the file is
    there because Taichi reads kernel source back from it."""
    h = hashlib.sha256(src.encode()).hexdigest()[:16]
    name = f"{prefix}_{h}"
    if name in sys.modules:
        return sys.modules[name]
    folder = cache_dir() / "generated"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.py"
    if not _holds(path, src):
        atomic_write(path, src)
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    try:
        exec(compile(src, str(path), "exec", dont_inherit=True), mod.__dict__)  # not our __future__s
    except BaseException:
        sys.modules.pop(name, None)
        raise
    return mod


def _holds(path: Path, src: str) -> bool:
    try:
        return path.read_text(encoding="utf-8") == src
    except (OSError, UnicodeDecodeError):
        return False
