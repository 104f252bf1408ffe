"""The content-addressed cache and atomic output: misses, corruption, concurrency, kills.

A cache entry that cannot be read, is cut short or does not carry its own key is a miss and
is rebuilt; a cache that cannot be written only costs time; an output file is either absent,
the old one, or complete.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest
from click.testing import CliRunner

from eectl.cli import main
from eectl.store import cache as cache_module
from eectl.store.cache import Cache
from eectl.store.files import atomic_write_bytes, atomic_write_json
from eectl.store.schema import Json

ANY = Json()  # the schema of the plain values of these tests

ROOT = Path(__file__).resolve().parent.parent
PPR = ROOT / "robots" / "ppr.toml"
PRR = ROOT / "robots" / "prr.toml"

VALUE = {"robot": "X", "n": 3, "partitions": [{"passive": ["q1"], "fraction": 0.25, "ok": True, "none": None}]}
OPTIONS = {"grid": 101, "passive": None, "symbolic": False}


def entries(directory: Path) -> list[Path]:
    """The cache entry files under a cache directory (temporary files excluded)."""
    return sorted(p for p in Path(directory).rglob("*.json") if p.is_file())


def leftovers(directory: Path) -> list[Path]:
    return sorted(p for p in Path(directory).rglob("*.tmp"))


@pytest.fixture
def cache(tmp_path):
    return Cache(tmp_path / "cache")


@pytest.fixture
def key():
    return Cache.key("analysis", b"robot file bytes", OPTIONS)


# --- Cache: put / get ----------------------------------------------------------------------------


def test_round_trip(cache, key):
    assert cache.get(key, ANY) is None
    cache.put(key, VALUE)
    assert cache.get(key, ANY) == VALUE
    assert len(entries(cache.directory)) == 1
    assert leftovers(cache.directory) == []


def test_round_trip_through_a_second_instance(tmp_path, key):
    Cache(tmp_path / "cache").put(key, VALUE)
    assert Cache(tmp_path / "cache").get(key, ANY) == VALUE


def test_a_different_key_misses(cache, key):
    cache.put(key, VALUE)
    other = Cache.key("analysis", b"other robot file bytes", OPTIONS)
    assert cache.get(other, ANY) is None


def test_disabled_cache_always_misses(tmp_path, key):
    disabled = Cache(tmp_path / "cache", enabled=False)
    assert disabled.get(key, ANY) is None
    disabled.put(key, VALUE)  # still written, so that --no-cache refreshes the entry
    assert disabled.get(key, ANY) is None
    assert Cache(tmp_path / "cache").get(key, ANY) == VALUE
    # An entry already there does not make a disabled cache hit either.
    assert Cache(tmp_path / "cache", enabled=False).get(key, ANY) is None


def test_put_overwrites(cache, key):
    cache.put(key, VALUE)
    cache.put(key, {"other": 1})
    assert cache.get(key, ANY) == {"other": 1}
    assert len(entries(cache.directory)) == 1


def test_truncated_entry_is_a_miss_and_put_repairs_it(cache, key):
    cache.put(key, VALUE)
    [entry] = entries(cache.directory)
    data = entry.read_bytes()
    entry.write_bytes(data[: len(data) // 2])
    assert cache.get(key, ANY) is None
    cache.put(key, VALUE)
    assert cache.get(key, ANY) == VALUE


def test_empty_entry_is_a_miss(cache, key):
    cache.put(key, VALUE)
    [entry] = entries(cache.directory)
    entry.write_bytes(b"")
    assert cache.get(key, ANY) is None


def test_entry_with_another_key_is_a_miss(cache, key):
    other = Cache.key("analysis", b"other", OPTIONS)
    cache.put(other, VALUE)
    [other_entry] = entries(cache.directory)
    # The right file name, but it carries another key (e.g. a copied or misplaced file).
    cache.put(key, {"placeholder": 0})
    [entry] = [p for p in entries(cache.directory) if p != other_entry]
    entry.write_bytes(other_entry.read_bytes())
    assert cache.get(key, ANY) is None
    entry.write_text(json.dumps({"key": "0" * 64, "value": VALUE}))
    assert cache.get(key, ANY) is None


@pytest.mark.parametrize(
    "content",
    [
        b"\xff\xfe\x00\x81garbage\x00\xc3",
        bytes(range(256)),
        b"[1, 2, 3]",
        b'"just a string"',
        b"null",
        b'{"value": 1}',
    ],
    ids=["garbage", "all-bytes", "list", "string", "null", "no-key"],
)
def test_garbage_entry_is_a_miss(cache, key, content):
    cache.put(key, VALUE)
    [entry] = entries(cache.directory)
    entry.write_bytes(content)
    assert cache.get(key, ANY) is None


def test_entry_without_value_is_a_miss(cache, key):
    cache.put(key, VALUE)
    [entry] = entries(cache.directory)
    entry.write_text(json.dumps({"key": key}))
    assert cache.get(key, ANY) is None


def test_entry_that_is_a_directory_is_a_miss(cache, key):
    cache.put(key, VALUE)
    [entry] = entries(cache.directory)
    entry.unlink()
    entry.mkdir()
    assert cache.get(key, ANY) is None
    cache.put(key, VALUE)  # cannot replace a directory: silently nothing
    assert cache.get(key, ANY) is None


def test_unwritable_cache_directory(tmp_path, key):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    cache = Cache(blocker / "cache")
    cache.put(key, VALUE)  # no exception
    assert cache.get(key, ANY) is None
    assert blocker.read_text() == "not a folder"
    assert sorted(tmp_path.iterdir()) == [blocker]


# --- Cache.key -----------------------------------------------------------------------------------


def test_key_is_stable_for_equal_inputs():
    a = Cache.key("analysis", b"content", {"grid": 101, "passive": ["q2"], "symbolic": False})
    b = Cache.key("analysis", b"content", {"symbolic": False, "passive": ["q2"], "grid": 101})
    assert a == b
    kind, digest = a.split("-")
    assert kind == "analysis" and len(digest) == 64 and int(digest, 16) >= 0


@pytest.mark.parametrize(
    "kind, content, options",
    [
        ("steer", b"content", OPTIONS),
        ("analysis", b"content ", OPTIONS),
        ("analysis", b"Content", OPTIONS),
        ("analysis", b"", OPTIONS),
        ("analysis", b"content", {**OPTIONS, "grid": 102}),
        ("analysis", b"content", {**OPTIONS, "passive": ["q2"]}),
        ("analysis", b"content", {**OPTIONS, "passive": ["q1"]}),
        ("analysis", b"content", {**OPTIONS, "symbolic": True}),
        ("analysis", b"content", {"grid": 101}),
    ],
)
def test_key_changes_with_kind_content_and_options(kind, content, options):
    assert Cache.key(kind, content, options) != Cache.key("analysis", b"content", OPTIONS)


def test_key_depends_on_the_versions(monkeypatch):
    before = Cache.key("analysis", b"content", OPTIONS)
    monkeypatch.setattr(cache_module, "__version__", "0.0.0-test")
    assert Cache.key("analysis", b"content", OPTIONS) != before


def test_default_directory(tmp_path, monkeypatch):
    monkeypatch.setenv("EECTL_CACHE_DIR", str(tmp_path / "explicit"))
    assert Cache().directory.parent == tmp_path / "explicit"
    monkeypatch.delenv("EECTL_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert Cache().directory.parent == tmp_path / "xdg" / "eectl"


# --- through the command line --------------------------------------------------------------------


def invoke(args):
    return CliRunner().invoke(main, [str(a) for a in args])


def run(args, env, cwd):
    return subprocess.run(
        [sys.executable, "-m", "eectl", *map(str, args)],
        capture_output=True,
        text=True,
        env=env,
        cwd=cwd,
        timeout=300,
    )


def test_corrupt_entry_is_rebuilt(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cache_dir = Path(os.environ["EECTL_CACHE_DIR"])

    first = invoke(["analyze", PPR, "--out", tmp_path / "one"])
    assert first.exit_code == 0, first.output
    [entry] = entries(cache_dir)
    good = entry.read_bytes()
    entry.write_bytes(good[: len(good) // 2])

    second = invoke(["analyze", PPR, "--out", tmp_path / "two"])
    assert second.exit_code == 0, second.output
    assert "deriving" in second.stderr
    assert "read from the cache" not in second.stderr
    assert (tmp_path / "two" / "analysis.json").read_bytes() == (tmp_path / "one" / "analysis.json").read_bytes()
    # The entry is good again.
    assert entries(cache_dir) == [entry]
    assert json.loads(entry.read_bytes()) == json.loads(good)
    third = invoke(["analyze", PPR, "--out", tmp_path / "three"])
    assert "read from the cache" in third.stderr
    assert (tmp_path / "three" / "analysis.json").read_bytes() == (tmp_path / "one" / "analysis.json").read_bytes()


def test_determinism_across_processes(tmp_path):
    """Two interpreters with different hash seeds, one from scratch: the same bytes."""
    outputs = []
    for seed, extra in (("1", []), ("2", ["--no-cache"])):
        env = {**os.environ, "EECTL_CACHE_DIR": str(tmp_path / "cache"), "PYTHONHASHSEED": seed}
        out = tmp_path / f"out{seed}"
        result = run(["analyze", PPR, "--out", out, *extra], env, tmp_path)
        assert result.returncode == 0, result.stderr
        assert "deriving" in result.stderr
        outputs.append((out / "analysis.json").read_bytes())
    assert outputs[0] == outputs[1]


def test_concurrent_runs_share_the_cache(tmp_path):
    env = {**os.environ, "EECTL_CACHE_DIR": str(tmp_path / "cache")}
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "eectl", "analyze", str(PRR), "--out", str(tmp_path / f"out{i}")],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            env=env,
            cwd=tmp_path,
        )
        for i in (1, 2)
    ]
    results = [(p, *p.communicate(timeout=300)) for p in procs]
    for p, _, err in results:
        assert p.returncode == 0, err.decode()
    one = (tmp_path / "out1" / "analysis.json").read_bytes()
    two = (tmp_path / "out2" / "analysis.json").read_bytes()
    assert one == two
    assert json.loads(one)["robot"] == "PRR"
    found = entries(tmp_path / "cache")
    assert len(found) == 1
    entry = json.loads(found[0].read_bytes())
    assert entry["value"]["robot"] == "PRR"
    assert leftovers(tmp_path / "cache") == []


# --- atomic output -------------------------------------------------------------------------------


def _interrupt(*args, **kwargs):
    raise KeyboardInterrupt


def test_atomic_write_replaces(tmp_path):
    target = tmp_path / "sub" / "out.json"
    atomic_write_bytes(target, b"old")
    atomic_write_bytes(target, b"new")
    assert target.read_bytes() == b"new"
    assert sorted(p.name for p in target.parent.iterdir()) == ["out.json"]


def test_killed_before_rename_keeps_the_old_file(tmp_path, monkeypatch):
    target = tmp_path / "analysis.json"
    target.write_bytes(b'{"old": true}\n')
    monkeypatch.setattr(os, "replace", _interrupt)
    with pytest.raises(KeyboardInterrupt):
        atomic_write_json(target, {"new": True})
    assert target.read_bytes() == b'{"old": true}\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["analysis.json"]


def test_killed_before_rename_leaves_no_file(tmp_path, monkeypatch):
    target = tmp_path / "out" / "analysis.json"
    monkeypatch.setattr(os, "replace", _interrupt)
    with pytest.raises(KeyboardInterrupt):
        atomic_write_bytes(target, b"x" * 100_000)
    assert not target.exists()
    assert list(target.parent.iterdir()) == []


def test_failed_write_leaves_no_temporary_file(tmp_path, monkeypatch):
    target = tmp_path / "analysis.json"

    def disk_full(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", disk_full)
    with pytest.raises(OSError):
        atomic_write_bytes(target, b"data")
    assert list(tmp_path.iterdir()) == []


def test_atomic_write_gives_ordinary_permissions(tmp_path):
    old = os.umask(0o022)
    try:
        atomic_write_bytes(tmp_path / "analysis.json", b"{}")
        (tmp_path / "plain.json").write_bytes(b"{}")
    finally:
        os.umask(old)
    mode = (tmp_path / "analysis.json").stat().st_mode & 0o777
    assert mode == (tmp_path / "plain.json").stat().st_mode & 0o777 == 0o644


#: Run eectl in a process that kills itself (SIGKILL) just before its K-th call of
#: os.fsync or os.replace: the points where a write is staged or put in place.
KILLED_RUN = """
import os, signal, sys
calls, kill_at = [0], int(os.environ["KILL_AT"])
def killing(real):
    def call(*args, **kwargs):
        calls[0] += 1
        if calls[0] == kill_at:
            os.kill(os.getpid(), signal.SIGKILL)
        return real(*args, **kwargs)
    return call
