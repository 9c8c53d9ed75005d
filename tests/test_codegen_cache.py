"""Generated modules come from the cache only when the file holds exactly their source."""

from __future__ import annotations

import hashlib

import pytest

from btlang.codegen import module


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("BTLANG_CACHE", str(tmp_path))
    return tmp_path / "generated"


def path_for(src: str, prefix: str, cache) -> object:
    return cache / f"{prefix}_{hashlib.sha256(src.encode()).hexdigest()[:16]}.py"


@pytest.mark.parametrize("damage", ["VALUE = 666\n", "", "VALUE = 4", b"\xff\xfe"])
def test_a_tampered_or_damaged_cached_module_is_written_again(cache, damage):
    src = "VALUE = 41 + 1\n"
    prefix = f"test_cache_{abs(hash(repr(damage)))}"
    path = path_for(src, prefix, cache)
    path.parent.mkdir(parents=True)
    if isinstance(damage, bytes):
        path.write_bytes(damage)
    else:
        path.write_text(damage)
    mod = module.load_generated(src, prefix)
    assert mod.VALUE == 42
    assert path.read_text() == src


def test_a_cached_module_is_used_as_it_is_and_imported_once(cache):
    src = "import itertools\nCOUNTER = itertools.count()\nFIRST = next(COUNTER)\n"
    a = module.load_generated(src, "test_cache_once")
    b = module.load_generated(src, "test_cache_once")
    assert a is b and a.FIRST == 0
    assert path_for(src, "test_cache_once", cache).read_text() == src
    assert not list(cache.glob("*.tmp"))


def test_a_generated_module_does_not_inherit_the_loaders_future_imports(cache):
    """Taichi reads kernel annotations as objects: the loader's own ``from __future__ import
    annotations`` must not turn them into strings."""
    mod = module.load_generated("def f(x: int) -> int:\n    return x\n", "test_cache_future")
    assert mod.f.__annotations__ == {"x": int, "return": int}
