"""Output folders and targets are checked before any computation (issue 33, item 8).

Every command states the files it writes (`eectl.store.files.Outputs`); a folder that cannot be
created or written, or a target that is there and is not a regular file, is refused with one
line naming --out and the target, exit status 2, before anything is computed: no output, no
cache entry.  The computations are replaced by functions that fail the test if called.
"""

from __future__ import annotations

import errno
import os
import socket
import stat
from pathlib import Path

import pytest
from click.testing import CliRunner

import eectl
from eectl import pipeline
from eectl.cli import main
from eectl.errors import OptionError
from eectl.reporting import render
from eectl.store.files import Outputs, unwritable
from eectl.studies import cached

ROOT = Path(__file__).resolve().parent.parent
ROBOTS = ROOT / "robots"
PPR = ROBOTS / "ppr.toml"


def _computed(*args, **kwargs):
    raise AssertionError("computed before the output was checked")


@pytest.fixture
def no_computation(monkeypatch, tmp_path):
    """The cache in an empty folder, the current folder a fresh one, and every computation a failure."""
    monkeypatch.setenv("EECTL_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.chdir(tmp_path)
    for name in ("cached_analysis", "cached_steer"):
        monkeypatch.setattr(pipeline, name, _computed)
    for name in ("cached_robustness", "cached_sweep"):
        monkeypatch.setattr(cached, name, _computed)
    monkeypatch.setattr(render, "build_reports", _computed)
    monkeypatch.setattr(render, "build_report", _computed)
    return tmp_path


def _tree(folder: Path) -> dict:
    """Every path under ``folder`` and what it is (a file's bytes, else its kind)."""
    out = {}
    for path in sorted(folder.rglob("*")):
        mode = path.lstat().st_mode
        out[path] = path.read_bytes() if stat.S_ISREG(mode) else stat.S_IFMT(mode)
    return out


def refused(args, target, folder: Path):
    """``eectl ARGS`` exits 2 with one line naming --out and ``target``, and writes nothing in ``folder``."""
    before = _tree(folder)
    result = CliRunner().invoke(main, [str(a) for a in args])
    assert result.exit_code == 2, result.output
    [line] = result.stderr.strip().splitlines()
    assert line.startswith("eectl: error: --out: ") and str(target) in line, line
    assert _tree(folder) == before
    assert not (folder / "cache").exists()
    return line


def _folder_with(path: Path, kind: str) -> Path:
    """Make ``path`` a thing that is not a regular file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if kind == "folder":
        path.mkdir()
    elif kind == "link elsewhere":
        (path.parent / "elsewhere.txt").write_bytes(b"kept")
        path.symlink_to(path.parent / "elsewhere.txt")
    elif kind == "broken link":
        path.symlink_to(path.parent / "nowhere")
    elif kind == "fifo":
        os.mkfifo(path)
    else:
        with socket.socket(socket.AF_UNIX) as s:
            s.bind(str(path))
    return path


# the examples, then others of the class: (arguments after the robot file, target)
TARGETS = [
    (["report"], "report.pdf", "folder"),
    (["steer"], "trajectory.csv", "folder"),
    (["robustness", "--perturb", "0.1", "--trials", "4"], "robustness.svg", "folder"),
    (["steer", "--replan"], "replan.svg", "folder"),
    (["steer"], "steer.json", "link elsewhere"),
    (["analyze"], "analysis.json", "broken link"),
    (["sweep", "--param", "l=1:2:3"], "sweep.pdf", "fifo"),
    (["robustness", "--perturb", "0.1", "--trials", "4"], "robustness.json", "socket"),
    (["report"], "map26_q2.svg", "folder"),  # a figure named by a choice of q_b
    (["report"], "figures.md", "link elsewhere"),
]


@pytest.mark.parametrize("command, name, kind", TARGETS)
def test_a_target_that_is_not_a_regular_file_is_refused_before_computing(no_computation, command, name, kind):
    target = _folder_with(no_computation / "out" / name, kind)
    line = refused([command[0], PPR, *command[1:], "--out", no_computation / "out"], target, no_computation)
    assert line.endswith("not a regular file")


@pytest.mark.parametrize(
    "command",
    [["analyze"], ["steer"], ["steer", "--replan"], ["report"], ["robustness", "--perturb", "0.1"]],
)
def test_an_out_that_cannot_be_created_is_refused_before_computing(no_computation, command):
    """/proc/x (the issue's example: /proc takes no new entry, even from root)."""
    line = refused([command[0], PPR, *command[1:], "--out", "/proc/x"], "/proc/x", no_computation)
    assert line == "eectl: error: --out: cannot create /proc/x: cannot write in /proc (No such file or directory)"


def test_an_out_through_a_file_or_a_broken_link_is_refused(no_computation):
    (no_computation / "afile").write_text("x")
    args = ["sweep", PPR, "--param", "l=1:2:3", "--out", no_computation / "afile" / "sub"]
    refused(args, "afile", no_computation)
    (no_computation / "gone").symlink_to(no_computation / "nowhere")
    line = refused(["analyze", PPR, "--out", no_computation / "gone" / "sub"], "gone", no_computation)
    assert line.endswith("is a broken symbolic link")


def test_an_out_name_too_long_for_the_file_system_is_refused(no_computation):
    """issue 33, item 10: an --out of 300 characters was an internal error (exit 1)."""
    refused(["analyze", PPR, "--out", "x" * 300], "x" * 300, no_computation)


def test_the_default_folder_is_checked_before_computing(no_computation):
    """No --out: reports/<name lowercased>/, the name read from the file before any computation."""
    target = _folder_with(no_computation / "reports" / "ppr" / "steer.json", "folder")
    refused(["steer", PPR], Path("reports") / "ppr" / "steer.json", no_computation)
    # a byte order mark: the name is read by loading the file, as the analysis would
    (no_computation / "bom.toml").write_bytes(b"\xef\xbb\xbf" + PPR.read_bytes())
    refused(["report", no_computation / "bom.toml"], Path("reports") / "ppr" / "steer.json", no_computation)
    assert target.is_dir()


def test_report_all_checks_every_robots_folder_first(no_computation):
    folder = no_computation / "robots"
    folder.mkdir()
    for name in ("ppr.toml", "prr.toml"):
        (folder / name).write_bytes((ROBOTS / name).read_bytes())
    target = _folder_with(no_computation / "out" / "prr" / "report.html", "folder")
    refused(["report", "--all", folder, "--out", no_computation / "out"], target, no_computation)
    assert not (no_computation / "out" / "ppr").exists()


def test_export_urdf_checks_its_file(no_computation):
    target = _folder_with(no_computation / "arm.urdf", "fifo")
    refused(["export-urdf", PPR, "--out", target], target, no_computation)
    target = _folder_with(no_computation / "urdf" / "ppr.urdf", "folder")  # --out a folder: <name>.urdf in it
    refused(["export-urdf", PPR, "--out", no_computation / "urdf"], target, no_computation)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a read-only folder")
def test_a_read_only_folder_is_refused(no_computation):
    folder = no_computation / "ro"
    folder.mkdir(mode=0o555)
    try:
        refused(["analyze", PPR, "--out", folder / "sub"], folder, no_computation)
    finally:
        folder.chmod(0o755)


def test_a_read_only_file_system_is_refused_without_a_trace(tmp_path, monkeypatch):
    """What creating a file says decides, not the permission bits (root writes a 0555 folder)."""
    import tempfile

    def read_only(*args, **kwargs):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS))

    monkeypatch.setattr(tempfile, "mkstemp", read_only)
    assert unwritable(tmp_path / "a" / "b", ("x.json",)) == (
        f"cannot create {tmp_path / 'a' / 'b'}: cannot write in {tmp_path} (Read-only file system)"
    )
    assert list(tmp_path.iterdir()) == []


