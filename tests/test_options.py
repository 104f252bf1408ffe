"""Option values, on the command line and in Python (`eectl.options`), refused before any work.

The command-line cases are data (tests/data/bad_options.toml): exit 2, one line naming the
option, no traceback, nothing written (neither an output nor a cache entry).  The Python cases
check that every keyword of the API is refused with eectl's own error types, before anything
is computed, and that a call leaves ``os.environ`` as it found it.
"""

from __future__ import annotations

import math
import os
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import eectl
from eectl import options
from eectl.cli import main
from eectl.errors import BadInputError, OptionError, RobotFileError

ROOT = Path(__file__).resolve().parent.parent
ROBOTS = ROOT / "robots"
PPR = ROBOTS / "ppr.toml"
CASES = tomllib.loads((ROOT / "tests" / "data" / "bad_options.toml").read_text(encoding="utf-8"))["case"]
#: Seconds a refusal may take in-process: it reads at most two robot files (a derivation, which
#: the old code ran first, takes longer on a busy machine, but the cache is what tells).
REFUSAL_SECONDS = 20


def written(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*") if p.is_file())


def _argv(case, out: Path) -> list[str]:
    fields = {
        "robots": str(ROBOTS),
        "bad": str(ROOT / "tests" / "data" / "bad"),
        "data": str(ROOT / "tests" / "data" / "robots"),
        "out": str(out),
        "long": "x" * 300,
        "digits": "9" * 5000,
    }
    argv = [a.format(**fields) for a in case["argv"]]
    return argv if "--out" in argv or argv[0] == "export-urdf" else [*argv, "--out", str(out)]


def test_the_corpus_covers_every_command():
    assert {case["argv"][0] for case in CASES} == {"analyze", "steer", "report", "robustness", "sweep", "export-urdf"}
    assert len(CASES) >= 50


@pytest.mark.parametrize("case", CASES, ids=lambda case: " ".join(case["argv"])[:70])
def test_a_bad_option_is_refused_before_anything_is_computed(case, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "out"
    started = time.monotonic()
    result = CliRunner().invoke(main, _argv(case, out))
    assert time.monotonic() - started < REFUSAL_SECONDS
    assert result.exit_code == 2, (result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("eectl: error: "), result.stderr
    assert case["option"] in lines[0] and case["word"] in lines[0], lines[0]
    assert "Traceback" not in result.stderr and len(lines[0]) < 1000  # a value of 5,000 digits is cut
    if "absent" in case:
        assert case["absent"] not in lines[0]
    assert written(tmp_path) == []  # neither the output nor the cache (conftest: tmp_path/cache)


# ---------------------------------------------------------------------------- one check per kind


def test_numbers_are_read_as_the_command_line_types_them():
    assert options.real("noise", "1e-3", 0, 1) == 1e-3
    assert options.real("noise", np.float64(0.5), 0, 1) == 0.5
    for text in ("1_0", "１", "0x10", "", "1e", True, None, [1.0], "nan", "inf"):
        with pytest.raises(OptionError, match=r"^noise: "):
            options.real("noise", text, 0, 100)
    assert options.integer("seed", "007", 0, 10) == 7 and options.integer("seed", np.int64(3), 0, 10) == 3
    for value in (2.0, "2.0", True, "9" * 5000, 10**5000, -1):
        with pytest.raises(OptionError, match=r"^seed: (must be|expected) an integer"):
            options.integer("seed", value, 0, 10)


def test_a_refused_value_is_shown_short():
    with pytest.raises(OptionError) as caught:
        options.bounded("trials", "9" * 5000)
    assert len(str(caught.value)) < 120 and "(5000 characters)" in str(caught.value)


@pytest.mark.parametrize(
    "address",
    ["tcp://10.0.0.5:8786", "10.0.0.5:8786", "tls://scheduler.example.org:8786", "tcp://[::1]:8786", "localhost"]
    + ["inproc://10.0.0.5/1234/1", "inprocess", "ucx://host:13337", "ws://host:8786"],
)
def test_addresses_that_dask_takes_are_accepted(address):
    assert options.address("scheduler", address) == address


@pytest.mark.parametrize(
    "address", ["http://host:8786", "tcp://host:0", "tcp://host:65536", "tcp://", "host:port", "-host:1", "", 8786]
)
def test_addresses_that_are_not_dask_s_are_refused(address):
    with pytest.raises(OptionError, match=r"^scheduler: "):
        options.address("scheduler", address)


@pytest.mark.parametrize("name", ["", " ", "a\0b", "x" * 256, "a/" + "x" * 256 + "/b", "x/" * 2100, 5, b"a"])
def test_names_the_system_cannot_take_are_refused(name):
    with pytest.raises(OptionError, match=r"^out: "):
        options.path("out", name)


def test_names_the_system_takes_are_accepted(tmp_path):
    assert options.path("out", tmp_path / ("x" * 255)) == tmp_path / ("x" * 255)


# ---------------------------------------------------------------------------- the Python API

NAN = math.nan
BAD_CALLS = {
    "analyze(5)": lambda: eectl.analyze(5),
    "analyze(NUL)": lambda: eectl.analyze("robots\0ppr.toml"),
    "analyze(passive=5)": lambda: eectl.analyze(PPR, passive=5),
    "analyze(grid=2.5)": lambda: eectl.analyze(PPR, grid=2.5),
    "analyze(grid=10**5000)": lambda: eectl.analyze(PPR, grid=10**5000),
    "analyze(symbolic='yes')": lambda: eectl.analyze(PPR, symbolic="yes"),
    "analyze(cache=None)": lambda: eectl.analyze(PPR, cache=None),
    "load_robot(None)": lambda: eectl.load_robot(None),
    "steer(goal=[[0]])": lambda: eectl.steer(PPR, goal=[[0], [0], [0]]),
    "steer(goal=5)": lambda: eectl.steer(PPR, goal=5),
    "steer(goal=[])": lambda: eectl.steer(PPR, goal=[]),
    "steer(dt=nan)": lambda: eectl.steer(PPR, dt=NAN),
    "steer(cycle_time=1e300)": lambda: eectl.steer(PPR, cycle_time=1e300),
    "steer(passive=[1])": lambda: eectl.steer(PPR, passive=[1]),
    "steer(hold='no')": lambda: eectl.steer(PPR, hold="no"),
    "steer(noise=nan)": lambda: eectl.steer(PPR, noise=NAN),
    "steer(seed=3)": lambda: eectl.steer(PPR, seed=3),
    "steer(seed=-1)": lambda: eectl.steer(PPR, noise=1e-3, seed=-1),
    "steer(tolerance=1e-3)": lambda: eectl.steer(PPR, tolerance=1e-3),
    "steer(max_cycles=0)": lambda: eectl.steer(PPR, replan=True, max_cycles=0),
    "steer(plant=5)": lambda: eectl.steer(PPR, plant=5),
    "steer(plant=prr)": lambda: eectl.steer(PPR, plant=ROBOTS / "prr.toml"),
    "steer(plant=zero mass)": lambda: eectl.steer(PPR, plant=ROOT / "tests/data/bad/zero_mass.toml"),
    "report(sweep=[5])": lambda: eectl.report(PPR, sweep=[5]),
    "report(sweep=5)": lambda: eectl.report(PPR, sweep=5),
    "report(sweep=[('l', 1)])": lambda: eectl.report(PPR, sweep=[("l", 1)]),
    "report(sweep=[('l', nan, 2, 3)])": lambda: eectl.report(PPR, sweep=[("l", NAN, 2, 3)]),
    "report(sweep=[('l', 1, 2, 2.5)])": lambda: eectl.report(PPR, sweep=[("l", 1, 2, 2.5)]),
    "report(plant=5)": lambda: eectl.report(PPR, plant=5),
    "report(plant=prr)": lambda: eectl.report(PPR, plant=ROBOTS / "prr.toml"),
    "report(robustness=nan)": lambda: eectl.report(PPR, robustness=NAN),
    "report(trials=2.5)": lambda: eectl.report(PPR, robustness=0.1, trials=2.5),
    "report(out=a file)": lambda: eectl.report(PPR, out=PPR),
    "report(out=300 characters)": lambda: eectl.report(PPR, out="x" * 300),
    "report(replan=1)": lambda: eectl.report(PPR, plant=ROBOTS / "plants/ppr_measured.toml", replan=1),
}


@pytest.mark.parametrize("call", BAD_CALLS.values(), ids=BAD_CALLS)
def test_a_bad_argument_raises_eectl_s_error_before_anything_is_computed(call, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    before = dict(os.environ)
    started = time.monotonic()
    with pytest.raises(BadInputError) as caught:  # OptionError and RobotFileError are ValueErrors too
        call()
    assert isinstance(caught.value, ValueError) and time.monotonic() - started < REFUSAL_SECONDS
    assert isinstance(caught.value, OptionError | RobotFileError)
    assert "{" not in str(caught.value)  # every option named (errors.OPTIONS), as Python spells it
    assert written(tmp_path) == [] and dict(os.environ) == before
