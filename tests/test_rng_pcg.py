"""The counter-based random generator: same key, same number; the Python and
numpy versions agree bit for bit; the numbers look uniform and independent."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from btlang.rng import MASK32, hash_key, pcg, pcg_np, rand01, rand01_np

u32 = st.integers(0, MASK32)


@settings(max_examples=200, deadline=None)
@given(u32, u32, u32, u32, u32)
def test_same_key_same_number(seed, sim, robot, tick, channel):
    a = rand01(seed, sim, robot, tick, channel)
    assert a == rand01(seed, sim, robot, tick, channel)
    assert isinstance(a, np.float32) and 0.0 <= a < 1.0
    assert float(a) * 2**24 == int(float(a) * 2**24)  # 24 random bits, exact in float32


def test_python_and_numpy_agree_over_many_keys():
    rng = np.random.default_rng(1)
    keys = rng.integers(0, 2**32, size=(5, 20000), dtype=np.uint64)
    keys[:, :8] = [[0], [1], [MASK32], [2**31], [12345]][:5]  # edge values too
    got = rand01_np(*keys)
    want = np.array([rand01(*map(int, keys[:, i])) for i in range(keys.shape[1])], dtype=np.float32)
    assert got.dtype == np.float32
    assert np.array_equal(got, want)


def test_pcg_python_and_numpy_agree():
    v = np.concatenate([np.arange(1000), np.array([MASK32, MASK32 - 1, 2**31, 2**31 - 1])])
    assert [pcg(int(x)) for x in v] == pcg_np(v).tolist()


def test_numpy_version_broadcasts():
    ticks = np.arange(600)
    row = rand01_np(3, 0, 2, ticks, 1025)
    assert row.shape == (600,)
    assert row[17] == rand01(3, 0, 2, 17, 1025)


def test_every_key_part_changes_the_number():
    base = (11, 3, 4, 50, 1030)
    x = rand01(*base)
    for i in range(5):
        other = list(base)
        other[i] += 1
        assert rand01(*other) != x


def test_numbers_are_uniform():
    draws = rand01_np(0, 0, np.arange(16)[:, None], np.arange(6000)[None, :], 1024).ravel()
    assert abs(draws.mean() - 0.5) < 0.005
    assert abs(draws.var() - 1 / 12) < 0.002
    counts, _ = np.histogram(draws, bins=20, range=(0, 1))
    expected = draws.size / 20
    chi2 = float(((counts - expected) ** 2 / expected).sum())
    assert chi2 < 45  # 19 degrees of freedom: p < 0.001 is 43.8


def test_neighbouring_ticks_are_uncorrelated():
    seq = rand01_np(5, 1, 2, np.arange(50000), 1024).astype(np.float64)
    r = np.corrcoef(seq[:-1], seq[1:])[0, 1]
    assert abs(r) < 0.02


def test_hash_key_is_32_bit():
    assert all(0 <= hash_key(s, 1, 2, 3, 4) <= MASK32 for s in range(100))
