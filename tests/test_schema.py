"""The schemas of cached documents: every document eectl writes validates, and every change of a
value's type, every name that is not a name and every non-finite number is refused."""

from __future__ import annotations

import copy
import hashlib
from pathlib import Path

import pytest

from eectl.pipeline import cached_analysis, cached_steer
from eectl.store import schema
from eectl.store.files import dumps_json
from eectl.store.study_results import RobustnessResult, SweepResult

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


# --- robustness.json and sweep.json, as their writers produce them --------------------------------


@pytest.fixture(scope="module")
def studies(tmp_path_factory):
    """Small studies of every layout the writers produce: re-planned or not, exact or not, a link
    value swept, n - m = 2 (no test of (26) on the grid), all in this process."""
    from eectl.studies.robustness import robustness
    from eectl.studies.sweep import sweep

    ppr, prr = ROBOTS / "ppr.toml", ROBOTS / "prr.toml"
    on = {"scheduler": "inprocess", "use_cache": False}
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("EECTL_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))
        return {
            "robustness, re-planned": robustness(ppr, perturb=0.05, trials=3, replan=True, **on),
            "robustness, open loop": robustness(ppr, perturb=0.1, trials=2, seed=5, **on),
            "sweep, exact": sweep(prr, [("I2", 0.25, 1, 2), ("I3", 0.25, 1, 1)], exact=True, scheduler="inprocess"),
            "sweep, a link value": sweep(ppr, [("q3.mass", 0.5, 2, 3)], scheduler="inprocess"),
            "sweep, n - m = 2": sweep(TEST_ROBOTS / "pprr.toml", [("q4.mass", 1, 2, 2)], scheduler="inprocess"),
        }


def _kind(name):
    return schema.RobustnessDocument() if name.startswith("robustness") else schema.SweepDocument()


def test_fresh_studies_validate(studies):
    assert "replanned" in studies["robustness, re-planned"] and "replanned" not in studies["robustness, open loop"]
    assert any("note" in p for p in studies["sweep, n - m = 2"]["points"][0]["partitions"])
    for name, doc in studies.items():
        schema.validate(doc, _kind(name))
    # the robot file's own hash, also where a link value is swept (it was the hash of a variant)
    files = {"sweep, exact": "prr.toml", "sweep, n - m = 2": "../tests/data/robots/pprr.toml"}
    for name, doc in studies.items():
        content = (ROBOTS / files.get(name, "ppr.toml")).read_bytes()
        assert doc["content_hash"] == hashlib.sha256(content).hexdigest(), name


def test_every_leaf_of_a_study_of_another_type_is_refused(studies):
    for name, doc in studies.items():
        for path, value in _leaves(doc):
            assert not schema.is_valid(_replaced(doc, path, _other_type(value)), _kind(name)), (name, path)


def _without(doc, path):
    doc = copy.deepcopy(doc)
    target = doc
    for step in path[:-1]:
        target = target[step]
    del target[path[-1]]
    return doc


def test_every_key_of_a_study_is_required_or_checked(studies):
    """Leaving out any key of a table makes the document invalid, except the few that are
    optional by layout (then leaving it out breaks a rule tying it to the rest)."""
    for name, doc in studies.items():
        tables = {path[:i] for path, _ in _leaves(doc) for i in range(1, len(path) + 1)}
        for path in sorted(tables, key=str):
            if isinstance(path[-1], str):
                assert not schema.is_valid(_without(doc, path), _kind(name)), (name, path)


ROBUSTNESS_CHANGES = {
    "a trial missing": lambda d: d["results"].pop(),
    "trials out of order": lambda d: d["results"].reverse(),
    "a factor too many": lambda d: d["results"][0]["factors"].append(1.0),
    "a factor outside [1 - P, 1 + P]": lambda d: d["results"][0]["factors"].__setitem__(0, 1.2),
    "a re-planned run missing": lambda d: d["results"][1].pop("replanned"),
    "an error without its run": lambda d: d["results"][0]["open_loop"].update(error=None),
    "a failure with an error": lambda d: d["results"][0]["open_loop"].update(failed="x"),
    "max_cycles without the re-planned summary": lambda d: d.pop("replanned"),
    "more failures than trials": lambda d: d["open_loop"].update(failed=4),
    "a negative error": lambda d: d["open_loop"].update(median=-1.0),
    "a perturbation of 0.9": lambda d: d.update(perturb=0.9),
    "a state of another length": lambda d: d["task"]["goal"]["q"].append(0.0),
    "a factor's name with a control character": lambda d: d["factors"].__setitem__(0, "mass of q1\x1b[2J"),
    "a hostile robot name": lambda d: d.update(robot="PPR\x1b]0;pwned\x07"),
    "a huge message": lambda d: d["results"][0]["open_loop"].update(error=None, largest=None, failed="x" * 10**5),
    "a huge count": lambda d: d.update(trials=10**400),
}

SWEEP_CHANGES = {
    "a point missing": lambda d: d["points"].pop(),
    "points out of order": lambda d: d["points"].reverse(),
    "a point's values not the grid's": lambda d: d["points"][0]["values"].__setitem__(0, 0.3),
    "a value too many at a point": lambda d: d["points"][0]["values"].append(1.0),
    "a value too many on an axis": lambda d: d["parameters"][0]["values"].append(2.0),
    "an axis going down": lambda d: d["parameters"][0]["values"].reverse(),
    "a parameter twice": lambda d: d["parameters"].append(copy.deepcopy(d["parameters"][0])),
    "no parameters": lambda d: d.update(parameters=[]),
    "a partition missing at a point": lambda d: d["points"][1]["partitions"].pop(),
    "other partitions at a point": lambda d: d["points"][1]["partitions"].reverse(),
    "exact findings missing": lambda d: d["points"][0]["partitions"][0].pop("exact"),
    "exact without findings": lambda d: d.update(exact=False),
    "a fraction over 1": lambda d: d["points"][0]["partitions"][0].update(condition26=1.5),
    "a pair of three": lambda d: d["points"][0]["partitions"][0]["pair"].append(1),
    "a verdict outside the four": lambda d: d["points"][0]["partitions"][0]["exact"].update(condition26="maybe"),
    "a hostile parameter name": lambda d: d["parameters"][0].update(name="I2\x1b[31m"),
    "a hostile coordinate": lambda d: d["configuration_grid"]["coordinates"].__setitem__(0, "q2\n"),
}


@pytest.mark.parametrize("change", list(ROBUSTNESS_CHANGES.values()), ids=list(ROBUSTNESS_CHANGES))
def test_a_robustness_document_that_does_not_hold_together_is_refused(studies, change):
    doc = copy.deepcopy(studies["robustness, re-planned"])
    change(doc)
    assert doc != studies["robustness, re-planned"]
    assert not schema.is_valid(doc, schema.RobustnessDocument())


@pytest.mark.parametrize("change", list(SWEEP_CHANGES.values()), ids=list(SWEEP_CHANGES))
def test_a_sweep_document_that_does_not_hold_together_is_refused(studies, change):
    doc = copy.deepcopy(studies["sweep, exact"])
    change(doc)
    assert doc != studies["sweep, exact"]
    assert not schema.is_valid(doc, schema.SweepDocument())


def test_the_readers_take_every_fresh_study(studies):
    """What the schema lets through, the terminal, the report's tables and the figures read."""
    from eectl.reporting import study_figures
    from eectl.reporting import terminal as text

    for name, doc in studies.items():
        if name.startswith("robustness"):
            result = RobustnessResult.from_document(doc)
            assert text.robustness_rows(result) and "plants" in text.robustness_summary(result)
            study_figures.robustness_histogram(result)
        else:
            result = SweepResult.from_document(doc)
            assert len(text.sweep_rows(result)) == len(doc["points"][0]["partitions"])
            assert "parameter points" in text.sweep_summary(result)
            study_figures.sweep_map(result)


@pytest.mark.parametrize(
    "name",
    ["robustness, re-planned", "robustness, open loop", "sweep, exact", "sweep, a link value", "sweep, n - m = 2"],
)
def test_a_study_reads_back_as_the_very_document(studies, name):
    """Every layout the writers produce, typed and back: the same bytes in the file."""
    doc = studies[name]
    kind = RobustnessResult if name.startswith("robustness") else SweepResult
    result = kind.from_document(doc)
    assert dumps_json(result.to_document()) == dumps_json(doc)
    assert kind.from_document(result.to_document()) == result
    assert "<table>" in result._repr_html_() and result.robot in result._repr_html_()


def test_the_typed_studies_carry_the_documents_values(studies):
    robust = RobustnessResult.from_document(studies["robustness, re-planned"])
    doc = studies["robustness, re-planned"]
    assert (robust.trials, robust.perturb, robust.seed, len(robust.results)) == (3, 0.05, 0, 3)
    assert robust.replanned is not None and robust.max_cycles == doc["max_cycles"]
    assert [t.open_loop.error for t in robust.results] == [r["open_loop"]["error"] for r in doc["results"]]
    assert [t.replanned.cycles for t in robust.results] == [r["replanned"]["cycles"] for r in doc["results"]]
    assert robust.replanned.cycles == tuple(doc["replanned"]["cycles"][k] for k in ("median", "p95", "max"))
    assert RobustnessResult.from_document(studies["robustness, open loop"]).replanned is None
    swept = SweepResult.from_document(studies["sweep, exact"])
    assert swept.names == ("I2", "I3") and [p.values for p in swept.points] == [(0.25, 0.25), (1.0, 0.25)]
    first = swept.points[0].partitions[0]
    assert first.exact is not None and first.exact.admissible == first.admissible
    noted = SweepResult.from_document(studies["sweep, n - m = 2"]).points[0].partitions
    assert any(p.note and p.condition26 is None for p in noted)


def test_a_huge_integer_is_refused_not_an_error(ppr_analysis):
    """json reads an integer of any size; Num compared it as a float (OverflowError)."""
    assert not schema.is_valid(_replaced(ppr_analysis, ("n",), 10**400), schema.AnalysisDocument())


def test_a_trajectory_of_every_sample_the_limits_allow_validates(ppr_steer):
    """MAX_SAMPLES rows (as `steer --dt 4e-5` of the PRR writes: 200,001 rows, 28 MB) were refused
    by a 10-million-character bound on any string: such a plan was never read from the cache."""
    from eectl.limits import MAX_SAMPLES

    header, first = ppr_steer["trajectory_csv"].split("\n")[:2]
    rows = "\n".join([first.replace("0,", "0.123456789012,")] * (MAX_SAMPLES + 1))
    entry = {**ppr_steer, "trajectory_csv": f"{header}\n{rows}\n"}
    assert len(entry["trajectory_csv"]) > 10_000_000
    schema.validate(entry, schema.SteerEntry())
    entry["trajectory_csv"] += first + "\n"  # a row more than the limits allow
    assert not schema.is_valid(entry, schema.SteerEntry())
