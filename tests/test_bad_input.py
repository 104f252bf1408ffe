"""The bad-input corpus: every file in tests/data/bad is refused cleanly.

Each file is wrong in exactly one way; ``expected.toml`` names the key its
message must contain and a word of the problem.  Adding a case is adding a
file and a line there.
"""

import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from click.testing import CliRunner

from eectl.cli import main
from eectl.errors import RobotFileError
from eectl.model.robot import load_robot

CORPUS = Path(__file__).parent / "data" / "bad"
EXPECTED = tomllib.loads((CORPUS / "expected.toml").read_text())
CASES = sorted(EXPECTED)
#: What must never reach a terminal from a file (C0, DEL, C1, bidirectional overrides).
CONTROL = re.compile("[\x00-\x1f\x7f-\x9f\u061c\u200e\u200f\u202a-\u202e\u2066-\u2069]")


def test_every_file_has_an_expectation():
    files = {p.name for p in CORPUS.iterdir()} - {"expected.toml"}
    assert files == set(EXPECTED)
    assert len(files) >= 32


@pytest.mark.parametrize("name", CASES)
def test_load_robot_refuses(name):
    expected = EXPECTED[name]
    with pytest.raises(RobotFileError) as info:
        load_robot(CORPUS / name)
    message = str(info.value)
    assert info.value.key == expected["key"]
    assert name in message
    assert expected["key"] in message
    assert expected["word"] in message
    assert len(message.splitlines()) <= 3


def _refused(name, tmp_path, code, stderr):
    """Exit status 2, one short message naming the file and the key, no traceback, nothing written."""
    assert code == 2, stderr
    assert "Traceback" not in stderr
    assert not CONTROL.search(stderr.replace("\n", "")), "a control character reached the terminal"
    assert 1 <= len(stderr.strip().splitlines()) <= 3
    assert name in stderr and EXPECTED[name]["key"] in stderr
    assert not any(path.is_file() for path in tmp_path.rglob("*"))


@pytest.mark.parametrize("name", CASES)
def test_cli_refuses(name, tmp_path, monkeypatch):
    """``eectl analyze`` on every file of the corpus, in-process (click's runner)."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("EECTL_CACHE_DIR", str(tmp_path / "cache"))
    result = CliRunner().invoke(main, ["analyze", str(CORPUS / name), "--out", str(tmp_path / "out")])
    _refused(name, tmp_path, result.exit_code, result.stderr)


#: A few files of the corpus also run as a real process: what the runner cannot show (the
#: interpreter's own output on stderr, an exit status set by the process) is seen there.
SUBPROCESS_CASES = [
    "binary_garbage.toml",
    "bad_folder_name.toml",
    "hidden_division_by_zero.toml",
    "unknown_function.toml",
]


@pytest.mark.parametrize("name", SUBPROCESS_CASES)
def test_cli_refuses_subprocess(name, tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "eectl", "analyze", str(CORPUS / name), "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        env={**os.environ, "EECTL_CACHE_DIR": str(tmp_path / "cache")},
        cwd=tmp_path,
        timeout=120,
    )
    _refused(name, tmp_path, result.returncode, result.stderr)
