"""Fuzzing the command line as a whole process (issue 9): robot files and option values.

Whatever a user types, `eectl` ends with status 0, 1 or 2; on 1 or 2 the last line of stderr is
its one error line and there is no traceback; a refusal (2) writes nothing; and every run ends
within a time bound and under a memory limit (the child runs with RLIMIT_AS set).  The files
are the PPR's robot file with one value replaced (by a number, a string of expression-like
characters with non-ASCII digits among them, a nested array, ...), or its text with characters
inserted.  Examples are derandomized, so that CI runs the same ones every time.  The whole-process
tests start an interpreter per example (a minute each): they are marked slow, for `pytest -m slow`.
"""

from __future__ import annotations

import json
import math
import os
import resource
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parent.parent
PPR_TEXT = (ROOT / "robots" / "ppr.toml").read_text()
PPR = tomllib.loads(PPR_TEXT)
MEMORY_LIMIT = 3 * 2**30  # bytes of address space for one run
WALL_LIMIT = 120  # seconds: the child's own --time-limit is far below this
FUZZ = settings(
    max_examples=20,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


def _limit_memory():
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))


def run_eectl(args, cwd):
    env = {**os.environ, "EECTL_CACHE_DIR": str(Path(cwd) / "cache")}
    return subprocess.run(
        [sys.executable, "-m", "eectl", *map(str, args)],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=WALL_LIMIT,
        preexec_fn=_limit_memory,
    )


def assert_clean_ending(result, out: Path):
    assert result.returncode in (0, 1, 2), (result.returncode, result.stderr[-2000:])
    assert "Traceback" not in result.stderr, result.stderr[-2000:]
    if result.returncode:
        lines = result.stderr.strip().splitlines()
        assert lines and lines[-1].startswith("eectl: error: "), result.stderr[-2000:]
        assert sum(x.startswith("eectl: error: ") for x in lines) == 1
        assert all(x.startswith("eectl: ") for x in lines)
    if result.returncode == 2:
        assert not out.exists() or not any(out.iterdir())


# ---------------------------------------------------------------------------- robot files


