"""Safe input (regular, bounded files only) and sets of output files written together."""

from __future__ import annotations

import os
import time

import pytest

from eectl import files
from eectl.budget import MAX_FILE_BYTES
from eectl.errors import RobotFileError
from eectl.files import read_regular_file, read_robot_bytes, remove_stale_temporaries, write_set


def test_a_regular_file_is_read(tmp_path):
    (tmp_path / "a.toml").write_bytes(b"name = 'x'\n")
    assert read_regular_file(tmp_path / "a.toml", 100) == b"name = 'x'\n"


@pytest.mark.parametrize("make", ["fifo", "device", "directory", "too large"])
def test_anything_else_is_refused_at_once(tmp_path, make):
    path = tmp_path / "robot.toml"
    if make == "fifo":
        os.mkfifo(path)  # a reader would wait for a writer forever
    elif make == "device":
        path.symlink_to("/dev/zero")  # a reader would grow without end
    elif make == "directory":
        path.mkdir()
    else:
        path.write_bytes(b"#" * (MAX_FILE_BYTES + 1))
    start = time.monotonic()
    with pytest.raises(OSError):
        read_regular_file(path, MAX_FILE_BYTES)
    assert time.monotonic() - start < 5
    with pytest.raises(RobotFileError) as info:
        read_robot_bytes(path)
    assert "robot.toml" in str(info.value) and "cannot read" in str(info.value)


def test_a_link_is_refused_where_links_are_not_followed(tmp_path):
    (tmp_path / "real.json").write_bytes(b"{}")
    (tmp_path / "link.json").symlink_to(tmp_path / "real.json")
    assert read_regular_file(tmp_path / "link.json", 10) == b"{}"
    with pytest.raises(OSError):
        read_regular_file(tmp_path / "link.json", 10, follow_links=False)


def test_a_set_is_renamed_in_order_after_every_file_is_staged(tmp_path, monkeypatch):
    renamed = []
    real_replace = os.replace

    def replace(src, dst):
        # every file of the set is complete before the first rename
        assert len([p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]) == 2 - len(renamed)
        renamed.append(os.path.basename(dst))
        real_replace(src, dst)

    monkeypatch.setattr(os, "replace", replace)
    write_set(tmp_path, {"trajectory.csv": b"t\n", "steer.json": b"{}\n"})
    assert renamed == ["trajectory.csv", "steer.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["steer.json", "trajectory.csv"]


def test_a_set_that_fails_while_staging_writes_nothing(tmp_path, monkeypatch):
    (tmp_path / "steer.json").write_bytes(b"old")
    calls = []
    real_fsync = os.fsync

    def fsync(fd):
        calls.append(fd)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        real_fsync(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    with pytest.raises(OSError):
        write_set(tmp_path, {"trajectory.csv": b"new", "steer.json": b"new"})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["steer.json"]
    assert (tmp_path / "steer.json").read_bytes() == b"old"


def test_stale_temporaries_are_removed_and_fresh_ones_kept(tmp_path):
    stale = tmp_path / ".analysis.json.abc123.tmp"
    fresh = tmp_path / ".analysis.json.def456.tmp"
    other = tmp_path / ".notes.txt.zzz.tmp"
    for path in (stale, fresh, other):
        path.write_bytes(b"x" * 1000)
    old = time.time() - files.STALE_TEMPORARY_S - 60
    os.utime(stale, (old, old))
    os.utime(other, (old, old))
    remove_stale_temporaries(tmp_path, names=["analysis.json"])
    assert not stale.exists()
    assert fresh.exists()  # another run may be writing it now
    assert other.exists()  # not one of ours
    write_set(tmp_path, {"notes.txt": b"n"})
    assert not other.exists()
