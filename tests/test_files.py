"""Safe input (regular, bounded files only) and sets of output files written together."""

from __future__ import annotations

import os
import time

import pytest

from eectl.errors import RobotFileError
from eectl.limits import MAX_FILE_BYTES
from eectl.store import files
from eectl.store.files import read_regular_file, read_robot_bytes, remove_stale_temporaries, write_set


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


def _failing_replace(monkeypatch, name: str):
    """``os.replace`` fails (disk error) when it would put ``name`` into place."""
    real_replace = os.replace

    def replace(src, dst):
        if os.path.basename(dst) == name and not os.path.basename(src).endswith(files.KEPT):
            raise OSError(5, "Input/output error")
        real_replace(src, dst)

    monkeypatch.setattr(os, "replace", replace)


def _listing(folder) -> dict:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_a_rename_that_fails_midway_puts_the_set_back(tmp_path, monkeypatch):
    """issue 33, item 8: the first file was new and the second old (a half set)."""
    (tmp_path / "trajectory.csv").write_bytes(b"old")
    (tmp_path / "steer.json").write_bytes(b"old")
    _failing_replace(monkeypatch, "steer.json")
    with pytest.raises(OSError):
        write_set(tmp_path, {"trajectory.csv": b"new", "replan.svg": b"new", "steer.json": b"new"})
    assert _listing(tmp_path) == {"steer.json": b"old", "trajectory.csv": b"old"}  # replan.svg: not there before


def test_a_target_that_turned_into_a_folder_stops_the_set_before_any_rename(tmp_path, monkeypatch):
    """Checked again after staging: another program may have made it since the command's check."""
    (tmp_path / "trajectory.csv").write_bytes(b"old")
    real_fsync = os.fsync

    def fsync(fd):  # while staging, steer.json becomes a folder
        (tmp_path / "steer.json").mkdir(exist_ok=True)
        real_fsync(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    with pytest.raises(OSError, match="steer.json is a folder"):
        write_set(tmp_path, {"trajectory.csv": b"new", "steer.json": b"new"})
    assert (tmp_path / "trajectory.csv").read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["steer.json", "trajectory.csv"]


def test_a_removal_is_part_of_the_set(tmp_path, monkeypatch):
    """report.pdf of an earlier run goes with a report without its PDF, or stays if the set fails."""
    (tmp_path / "report.pdf").write_bytes(b"%PDF old")
    (tmp_path / "report.html").write_bytes(b"old")
    with monkeypatch.context() as patch:
        _failing_replace(patch, "report.html")
        with pytest.raises(OSError):
            write_set(tmp_path, {"report.html": b"new"}, remove=("report.pdf",))
    assert _listing(tmp_path) == {"report.html": b"old", "report.pdf": b"%PDF old"}
    write_set(tmp_path, {"report.html": b"new"}, remove=("report.pdf",))
    assert _listing(tmp_path) == {"report.html": b"new"}


def test_without_hard_links_the_old_files_are_moved_aside_and_put_back(tmp_path, monkeypatch):
    def no_links(src, dst):
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(os, "link", no_links)
    (tmp_path / "a.json").write_bytes(b"old")
    (tmp_path / "b.json").write_bytes(b"old")
    with monkeypatch.context() as patch:
        _failing_replace(patch, "b.json")
        with pytest.raises(OSError):
            write_set(tmp_path, {"a.json": b"new", "b.json": b"new"})
    assert _listing(tmp_path) == {"a.json": b"old", "b.json": b"old"}
    write_set(tmp_path, {"a.json": b"new", "b.json": b"new"})
    assert _listing(tmp_path) == {"a.json": b"new", "b.json": b"new"}


def test_an_old_files_second_name_is_not_taken_for_a_stale_temporary(tmp_path):
    """It has the old file's mtime (a hard link); a run cleaning up meanwhile must leave it."""
    old_file = tmp_path / "analysis.json"
    old_file.write_bytes(b"old")
    old = time.time() - files.STALE_TEMPORARY_S - 60
    os.utime(old_file, (old, old))
    kept = tmp_path / f".analysis.json.0123abcd{files.KEPT}"
    os.link(old_file, kept)
    remove_stale_temporaries(tmp_path, names=["analysis.json"])
    assert kept.exists()
