"""A damaged trajectory log is a clear error naming what is wrong, never an internal error."""

from __future__ import annotations

import numpy as np
import pytest

from btlang.errors import BtlangError
from btlang.parser import parse
from runtime import api
from runtime.config import SimConfig
from runtime.trajlog import ARRAYS, TrajectoryLog


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    path = tmp_path_factory.mktemp("log") / "good.npz"
    tree = parse("(sel avoiding (movcv vgoal 1 0))")
    api.log_trajectory(tree, SimConfig(robots=2, seconds=1)).save(str(path))
    return path


def rewritten(tmp_path, good, change) -> str:
    arrays = dict(np.load(good))
    change(arrays)
    path = tmp_path / "changed.npz"
    np.savez(path, **arrays)
    return str(path)


def forged_header(tmp_path, good) -> str:
    """The good log with its poses' .npy header saying (1e11, 2, 3) float32: a few bytes that would
    have numpy allocate 2.6 TB."""
    import io
    import zipfile

    path = tmp_path / "forged.npz"
    with zipfile.ZipFile(good) as src, zipfile.ZipFile(path, "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "poses.npy":
                header = np.lib.format.header_data_from_array_1_0(np.zeros((1, 2, 3), np.float32))
                header["shape"] = (110_000_000_000, 2, 3)
                out = io.BytesIO()
                np.lib.format.write_array_header_1_0(out, header)
                data = out.getvalue() + data[-24:]
            dst.writestr(info.filename, data)
    return str(path)


def test_a_good_log_loads(good):
    log = TrajectoryLog.load(str(good))
    assert log.ticks == 10 and log.robots == 2


@pytest.mark.parametrize("make, words", [
    (lambda tmp, good: tmp.joinpath("text.npz").write_text("garbage") and str(tmp / "text.npz"),
     "not an .npz archive"),
    (lambda tmp, good: tmp.joinpath("cut.npz").write_bytes(good.read_bytes()[:2000]) and str(tmp / "cut.npz"),
     "not a zip file"),
    (lambda tmp, good: rewritten(tmp, good, lambda a: a.pop("poses")), "no array 'poses'"),
    (lambda tmp, good: rewritten(tmp, good, lambda a: a.update(vup=a["vup"][:-1])),
     "vup has shape (9, 2, 2), expected (10, 2, 2) for 10 ticks of 2 robots"),
    (lambda tmp, good: rewritten(tmp, good, lambda a: a.update(prox=a["prox"][:, :, :7])),
     "prox has shape (10, 2, 7), expected (10, 2, 8)"),
    (lambda tmp, good: rewritten(tmp, good, lambda a: a.update(status=a["status"][:, 0])),
     "status has shape (10,), expected (ticks, robots)"),
    (lambda tmp, good: rewritten(tmp, good, lambda a: a.update(frisbee=np.array([object()], dtype=object))),
     "not a btlang trajectory log"),
    (lambda tmp, good: rewritten(tmp, good, lambda a: a.update(poses=a["poses"].astype(str))),
     "poses holds <U"),
    (lambda tmp, good: rewritten(tmp, good, lambda a: a.update(meta=np.array("[" * 100_000))),
     "not a btlang trajectory log"),
    (lambda tmp, good: rewritten(tmp, good, lambda a: a["poses"].__setitem__((3, 0, 0), np.nan)),
     "poses holds values that are not finite"),
    (lambda tmp, good: rewritten(tmp, good, lambda a: a["status"].__setitem__((0, 1), 99)),
     "status holds values other than 0, 1, 2"),
    (lambda tmp, good: rewritten(tmp, good, lambda a: a["acting"].__setitem__((0, 0), -500)),
     "acting holds node indices outside -1..32767"),
    (lambda tmp, good: rewritten(tmp, good, lambda a: a.update(meta=np.array('{"tree": 5}'))),
     "its meta's tree is not text"),
    (lambda tmp, good: rewritten(tmp, good, lambda a: a.update(meta=np.array('{"dt": -1}'))),
     "its meta's dt is not a positive number"),
    (lambda tmp, good: rewritten(tmp, good, lambda a: a.update(meta=np.array('{"robot_radius": "x"}'))),
     "its meta's robot_radius is not a positive number"),
    (lambda tmp, good: rewritten(tmp, good, lambda a: a.update(meta=np.array("[1]"))),
     "its meta is not a JSON object"),
    (lambda tmp, good: forged_header(tmp, good), "poses declares 2640000000000 bytes, more than"),
])
def test_a_damaged_log_is_a_clear_error(tmp_path, good, make, words):
    path = make(tmp_path, good)
    with pytest.raises(BtlangError) as err:
        TrajectoryLog.load(path)
    assert words in str(err.value) and str(err.value).startswith(f"{path}: not a btlang trajectory log")


def test_every_array_has_a_shape_to_be_checked_against():
    from runtime.trajlog import SHAPES

    assert set(SHAPES) == set(ARRAYS)


def test_a_log_that_would_unpack_into_too_much_memory_is_refused(tmp_path, good, monkeypatch):
    from runtime import trajlog

    monkeypatch.setattr(trajlog, "MAX_UNPACKED_BYTES", 1000)  # the good log unpacks to more than that
    with pytest.raises(BtlangError, match="it would unpack to"):
        TrajectoryLog.load(str(good))
