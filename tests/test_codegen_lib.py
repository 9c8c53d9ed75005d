"""The Taichi twins in btlang.codegen.taichi_lib agree bit for bit with btlang.f32math and btlang.rng."""

import numpy as np
import pytest

from btlang import f32math as fm
from btlang import rng
from runtime.taichi_env import ensure_init

ensure_init("cpu")
import taichi as ti  # noqa: E402

from btlang.codegen import taichi_lib as L  # noqa: E402

N = 4096
xs = ti.field(ti.f32, N)
ys = ti.field(ti.f32, N)
out = ti.field(ti.f32, (N, 6))
keys = ti.field(ti.u32, (N, 5))
hashes = ti.field(ti.u32, (N, 2))
rands = ti.field(ti.f32, N)
turns = ti.Vector.field(2, ti.f32, N)


@ti.kernel
def apply_all():
    for i in range(N):
        x, y = xs[i], ys[i]
        out[i, 0] = L.atan2(y, x)
        out[i, 1] = L.angle_deg(x, y)
        out[i, 2] = L.norm(x, y)
        out[i, 3] = L.sat(x * 1e6)
        out[i, 4] = L.clamp(x, -1.0, 1.0)
        out[i, 5] = L.py_max(x, y)
        k = keys[i, 0]
        hashes[i, 0] = L.pcg(k)
        hashes[i, 1] = L.hash_key(keys[i, 0], keys[i, 1], keys[i, 2], keys[i, 3], keys[i, 4])
        rands[i] = L.rand01(keys[i, 0], keys[i, 1], keys[i, 2], keys[i, 3], keys[i, 4])
        turns[i] = L.cos_sin(x * 4.0)


@pytest.fixture(scope="module")
def results():
    g = np.random.default_rng(1)
    x = g.normal(size=N).astype(np.float32)
    y = g.normal(size=N).astype(np.float32)
    special = np.array([0.0, -0.0, 1.0, -1.0, 1e-30, -1e-30, 3.0, -3.0], np.float32)
    x[: len(special) ** 2] = np.repeat(special, len(special))
    y[: len(special) ** 2] = np.tile(special, len(special))
    k = g.integers(0, 2**32, size=(N, 5), dtype=np.uint64).astype(np.uint32)
    k[:4] = [[0, 0, 0, 0, 0], [2**32 - 1] * 5, [1, 2, 3, 4, 5], [0, 0, 0, 0, 1024]]
    xs.from_numpy(x)
    ys.from_numpy(y)
    keys.from_numpy(k)
    apply_all()
    return x, y, k, out.to_numpy(), hashes.to_numpy(), rands.to_numpy(), turns.to_numpy()


def test_float_helpers_match_f32math_bit_for_bit(results):
    x, y, _, o, _, _, _ = results
    for i in range(N):
        a, b = x[i], y[i]
        expect = [
            fm.atan2(b, a),
            fm.angle_deg(a, b),
            fm.norm(a, b),
            fm.sat(np.float32(a * np.float32(1e6))),
            fm.clamp(a, np.float32(-1), np.float32(1)),
            max(a, b),
        ]
        got = o[i]
        for j, e in enumerate(expect):
            assert np.float32(e).tobytes() == np.float32(got[j]).tobytes() or (e == 0 and got[j] == 0), (
                i,
                j,
                a,
                b,
            )


def test_pcg_hash_and_rand01_match_numpy_bit_for_bit(results):
    _, _, k, _, h, r, _ = results
    assert np.array_equal(h[:, 0], rng.pcg_np(k[:, 0]).astype(np.uint32))
    expect = [rng.hash_key(*map(int, row)) for row in k[:64]]
    assert h[:64, 1].tolist() == expect
    assert np.array_equal(r, rng.rand01_np(k[:, 0], k[:, 1], k[:, 2], k[:, 3], k[:, 4]))
    assert r.min() >= 0.0 and r.max() < 1.0


def test_cos_sin_matches_f32math_bit_for_bit(results):
    x, _, _, _, _, _, turns = results
    expect = np.array([fm.cos_sin(np.float32(v * np.float32(4.0))) for v in x], np.float32)
    assert expect.tobytes() == turns.tobytes()
