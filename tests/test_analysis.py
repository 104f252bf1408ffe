"""The analysis document for robots beyond the paper's two (test robots in tests/data/robots/)."""

import os
from pathlib import Path

import pytest
import sympy

from eectl.analysis.analyze import AnalysisOptions, analyze
from eectl.analysis.controllability import points_per_coordinate
from eectl.defaults import GRID_BUDGET
from eectl.errors import BadInputError
from eectl.model.robot import load_robot

ROBOTS = Path(__file__).parent / "data" / "robots"


def _analysis(name, **options):
    return analyze(load_robot(ROBOTS / f"{name}.toml"), AnalysisOptions(grid=31, **options))


def test_remark1_makes_q1_of_a_horizontal_3R_arm_satisfy_assumption1():
    """Remark 1: B does not depend on q1 and J^ = R1(q1)^T J does not either."""
    (p,) = _analysis("rrr_horizontal", passive=("q1",))["partitions"]
    assert p["assumption1"] is True
    assert "Remark 1" in p["assumption1_detail"]
    # ... yet c'' is not in R(J^T): f~ depends on dq1, so the form is general
    reasons = {r["id"]: r["holds"] for r in p["reasons"]}
    assert not reasons["prop1.13"]
    assert p["form"] == "general" and "f~ depends" in p["form_summary"]


def test_two_degrees_of_redundancy_say_the_test_is_not_available():
    doc = _analysis("pprr")
    assert doc["n"] == 4 and len(doc["partitions"]) == 6
    for p in doc["partitions"]:
        assert p["psi"] is None
        assert p["stlc"]["available"] is False
        assert "n - m = 2" in p["stlc"]["explanation"]


def test_gravity_lets_brocketts_necessary_condition_hold():
    """Prop. 4: with e(q) != 0, f~(q, 0) is not identically zero and its Jacobian has rank n - m."""
    doc = _analysis("rrr_vertical")
    assert all(p["brockett"]["necessary_condition_holds"] for p in doc["partitions"])
    horizontal = _analysis("rrr_horizontal")
    assert not any(p["brockett"]["necessary_condition_holds"] for p in horizontal["partitions"])


def test_passive_names_are_checked_before_any_derivation():
    robot = load_robot(ROBOTS / "pprr.toml")
    for passive in [("q1",), ("q1", "q1"), ("q1", "q9")]:
        with pytest.raises(BadInputError, match="^passive: expected 2"):
            analyze(robot, AnalysisOptions(grid=31, passive=passive))


def test_a_grid_too_large_has_fewer_points_per_coordinate():
    """100000 points per coordinate over (q2, q3) of the PRR would be 1e10 points: the grid keeps
    at most GRID_BUDGET points, 500 per coordinate here, and analysis.json says so."""
    robot = load_robot(Path(__file__).resolve().parent.parent / "robots" / "prr.toml")
    (part,) = analyze(robot, AnalysisOptions(grid=100_000, passive=("q1",)))["partitions"]
    assert part["stlc"]["grid"] == {"coordinates": ["q2", "q3"], "points_per_coordinate": 500, "points": 250_000}
    assert points_per_coordinate(101, 2) == 101 and points_per_coordinate(101, 4) == 22
    assert points_per_coordinate(101, 7) ** 7 <= GRID_BUDGET < (points_per_coordinate(101, 7) + 1) ** 7


def test_every_partition_says_how_its_decisions_were_made():
    """issue 10: exact or sampled, per kind of decision, in analysis.json."""
    (p,) = _analysis("rrr_vertical", passive=("q1",))["partitions"]
    d = p["decisions"]
    assert (
        d["zero_and_dependence_tests"] == "exact: Fourier normal form with coefficients in the Gaussian rationals QQ(i)"
    )
    # gravity: f~(q, 0) is not identically zero, so Brockett's rank is sampled
    assert d["brockett"].startswith("sampled: generic rank") and not p["brockett"]["verdict"].startswith(
        "fails: f~(q, 0) = 0"
    )
    (h,) = _analysis("rrr_horizontal", passive=("q1",))["partitions"]
    assert h["decisions"]["brockett"] == "exact: f~(q, 0) = 0 identically (normal form)"
    (n2,) = _analysis("pprr", passive=("q1", "q2"))["partitions"]
    assert n2["decisions"]["stlc_verdict"] == "not available (see stlc.explanation)"
    assert "m >= n - m + 1" in n2["stlc"]["explanation"]
    # issue 12: the accessibility rank is computed for it all the same, and says how
    assert n2["decisions"]["accessibility"].startswith("sampled: numerical rank")
    assert n2["stlc"]["accessibility"]["state_dimension"] == 8