os.fsync, os.replace = killing(os.fsync), killing(os.replace)
sys.argv[0] = "eectl"
from eectl.cli import run
run()
"""


@pytest.mark.slow
def test_a_run_killed_at_any_write_leaves_no_partial_files(tmp_path):
    """Killed at each point of its writes in turn (not at a time, which races a fast run),
    analyze leaves its output absent or complete and its cache readable, and a rerun on
    that cache writes the same output as a clean run."""
    script = tmp_path / "killed_run.py"
    script.write_text(KILLED_RUN)
    clean = tmp_path / "clean"
    assert invoke(["analyze", PRR, "--no-cache", "--out", clean]).exit_code == 0
    expected = (clean / "analysis.json").read_bytes()
    points = 0
    for kill_at in range(1, 20):
        cache_dir, out = tmp_path / f"cache{kill_at}", tmp_path / f"out{kill_at}"
        env = {**os.environ, "EECTL_CACHE_DIR": str(cache_dir), "KILL_AT": str(kill_at)}
        argv = [sys.executable, str(script), "analyze", str(PRR), "--out", str(out)]
        proc = subprocess.run(argv, capture_output=True, env=env, cwd=tmp_path, timeout=120)
        if proc.returncode == 0:
            break
        assert proc.returncode == -signal.SIGKILL, proc.stderr.decode()
        points += 1
        target = out / "analysis.json"
        assert not target.exists() or target.read_bytes() == expected
        for entry in entries(cache_dir) if cache_dir.exists() else []:
            json.loads(entry.read_bytes())
        env["KILL_AT"] = "0"
        rerun = subprocess.run(argv, capture_output=True, env=env, cwd=tmp_path, timeout=120)
        assert rerun.returncode == 0, rerun.stderr.decode()
        assert target.read_bytes() == expected
    # A cache entry and analysis.json, each staged (fsync) then put in place (replace).
    assert points == 4


# --- planted entries (issue 9): nothing read back runs, chooses a path or is used unchecked -------


def _planted(cache_dir, kind, robot, options, value):
    """Write ``value`` as the entry eectl would look up for ``kind`` of the robot file with ``options``."""
    key = Cache.key(kind, robot.read_bytes(), options)
    path = Path(cache_dir) / f"v{cache_module.LAYOUT}" / key[-64:][:2] / f"{key}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    if value is not None:
        path.write_text(json.dumps({"key": key, "value": value}))
    return path


def _fresh_analysis(tmp_path):
    result = invoke(["analyze", PPR, "--no-cache", "--out", tmp_path / "fresh"])
    assert result.exit_code == 0, result.output
    return json.loads((tmp_path / "fresh" / "analysis.json").read_text())


def _hostile(doc, change):
    doc = json.loads(json.dumps(doc))
    change(doc)
    return doc


HOSTILE = {
    "robot escapes the output folder": lambda d: d.update(robot="../../escape"),
    "robot is a table": lambda d: d.update(robot={"__class__": "x"}),
    "partitions of the wrong type": lambda d: d.update(partitions="x"),
    "a partition naming no coordinate": lambda d: d["partitions"][0].update(passive=["os.system"]),
    "a form outside the three": lambda d: d["partitions"][0].update(form="__import__('os')"),
    "a fraction that is not finite": lambda d: d["partitions"][0]["stlc"].update(fraction_holds=1e999),
    "an extra key": lambda d: d.update(payload="<script>alert(1)</script>"),
}


@pytest.mark.parametrize("change", list(HOSTILE.values()), ids=list(HOSTILE))
def test_a_planted_analysis_that_fails_its_schema_is_a_miss(tmp_path, monkeypatch, change):
    monkeypatch.chdir(tmp_path)
    cache_dir = Path(os.environ["EECTL_CACHE_DIR"])
    fresh = _fresh_analysis(tmp_path)
    entry = _planted(cache_dir, "analysis", PPR, OPTIONS, _hostile(fresh, change))
    result = invoke(["analyze", PPR])
    assert result.exit_code == 0, result.output
    assert "read from the cache" not in result.stderr and "deriving" in result.stderr
    assert json.loads((tmp_path / "reports" / "ppr" / "analysis.json").read_text()) == fresh
    assert sorted(p.relative_to(tmp_path).parts[0] for p in tmp_path.rglob("*") if p.is_file()) == [
        "cache",
        "fresh",
        "reports",
    ]
    assert json.loads(entry.read_text())["value"] == fresh  # the entry is good again


def test_a_cached_equation_is_never_evaluated(tmp_path, monkeypatch):
    """The report reads the singular-set equation back from analysis.json: by the robot-file grammar,
    which has no way to run code (it once went to sympy.sympify)."""
    from eectl.errors import ExpressionError
    from eectl.reporting.reproduction import _equation

    monkeypatch.chdir(tmp_path)
    planted = SimpleNamespace(singular_set="__import__('os').system('touch pwned') = 0")
    with pytest.raises(ExpressionError):
        _equation(planted)
    assert not (tmp_path / "pwned").exists()
    assert (
        str(_equation(SimpleNamespace(singular_set="4*sin(q3) + sin(2*q2 + q3) = 0"))) == "4*sin(q3) + sin(2*q2 + q3)"
    )


@pytest.mark.parametrize("kind", ["fifo", "device", "link"])
def test_an_entry_that_is_not_a_regular_file_is_a_miss_not_a_hang(tmp_path, kind):
    cache_dir = tmp_path / "cache"
    path = _planted(cache_dir, "analysis", PPR, OPTIONS, None)
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "device":
        path.symlink_to("/dev/zero")
    else:
        real = tmp_path / "elsewhere.json"
        real.write_text(json.dumps({"key": path.stem, "value": {}}))
        path.symlink_to(real)
    env = {**os.environ, "EECTL_CACHE_DIR": str(cache_dir)}
    result = run(["analyze", PPR, "--passive", "q2", "--out", tmp_path / "out"], env, tmp_path)
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "out" / "analysis.json").exists()


def test_a_planted_plan_with_a_bad_trajectory_is_a_miss(tmp_path, monkeypatch):
    from eectl.pipeline import cached_steer

    first = cached_steer(PPR)
    doc, csv = first.to_document(), first.trajectory_csv
    good = json.loads(json.dumps({"steer": doc, "trajectory_csv": csv, "timing": dict(first.timing)}))
    _planted(os.environ["EECTL_CACHE_DIR"], "steer", PPR, {}, good)
    progress = []
    cached_steer(PPR, progress=progress.append)
    assert "plan read from the cache" in progress  # the planted entry is the one eectl looks up
    planted = {**good, "trajectory_csv": csv.replace("\n0,", "\n__import__('os'),", 1)}
    assert planted["trajectory_csv"] != csv
    _planted(os.environ["EECTL_CACHE_DIR"], "steer", PPR, {}, planted)
    progress = []
    again_csv = cached_steer(PPR, progress=progress.append).trajectory_csv
    assert "plan read from the cache" not in progress
    assert again_csv == csv


def test_the_code_digest_follows_the_derivation_not_the_presentation(tmp_path):
    """Editing a module that only presents results keeps the cache; editing a derivation does not."""
    import shutil

    from eectl.store import cache

    package = tmp_path / "eectl"
    shutil.copytree(Path(cache.__file__).parent.parent, package, ignore=shutil.ignore_patterns("__pycache__"))
    before = cache._code_digest(package)
    assert before == cache.CODE_DIGEST
    for name in sorted(cache.PRESENTATION):  # each one a module of the package, by its path in it
        (package / name).write_text((package / name).read_text() + "\n# edited\n")
    assert cache._code_digest(package) == before
    (package / "steering" / "terminal.py").write_text("# a module of the same name elsewhere counts\n")
    changed = cache._code_digest(package)
    assert changed != before
    for name in ("reporting/maps.py", "model/dynamics.py"):  # the report's cached figure data; a derivation
        (package / name).write_text((package / name).read_text() + "\n# edited\n")
        assert cache._code_digest(package) != changed
        changed = cache._code_digest(package)


# --- planted studies (issue 33): an entry that fails its schema, or is of another robot or other
# options, is a miss, and the command prints and writes what --no-cache does ----------------------

ROBUSTNESS_ARGS = ["robustness", PPR, "--perturb", "0.05", "--trials", "3", "--replan", "--scheduler", "inprocess"]
SWEEP_ARGS = ["sweep", PRR, "--param", "I2=0.25:1:2", "--param", "I3=0.25:0.25:1", "--scheduler", "inprocess"]
OTHER_HASH = "0" * 64  # the sha256 of no robot file of these tests


@pytest.fixture(scope="module")
def fresh_studies(tmp_path_factory):
    """robustness.json and sweep.json of ROBUSTNESS_ARGS and SWEEP_ARGS, computed (no cache)."""
    from eectl.studies.robustness import robustness
    from eectl.studies.sweep import sweep

    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("EECTL_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))
        return {
            "robustness": robustness(PPR, perturb=0.05, trials=3, replan=True, scheduler="inprocess"),
            "sweep": sweep(PRR, [("I2", 0.25, 1.0, 2), ("I3", 0.25, 0.25, 1)], scheduler="inprocess"),
        }


def _set(path, value):
    """A change setting the item at ``path`` (keys and indices) of a document to ``value``."""

    def change(doc):
        for step in path[:-1]:
            doc = doc[step]
        doc[path[-1]] = value

    return change


PLANTED_STUDIES = {
    "robustness": {
        "trials a string": _set(["trials"], "3"),
        "no open-loop summary": lambda d: d.pop("open_loop"),
        "a NaN median": _set(["open_loop", "median"], float("nan")),
        "an infinite factor": _set(["results", 0, "factors", 0], float("inf")),
        "a count of 400 digits": _set(["trials"], 10**400),
        "a name of a million characters": _set(["robot"], "P" * 10**6),
        "a name that sets the window title": _set(["robot"], "PPR\x1b]0;pwned\x07"),
        "an error line in a factor's name": _set(["factors", 0], "mass of q1\neectl: error: planted"),
        "another robot's content hash": _set(["content_hash"], OTHER_HASH),
        "another perturbation": _set(["perturb"], 0.04),  # a valid document, of other options
        "a trial missing": lambda d: d["results"].pop(),
        "factors of another length": lambda d: d["results"][0]["factors"].pop(),
        "results a table": lambda d: d.update(results={"0": d["results"][0]}),
        "a negative worst error": _set(["open_loop", "worst"], -1.0),
        "no re-planned runs": lambda d: [
            d.pop("replanned"),
            d.pop("max_cycles"),
            *(r.pop("replanned") for r in d["results"]),
        ],
        "an extra key": _set(["payload"], "<script>alert(1)</script>"),
    },
    "sweep": {
        "points a string": _set(["points"], "[]"),
        "no parameters": lambda d: d.pop("parameters"),
        "a NaN fraction": _set(["points", 0, "partitions", 0, "condition26"], float("nan")),
        "a value of 1e999": _set(["parameters", 0, "values", 0], float("inf")),
        "a parameter name that clears the screen": _set(["parameters", 0, "name"], "I2\x1b[2J"),
        "a coordinate with a newline": _set(["points", 0, "partitions", 0, "passive", 0], "q1\neectl: error: x"),
        "another robot's content hash": _set(["content_hash"], OTHER_HASH),
        "other values": lambda d: [
            d["parameters"][0]["values"].__setitem__(0, 0.5),
            d["points"][0]["values"].__setitem__(0, 0.5),
        ],
        "a grid of another shape": lambda d: d["points"].extend(d["points"]),
        "points swapped": lambda d: d["points"].reverse(),
        "a partition missing at a point": lambda d: d["points"][1]["partitions"].pop(),
        "exact findings of a numeric sweep": _set(["exact"], True),
        "a form outside the three": _set(["points", 0, "partitions", 0, "form"], "__import__('os')"),
        "not a table": lambda d: d.clear(),
    },
}


def _study_run(monkeypatch, tmp_path, kind, doc, args, name):
    """The command of ``kind`` with its computation replaced by one returning ``doc``: the
    exit, stdout and written document, and whether it computed (a cache miss)."""
    import eectl.studies.robustness
    import eectl.studies.sweep

    computed = []

    def compute(*a, **k):
        computed.append(True)
        return json.loads(json.dumps(doc))

    monkeypatch.setattr(eectl.studies.robustness if kind == "robustness" else eectl.studies.sweep, kind, compute)
    out = tmp_path / name
    result = invoke([*args, "--out", out])
    assert result.exit_code == 0 and "internal error" not in result.output, result.output
    return result.stdout, json.loads((out / f"{kind}.json").read_text()), bool(computed)


def _entry_of(kind):
    [entry] = Path(os.environ["EECTL_CACHE_DIR"]).rglob(f"{kind}-*.json")
    return entry


@pytest.mark.parametrize(
    "kind, change",
    [(kind, change) for kind, changes in PLANTED_STUDIES.items() for change in changes.values()],
    ids=[f"{kind}: {name}" for kind, changes in PLANTED_STUDIES.items() for name in changes],
)
def test_a_planted_study_is_a_miss_and_the_results_are_those_of_no_cache(
    tmp_path, monkeypatch, fresh_studies, kind, change
):
    monkeypatch.chdir(tmp_path)
    doc, args = fresh_studies[kind], ROBUSTNESS_ARGS if kind == "robustness" else SWEEP_ARGS
    expected = _study_run(monkeypatch, tmp_path, kind, doc, [*args, "--no-cache"], "no-cache")
    entry = _entry_of(kind)  # written by --no-cache: the key the command looks up
    assert _study_run(monkeypatch, tmp_path, kind, doc, args, "hit") == (*expected[:2], False)
    planted = json.loads(json.dumps(doc))
    change(planted)
    assert planted != doc
    entry.write_text(json.dumps({"key": entry.stem, "value": planted}))
    assert _study_run(monkeypatch, tmp_path, kind, doc, args, "planted") == expected  # computed again
    assert json.loads(entry.read_text())["value"] == doc  # and the entry is good again


@pytest.mark.parametrize("kind", ["robustness", "sweep"])
def test_a_study_of_another_robot_is_a_miss_end_to_end(tmp_path, monkeypatch, fresh_studies, kind):
    """Unstubbed: the PRR's own study planted at the PPR's key (a valid document, another robot)."""
    monkeypatch.chdir(tmp_path)
    args = ROBUSTNESS_ARGS if kind == "robustness" else SWEEP_ARGS
    reference = invoke([*args, "--no-cache", "--out", tmp_path / "no-cache"])
    assert reference.exit_code == 0, reference.output
    entry = _entry_of(kind)
    other = {**fresh_studies[kind], "robot": "OTHER", "content_hash": OTHER_HASH}
    entry.write_text(json.dumps({"key": entry.stem, "value": other}))
    result = invoke([*args, "--out", tmp_path / "planted"])
    assert result.exit_code == 0, result.output
    assert f"the {kind} study read from the cache" not in result.stderr and result.stdout == reference.stdout
    for name in (f"{kind}.json",):
        assert (tmp_path / "planted" / name).read_bytes() == (tmp_path / "no-cache" / name).read_bytes()


# --- cache abuse (issue 33): links inside the cache, entries too large for their kind -------------


@pytest.mark.parametrize("linked", ["version folder", "shard folder"])
def test_a_link_inside_the_cache_is_neither_read_nor_written_through(tmp_path, key, linked):
    """A folder of the cache that is a link (to a folder an attacker reads, or fills with entries
    of their own) makes the cache miss and write nothing, there or anywhere."""
    cache = Cache(tmp_path / "cache")
    elsewhere = tmp_path / "elsewhere"
    real = elsewhere / key[-64:][:2] if linked == "version folder" else elsewhere
    real.mkdir(parents=True)
    (real / f"{key}.json").write_text(json.dumps({"key": key, "value": VALUE}))  # a valid entry, there
    link = cache.directory if linked == "version folder" else cache.directory / key[-64:][:2]
    link.parent.mkdir(parents=True)
    link.symlink_to(elsewhere if linked == "version folder" else real)
    before = sorted(p.name for p in elsewhere.rglob("*"))
    assert cache.get(key, ANY) is None
    cache.put(key, {**VALUE, "n": 4})
    assert sorted(p.name for p in elsewhere.rglob("*")) == before
    assert json.loads((real / f"{key}.json").read_text())["value"] == VALUE
    assert link.is_symlink()


def test_an_entry_larger_than_its_kind_allows_is_not_read(tmp_path, key):
    """A planted 200 MB entry (sparse: it costs no disk) is refused by its size, unread; it was read
    into memory whole (about 1.2 GB of Python objects for a 200 MB document)."""
    import tracemalloc

    cache = Cache(tmp_path / "cache")
    cache.put(key, VALUE)
    [path] = entries(cache.directory)
    assert cache.get(key, ANY) == VALUE
    with open(path, "r+b") as f:
        f.truncate(200_000_000)
    assert path.stat().st_size > cache_module.MAX_ENTRY_BYTES["analysis"]
    tracemalloc.start()
    try:
        assert cache.get(key, ANY) is None
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 1_000_000


def test_every_cap_is_far_below_256_mb_and_a_value_over_its_cap_is_not_written(tmp_path):
    assert max(cache_module.MAX_ENTRY_BYTES.values()) <= 128_000_000  # half of what was read before
    cache = Cache(tmp_path / "cache")
    key = Cache.key("reproduction", b"robot", {})
    cache.put(key, {"text": "x" * cache_module.MAX_ENTRY_BYTES["reproduction"]})
    assert entries(tmp_path / "cache") == []
    cache.put(key, {"text": "x"})
    assert cache.get(key, ANY) == {"text": "x"}


def test_a_key_names_its_kind_and_only_known_kinds_have_keys():
    assert Cache.key("sweep", b"x", {}).startswith("sweep-")
    assert Cache.key("report-figures", b"x", {}).startswith("report-figures-")
    with pytest.raises(ValueError):
        Cache.key("anything", b"x", {})