def toml_value(value) -> str:
    """A value as TOML text (inline tables and arrays, so one line)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") if math.isinf(value) else repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    return "{" + ", ".join(f"{json.dumps(k)} = {toml_value(v)}" for k, v in value.items()) + "}"


def toml_document(data: dict) -> str:
    return "".join(f"{json.dumps(k)} = {toml_value(v)}\n" for k, v in data.items())


def leaf_paths(value, path=()):
    yield path
    if isinstance(value, dict):
        for k, v in value.items():
            yield from leaf_paths(v, path + (k,))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from leaf_paths(v, path + (i,))


PATHS = [p for p in leaf_paths(PPR) if p]
EXPRESSION_CHARACTERS = "0123456789+-*/()., eEpisnqcoxtalmdg_²１٣\u00a0"
HOSTILE = [
    "exp(exp(exp(exp(exp(1)))))",
    "l²",
    "１",
    "2 + sin(10**299)",
    "1/(1-1)",
    "10**10**10",
    "(" * 60,
    "__import__('os').system('id')",
    "sqrt(-1)",
    "9" * 200,
    "1e99999",
    "sin(pi)**2 + cos(pi)**2 - 1",
]
scalars = st.one_of(
    st.integers(-(10**30), 10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    st.text(EXPRESSION_CHARACTERS, max_size=30),
    st.sampled_from(HOSTILE),
)
values = st.recursive(
    scalars,
    lambda inner: (
        st.lists(inner, max_size=4)
        | st.dictionaries(st.text("abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=8), inner, max_size=3)
    ),
    max_leaves=8,
)


def replaced(data, path, value):
    data = json.loads(json.dumps(data))
    target = data
    for step in path[:-1]:
        target = target[step]
    target[path[-1]] = value
    return data


@pytest.mark.slow
@FUZZ
@given(path=st.sampled_from(PATHS), value=values)
def test_a_robot_file_with_one_value_replaced(tmp_path_factory, path, value):
    folder = tmp_path_factory.mktemp("fuzz")
    (folder / "robot.toml").write_text(toml_document(replaced(PPR, path, value)))
    result = run_eectl(["analyze", "robot.toml", "--grid", "5", "--time-limit", "30", "--out", "out"], folder)
    assert_clean_ending(result, folder / "out")


@pytest.mark.slow
@FUZZ
@given(position=st.integers(0, len(PPR_TEXT)), inserted=st.text(min_size=1, max_size=12))
def test_a_robot_file_with_characters_inserted(tmp_path_factory, position, inserted):
    folder = tmp_path_factory.mktemp("fuzz")
    (folder / "robot.toml").write_text(PPR_TEXT[:position] + inserted + PPR_TEXT[position:])
    result = run_eectl(["analyze", "robot.toml", "--grid", "5", "--time-limit", "30", "--out", "out"], folder)
    assert_clean_ending(result, folder / "out")


# ---------------------------------------------------------------------------- option values

numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(["0", "-0", "1e-12", "1e300", "8e-6", "10000", "nan", "inf", "", ",", "1,,2", "0x10", "１"]),
)
vectors = st.lists(numbers, min_size=1, max_size=4).map(",".join)
OPTIONS = {
    "--dt": numbers,
    "--cycle-time": numbers,
    "--start": vectors,
    "--goal": vectors,
    "--start-velocity": vectors,
    "--max-accel": vectors,
    "--phase1-gain": vectors,
    "--passive": st.text(max_size=8),
    "--time-limit": numbers,
}


@pytest.mark.slow
@FUZZ
@given(
    options=st.dictionaries(st.sampled_from(sorted(OPTIONS)), st.just(None), min_size=1, max_size=3).flatmap(
        lambda chosen: st.fixed_dictionaries({k: OPTIONS[k] for k in chosen})
    )
)
def test_steer_with_random_option_values(tmp_path_factory, options):
    folder = tmp_path_factory.mktemp("fuzz")
    args = [x for name, value in options.items() for x in (f"{name}={value}",)]
    if "--time-limit" not in options:
        args.append("--time-limit=30")
    result = run_eectl(["steer", ROOT / "robots" / "ppr.toml", *args, "--out", "out"], folder)
    assert_clean_ending(result, folder / "out")


# ------------------------------------------------- how a plan is run, robustness and sweep (issue 33)

integers = st.one_of(
    st.integers(-(10**20), 10**20).map(str),
    st.sampled_from(["0", "1", "2", "-1", "1.5", "1e3", "9" * 5000, "２", "1_0", ""]),
)
PLANTS = [
    str(ROOT / "robots" / "plants" / "ppr_measured.toml"),
    str(ROOT / "robots" / "prr.toml"),
    str(ROOT / "robots" / "ppr_explicit.toml"),
    str(ROOT / "tests" / "data" / "bad" / "zero_mass.toml"),
    "missing.toml",
    "x" * 300,
    "",
]
PLAN_OPTIONS = {
    "--plant": st.sampled_from(PLANTS),
    "--noise": numbers,
    "--seed": integers,
    "--tolerance": numbers,
    "--max-cycles": integers,
    "--replan": st.none(),
    "--hold": st.none(),
}


def chosen(table, max_size=3):
    """A few options of ``table`` with values drawn from theirs (None: a flag)."""
    return st.dictionaries(st.sampled_from(sorted(table)), st.just(None), min_size=1, max_size=max_size).flatmap(
        lambda names: st.fixed_dictionaries({k: table[k] for k in names})
    )


def as_args(options) -> list[str]:
    return [name if value is None else f"{name}={value}" for name, value in options.items()]


def assert_nothing_written(result, folder: Path):
    """A refusal writes neither an output nor a cache entry."""
    if result.returncode == 2:
        assert not any(p.is_file() for p in (folder / "cache").rglob("*")), result.stderr[-500:]


@pytest.mark.slow
@FUZZ
@given(options=chosen(PLAN_OPTIONS))
def test_steer_with_random_values_of_how_the_plan_is_run(tmp_path_factory, options):
    folder = tmp_path_factory.mktemp("fuzz")
    result = run_eectl(
        ["steer", ROOT / "robots" / "ppr.toml", *as_args(options), "--time-limit=30", "--out=out"], folder
    )
    assert_clean_ending(result, folder / "out")
    assert_nothing_written(result, folder)


ROBUSTNESS_OPTIONS = {
    "--perturb": numbers,
    "--trials": st.sampled_from(["0", "1", "2", "-1", "1.5", "1e1", "9" * 5000, ""]),
    "--seed": integers,
    "--tolerance": numbers,
    "--max-cycles": integers,
    "--replan": st.none(),
    "--workers": st.sampled_from(["0", "1", "257", "-1", "nan"]),
    "--scheduler": st.sampled_from(["foo://x", "tcp://", "tcp://h:99999", "h:0", "a b", "", "inproc://"]),
}


@pytest.mark.slow
@FUZZ
@given(options=chosen(ROBUSTNESS_OPTIONS, max_size=2))
def test_robustness_with_random_option_values(tmp_path_factory, options):
    folder = tmp_path_factory.mktemp("fuzz")
    options = {"--perturb": "0.05", "--trials": "2", **options}  # a valid run stays short
    result = run_eectl(
        ["robustness", ROOT / "robots" / "ppr.toml", *as_args(options), "--time-limit=60", "--out=out"], folder
    )
    assert_clean_ending(result, folder / "out")
    assert_nothing_written(result, folder)


ranges = st.tuples(
    st.sampled_from(["I2", "I3", "q3.mass", "q9.mass", "q3.colour", "l", "", "2x"]),
    numbers,
    numbers,
    st.sampled_from(["0", "1", "2", "3", "10001", "9" * 5000, "-1", "1.5"]),
).map(lambda p: f"{p[0]}={p[1]}:{p[2]}:{p[3]}")


@pytest.mark.slow
@settings(FUZZ, max_examples=15)
@given(params=st.lists(ranges, min_size=1, max_size=2), workers=st.sampled_from([None, "0", "1", "300"]))
def test_sweep_with_random_ranges(tmp_path_factory, params, workers):
    folder = tmp_path_factory.mktemp("fuzz")
    args = [f"--param={p}" for p in params] + ([f"--workers={workers}"] if workers else ["--scheduler=inprocess"])
    result = run_eectl(["sweep", ROOT / "robots" / "prr.toml", *args, "--time-limit=60", "--out=out"], folder)
    assert_clean_ending(result, folder / "out")
    assert_nothing_written(result, folder)


# ---------------------------------------------------------------------------- the Python API

hostile = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-1000, 1000),  # a valid --grid of 10^5 points would be a long analysis
    st.just(10**5000),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=6),
    st.just("a\0b"),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=4),
    st.lists(st.lists(st.integers(), max_size=2), max_size=3),
    st.just(object()),
)
API_KEYWORDS = {
    "analyze": ["grid", "passive", "symbolic", "cache"],
    "steer": ["goal", "start", "start_velocity", "passive", "cycle_time", "max_accel", "phase1_gain", "dt"]
    + ["fastest", "plant", "noise", "seed", "hold", "replan", "tolerance", "max_cycles", "cache"],
    "report": ["out", "cache", "plant", "replan", "robustness", "trials", "sweep", "sweep_exact"],
}


@FUZZ
@given(
    call=st.sampled_from(sorted(API_KEYWORDS)).flatmap(
        lambda name: st.tuples(st.just(name), st.dictionaries(st.sampled_from(API_KEYWORDS[name]), hostile, max_size=2))
    )
)
def test_the_api_with_random_keyword_values(tmp_path_factory, call):
    """A call returns or raises eectl's own error (bad input: a ValueError), never another type,
    and leaves os.environ as it found it. A report's arguments are checked, its work is not run
    (`build_report` stands in; a whole report is the README session's, tests/test_api.py)."""
    import time
    from unittest import mock

    import eectl
    from eectl.errors import BadInputError, ComputationError, EectlError

    name, keywords = call
    folder = tmp_path_factory.mktemp("fuzz")
    keywords = {k: str(folder / "x") if k == "out" and isinstance(v, str) and v else v for k, v in keywords.items()}
    before, started = dict(os.environ), time.monotonic()
    try:
        with mock.patch("eectl.reporting.render.build_report", side_effect=ComputationError("checked, not run")):
            getattr(eectl, name)(ROOT / "robots" / "ppr.toml", **keywords)
    except EectlError as error:
        assert not isinstance(error, BadInputError) or isinstance(error, ValueError)
        assert "\n" not in str(error) and "{" not in str(error)
    assert dict(os.environ) == before
    assert time.monotonic() - started < WALL_LIMIT