def test_forked_partitions_give_the_document_of_one_process(monkeypatch, capfd):
    """With two cores, the partitions are analysed in forked workers: the document is the one a
    single process writes, partition by partition, and the workers' steps are told here."""
    from eectl.analysis import forked

    robot = load_robot(ROBOTS / "pprr.toml")
    monkeypatch.setenv("EECTL_WORKERS", "2")
    monkeypatch.setattr(forked.threading, "active_count", lambda: 1)  # pytest-xdist runs a thread of its own
    assert forked.workers(5) == 2 and forked.workers(1) == 1
    steps = []

    def progress(message, done=None):  # stderr is shared with the workers, a list is not
        steps.append(message)
        os.write(2, f"{message}\n".encode())

    in_workers = analyze(robot, AnalysisOptions(grid=31), progress)
    monkeypatch.setenv("EECTL_WORKERS", "1")
    assert forked.workers(5) == 1
    assert in_workers["partitions"] == analyze(robot, AnalysisOptions(grid=31))["partitions"]
    assert "the 6 choices of q_b in 2 processes" in steps
    told = {line.split(":")[0] for line in capfd.readouterr().err.splitlines() if line.startswith("partition")}
    assert told == {f"partition {i} of 6" for i in range(1, 7)}


def test_an_error_in_a_worker_reaches_the_caller(monkeypatch):
    """forked_map re-raises a worker's exception (an eectl error pickles with its fields)."""
    from eectl.analysis.forked import forked_map
    from eectl.errors import OptionError

    def refuse(item):
        if item == 3:
            raise OptionError("grid", "refused in a worker")
        return item * item

    assert forked_map(lambda item: item * item, range(5), 2, meanwhile=lambda: "here") == ([0, 1, 4, 9, 16], "here")
    with pytest.raises(OptionError, match="refused in a worker") as caught:
        forked_map(refuse, range(5), 2)
    assert caught.value.option == "grid"


def test_entries_too_large_to_read_are_listed_with_their_simple_factors():
    """A measured 4-joint chain: each f~ or G~ entry of more than SMALL_TERMS numerator terms is in
    large_entries with its size and the factors cos q_i, sin q_i or single variables it has; the
    document keeps its schema."""
    from eectl.analysis.linearization import linearize
    from eectl.model.dynamics import derive
    from eectl.model.trigform import SMALL_TERMS
    from eectl.store import schema

    robot = load_robot(Path(__file__).parents[1] / "benchmarks" / "chains" / "chain4_horizontal.toml")
    doc = analyze(robot, AnalysisOptions(grid=11, passive=("q1", "q2")))
    schema.validate(doc, schema.AnalysisDocument())
    (entry,) = doc["partitions"]
    lin = linearize(derive(robot), (0, 1))
    sizes = {f"f~_{i + 1}": len(x.num) for i, x in enumerate(lin.f_entries)}
    sizes |= {f"G~_{i + 1}{j + 1}": len(x.num) for i, row in enumerate(lin.G_entries) for j, x in enumerate(row)}
    large = {name: n for name, n in sizes.items() if n > SMALL_TERMS}
    assert large and {e["entry"]: e["terms"] for e in entry["large_entries"]} == large
    for e in entry["large_entries"]:  # no simple factor here: what is left is the whole numerator
        assert (e["factors"], e["remaining_terms"]) == ([], e["terms"])
        if e["entry"].startswith("f~"):  # f~ has the velocities
            assert (e["numerator_on_grid"], e["grid_points"]) == ("not sampled: it depends on the velocities", 0)


def test_det_psi_is_an_expression_the_report_typesets_even_when_not_multiplied_out():
    """The vertical 3-joint chain's psi entries are too large to multiply out: det_psi is then
    psi11*psi22 - psi12**2 (an expression; the report's typesetting of a sentence in its place
    failed with a SyntaxError) and det_psi_note says why."""
    from eectl.reporting.typeset import parse
    from eectl.store import schema

    robot = load_robot(Path(__file__).parents[1] / "benchmarks" / "chains" / "chain3_vertical.toml")
    doc = analyze(robot, AnalysisOptions(grid=11, passive=("q1",)))
    schema.validate(doc, schema.AnalysisDocument())
    change = doc["partitions"][0]["stlc_input_change"]
    psi11, psi12, psi22 = sympy.symbols("psi11 psi12 psi22")
    assert parse(change["det_psi"]) == psi11 * psi22 - psi12**2
    assert change["det_psi_note"] == "not multiplied out: the entries of psi are too large to show"
    prr = load_robot(Path(__file__).parents[1] / "robots" / "prr.toml")
    small = analyze(prr, AnalysisOptions(grid=11))["partitions"]
    shown = [p["stlc_input_change"] for p in small if "det_psi" in p["stlc_input_change"]]
    assert shown and all("det_psi_note" not in c and "psi11" not in c["det_psi"] for c in shown)