def test_the_check_leaves_nothing_behind(tmp_path):
    before = _tree(tmp_path)
    assert unwritable(tmp_path / "new" / "deeper", ("analysis.json",)) is None
    assert unwritable(tmp_path, ("analysis.json",), ("map26_*.svg",)) is None
    assert _tree(tmp_path) == before


def test_the_python_api_checks_out_before_computing(no_computation):
    target = _folder_with(no_computation / "out" / "report.pdf", "folder")
    with pytest.raises(OptionError) as info:
        eectl.report(PPR, out=no_computation / "out")
    assert info.value.option == "out" and str(target) in str(info.value)
    assert str(info.value).startswith("out: ")  # the keyword's name, not the flag's
    assert not (no_computation / "cache").exists()


def test_a_command_writes_only_the_files_it_states(tmp_path):
    outputs = Outputs(("steer.json",), patterns=("map26_*.svg",))
    outputs.write(tmp_path, {"steer.json": "{}\n", "map26_q1.svg": b"<svg/>"})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["map26_q1.svg", "steer.json"]
    with pytest.raises(ValueError, match="trajectory.csv"):
        outputs.write(tmp_path, {"steer.json": "{}\n", "trajectory.csv": "t\n"})
    assert (tmp_path / "steer.json").read_text() == "{}\n" and not (tmp_path / "trajectory.csv").exists()
