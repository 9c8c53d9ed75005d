"""btlang.files: the one atomic write. A reader sees the old file or the new one, never part of one,
and a failed write leaves the old file and no temporary file behind."""

import os
import stat

import pytest

from btlang.files import atomic_file, atomic_write


def _mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def test_new_file_gets_its_text_exactly_and_the_umasks_mode(tmp_path):
    path = tmp_path / "out.bt"
    atomic_write(path, "(seq)\r\nx\n")
    assert path.read_bytes() == b"(seq)\r\nx\n"  # no line-end translation either way
    assert os.listdir(tmp_path) == ["out.bt"]
    old = os.umask(0o077)
    try:
        atomic_write(tmp_path / "private.json", "{}")
        os.umask(0o002)
        atomic_write(tmp_path / "shared.json", "{}")
        with open(tmp_path / "plain.json", "w"):  # the oracle: what open() gives a new file
            pass
    finally:
        os.umask(old)
    assert _mode(tmp_path / "private.json") == 0o600
    assert _mode(tmp_path / "shared.json") == _mode(tmp_path / "plain.json") == 0o664


def test_replacing_keeps_the_old_files_permissions(tmp_path):
    path = tmp_path / "secret.json"
    path.write_text("old")
    os.chmod(path, 0o600)
    atomic_write(path, b"new")
    assert path.read_bytes() == b"new"
    assert _mode(path) == 0o600


def test_a_failure_while_writing_leaves_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "log.npz"
    path.write_bytes(b"old contents")
    with pytest.raises(RuntimeError), atomic_file(path, binary=True) as f:
        f.write(b"half of the new")
        raise RuntimeError("interrupted")
    assert path.read_bytes() == b"old contents"
    assert os.listdir(tmp_path) == ["log.npz"]


def test_a_target_that_cannot_be_replaced_raises_oserror_and_leaves_nothing(tmp_path):
    target = tmp_path / "runs"  # a folder in the way: the rename fails, even for root
    target.mkdir()
    (target / "run.sqlite").write_bytes(b"keep")
    with pytest.raises(OSError):
        atomic_write(target, "text")
    assert sorted(os.listdir(tmp_path)) == ["runs"]
    assert (target / "run.sqlite").read_bytes() == b"keep"


def test_csv_style_newlines_are_written_untranslated(tmp_path):
    path = tmp_path / "t.csv"
    with atomic_file(path, newline="") as f:
        f.write("a,b\r\n1,2\r\n")
    assert path.read_bytes() == b"a,b\r\n1,2\r\n"


def test_a_pipe_or_a_link_to_one_is_written_into_not_replaced(tmp_path):
    """What holds for /dev/null and /dev/stdout, on a named pipe of the test's own (replacing a
    device here would damage the machine if it failed)."""
    import threading

    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    link = tmp_path / "to_pipe"
    link.symlink_to(fifo)
    for target, data in ((fifo, "through the pipe\n"), (link, b"\x00\x01 through the link")):
        got: list[bytes] = []
        reader = threading.Thread(target=lambda out=got: out.append(fifo.read_bytes()), daemon=True)
        reader.start()
        atomic_write(target, data)
        reader.join(10)
        assert got == [data if isinstance(data, bytes) else data.encode()]
    assert fifo.is_fifo() and link.is_symlink() and os.readlink(link) == str(fifo)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe", "to_pipe"]  # no temporary left