def test_the_sign_of_a_large_numerator_over_the_grid_says_whether_it_vanishes_in_the_ranges():
    """_numerator_sign: a change of sign between grid points shows a zero inside the ranges; one
    sign says none at the grid points (touching zero is named); velocities are not sampled."""
    from types import SimpleNamespace

    from eectl.analysis.analyze import SIGN_POINTS, _numerator_sign
    from eectl.model.trigform import _ring_of

    q1, x, dq = sympy.symbols("q1 x dq", real=True)
    dyn = SimpleNamespace(q=[q1, x], dq=[dq])
    offset = sympy.Rational(3, 10)
    cases = {  # q1 in [-1, 2] (cos q1 = 0 at pi/2), x in [0, 1]
        sympy.cos(q1 + offset) * (1 + x): "changes sign: it vanishes inside the ranges",
        -(2 + sympy.cos(q1 + offset)) * (1 + x**2): "negative at every grid point",
        x**2 * (2 + sympy.cos(q1)): "positive at every grid point but some, where it is 0",  # x = 0 on the grid
        (1 - sympy.cos(q1)) * (2 + x): "positive at every grid point",  # its zero q1 = 0 falls between grid points
        sympy.sin(q1) * (x - 2): "changes sign: it vanishes inside the ranges",
        dq * sympy.cos(q1): "not sampled: it depends on the velocities",
    }
    R, elements = _ring_of(*(sympy.expand(e) for e in cases))
    for element, expected in zip(elements, cases.values()):
        sign, points = _numerator_sign(dyn, R, element, [(-1.0, 2.0), (0.0, 1.0)])
        assert sign == expected
        assert points == (0 if "velocities" in expected else int(SIGN_POINTS**0.5) ** 2)  # 200 a coordinate


def _workers_in_a_pool_worker(_):
    from eectl.analysis import forked

    return forked.workers(5)


def test_no_forks_inside_a_process_pools_worker(monkeypatch):
    """Inside a worker of a process pool (those of `eectl report --all` are not daemonic) there
    are no forked workers: its siblings have the cores already."""
    from concurrent.futures import ProcessPoolExecutor

    from eectl.analysis import forked

    monkeypatch.setenv("EECTL_WORKERS", "2")
    monkeypatch.setattr(forked.threading, "active_count", lambda: 1)  # pytest-xdist runs a thread of its own
    assert forked.workers(5) == 2  # here
    with ProcessPoolExecutor(1) as pool:
        assert list(pool.map(_workers_in_a_pool_worker, [0])) == [1]


def test_a_partitions_singular_set_on_the_grid_is_its_own_whatever_was_analysed_before(monkeypatch):
    """The PPR's q_b = q2 has det (5) = 3 cos q3: on a grid of 21 points in [-pi, pi] it is singular
    at q3 = +-pi/2 alone (2 points), analysed alone, after q_b = q1 (det 5 sin q3) in one process, or
    in a forked worker.  Analysed after q1 in one process it took sin q3 = 0 from q1's psi entry 0,
    an expression both share (and psi's denominators' other zeros, which are removable), and
    counted 3 of 21 (a URDF test, a fresh process against one that had analysed before, caught it)."""
    from eectl.analysis import forked

    robot = load_robot(Path(__file__).resolve().parent.parent / "robots" / "ppr.toml")
    monkeypatch.setattr(forked.threading, "active_count", lambda: 1)  # pytest-xdist runs a thread of its own
    documents = []
    for workers, passive in (("1", None), ("2", None), ("1", ("q2",))):
        monkeypatch.setenv("EECTL_WORKERS", workers)
        doc = analyze(robot, AnalysisOptions(grid=21, passive=passive))
        (q2,) = [p for p in doc["partitions"] if p["passive"] == ["q2"]]
        documents.append((q2["stlc"]["fraction_singular"], q2["stlc"]["fraction_holds"]))
    assert documents == [(2 / 21, 19 / 21)] * 3
