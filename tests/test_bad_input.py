"""The bad-input corpus: every file in tests/data/bad is refused cleanly.

Each file is wrong in exactly one way; ``expected.toml`` names the key its
message must contain and a word of the problem.  Adding a case is adding a
file and a line there.
"""

import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from eectl.errors import RobotFileError
from eectl.robot import load_robot

CORPUS = Path(__file__).parent / "data" / "bad"
EXPECTED = tomllib.loads((CORPUS / "expected.toml").read_text())
CASES = sorted(EXPECTED)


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


@pytest.mark.parametrize("name", CASES)
def test_cli_refuses_subprocess(name, tmp_path):
    """``eectl analyze`` exits with status 2, one short message, nothing written."""
    out = tmp_path / "out"
    cache = tmp_path / "cache"
    result = subprocess.run(
        [sys.executable, "-m", "eectl", "analyze", str(CORPUS / name), "--out", str(out)],
        capture_output=True,
        text=True,
        env={**os.environ, "EECTL_CACHE_DIR": str(cache)},
        cwd=tmp_path,
        timeout=120,
    )
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert 1 <= len(lines) <= 3
    assert name in result.stderr
    assert EXPECTED[name]["key"] in result.stderr
    assert not out.exists()
    assert not any(path.is_file() for path in tmp_path.rglob("*"))
