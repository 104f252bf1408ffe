"""The schemas of cached documents: every document eectl writes validates, and every change of a
value's type, every name that is not a name and every non-finite number is refused."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest

from eectl import schema
from eectl.pipeline import cached_analysis, cached_steer

ROOT = Path(__file__).resolve().parent.parent
ROBOTS = ROOT / "robots"
TEST_ROBOTS = ROOT / "tests" / "data" / "robots"


@pytest.fixture(scope="module")
def ppr_analysis():
    return cached_analysis(ROBOTS / "ppr.toml", grid=11, passive=None, symbolic=False, use_cache=False).to_document()


@pytest.fixture(scope="module")
def ppr_steer():
    result = cached_steer(ROBOTS / "ppr.toml", use_cache=False)
    return {"steer": result.to_document(), "trajectory_csv": result.trajectory_csv, "timing": dict(result.timing)}


# Every kind of robot the project ships or tests: chains, explicit, n - m = 2, gravity.
@pytest.mark.parametrize(
    "path",
    [ROBOTS / "prr.toml", ROBOTS / "ppr_explicit.toml", TEST_ROBOTS / "pprr.toml", TEST_ROBOTS / "rrr_vertical.toml"],
    ids=lambda p: p.name,
)
def test_fresh_analyses_validate(path):
    doc = cached_analysis(path, grid=11, passive=None, symbolic=False, use_cache=False).to_document()
    schema.validate(doc, schema.AnalysisDocument())


def test_fresh_ppr_documents_validate(ppr_analysis, ppr_steer):
    schema.validate(ppr_analysis, schema.AnalysisDocument())
    schema.validate(ppr_steer, schema.SteerEntry())


def _leaves(value, path=()):
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _leaves(v, path + (k,))
    elif isinstance(value, list) and value:
        for i, v in enumerate(value):
            yield from _leaves(v, path + (i,))
    else:
        yield path, value


def _replaced(doc, path, new):
    doc = copy.deepcopy(doc)
    target = doc
    for step in path[:-1]:
        target = target[step]
    target[path[-1]] = new
    return doc


def _other_type(value):
    """A value of another JSON type than ``value`` (a table for a string, a string for a number, ...)."""
    if isinstance(value, str):
        return {"__class__": value}
    if value is None:
        return 7
    if isinstance(value, bool):
        return "True"
    if isinstance(value, (int, float)):
        return str(value)
    return 0


def test_every_leaf_of_another_type_is_refused(ppr_analysis, ppr_steer):
    """Each of the ~500 leaves of the PPR's analysis.json and steer.json, given a value of another
    type, makes the document invalid: nothing read back is of a type the code does not expect."""
    for doc, kind in ((ppr_analysis, schema.AnalysisDocument()), (ppr_steer, schema.SteerEntry())):
        leaves = list(_leaves(doc))
        assert len(leaves) > 100
        for path, value in leaves:
            assert not schema.is_valid(_replaced(doc, path, _other_type(value)), kind), path


@pytest.mark.parametrize(
    "path, value",
    [
        (("robot",), "../../escape"),
        (("robot",), "ppr/../../x"),
        (("robot",), ""),
        (("coordinates", 0), "__import__('os')"),
        (("partitions", 0, "passive", 0), "q1; rm -rf"),
        (("partitions", 0, "form"), "<script>"),
        (("partitions", 0, "stlc", "fraction_holds"), 1.5),
        (("n",), 10**9),
        (("content_hash",), "not a hash"),
    ],
)
def test_values_out_of_their_range_are_refused(ppr_analysis, path, value):
    assert not schema.is_valid(_replaced(ppr_analysis, path, value), schema.AnalysisDocument())


def test_unknown_and_missing_keys_are_refused(ppr_analysis):
    assert not schema.is_valid({**ppr_analysis, "extra": 1}, schema.AnalysisDocument())
    assert not schema.is_valid({k: v for k, v in ppr_analysis.items() if k != "partitions"}, schema.AnalysisDocument())


def test_a_partition_naming_an_unknown_coordinate_is_refused(ppr_analysis):
    assert not schema.is_valid(_replaced(ppr_analysis, ("partitions", 0, "passive"), ["q9"]), schema.AnalysisDocument())


@pytest.mark.parametrize(
    "mutate",
    [
        lambda csv: csv.replace("\n0,", "\nnan,", 1),
        lambda csv: csv.replace("\n0,", "\ninf,", 1),
        lambda csv: csv.replace("t,", "__import__('os'),", 1),
        lambda csv: csv + "1,2\n",
        lambda csv: csv.rstrip("\n"),
        lambda csv: csv.split("\n", 1)[0] + "\n",
    ],
    ids=["nan", "inf", "header", "short row", "no final newline", "no rows"],
)
def test_bad_trajectories_are_refused(ppr_steer, mutate):
    entry = {**ppr_steer, "trajectory_csv": mutate(ppr_steer["trajectory_csv"])}
    assert entry["trajectory_csv"] != ppr_steer["trajectory_csv"]
    assert not schema.is_valid(entry, schema.SteerEntry())


def test_deep_nesting_and_non_json_values_are_refused():
    deep = []
    for _ in range(200):
        deep = [deep]
    assert not schema.is_valid(deep, schema.Json())
    assert not schema.is_valid({"x": float("nan")}, schema.Json())
    assert schema.is_valid({"x": [1, "a", None, True, {"y": 2.5}]}, schema.Json())
