"""Verdicts of Sect. 4 come from the structure of psi, not from the grid (issue 12)."""

from pathlib import Path

import numpy as np
import pytest
import sympy

from eectl.analysis.analyze import AnalysisOptions, analyze
from eectl.analysis.verdicts import zero_set
from eectl.model.robot import load_robot

ROOT = Path(__file__).resolve().parents[1]
FILES = {
    "ppr": ROOT / "robots" / "ppr.toml",
    "prr": ROOT / "robots" / "prr.toml",
    "prr_quarter": ROOT / "tests" / "data" / "robots" / "prr_quarter_inertia.toml",
}


def _verdicts(doc):
    out = {}
    for p in doc["partitions"]:
        if not p["admissible"]:
            continue
        s, c = p["stlc"], p["stlc_input_change"]
        out[tuple(p["passive"])] = (
            s["verdict"],
            s["exceptional_set"],
            [(r["verdict"], r["exceptional_set"]) for r in s["pairs"]],
            c["verdict"],
            c["exceptional_set"],
        )
    return out


@pytest.mark.parametrize("name", sorted(FILES))
def test_the_verdict_does_not_change_with_the_grid(name):
    robot = load_robot(FILES[name])
    docs = {grid: analyze(robot, AnalysisOptions(grid=grid)) for grid in (50, 100, 101, 200, 201)}
    verdicts = {grid: _verdicts(doc) for grid, doc in docs.items()}
    assert all(v == verdicts[50] for v in verdicts.values()), verdicts
    # while the fractions do change with the grid (101 and 201 hit the lines cos q2 = 0)
    if name == "prr_quarter":
        fractions = {g: d["partitions"][0]["stlc"]["fraction_holds"] for g, d in docs.items()}
        assert fractions[101] < fractions[100]


def test_quarter_inertia_prr_holds_off_cos_q2_equal_zero():
    """psi_22 = 0 and psi_12 = -2 cos q2 (3 + 2 cos^2 q2) / D^2: (28) with j = 2, k = 1 holds
    everywhere except on the lines cos q2 = 0, where psi_12 vanishes (3 + 2 cos^2 never does)."""
    doc = analyze(load_robot(FILES["prr_quarter"]), AnalysisOptions(grid=50, passive=("q1",)))
    stlc = doc["partitions"][0]["stlc"]
    assert (stlc["j"], stlc["k"], stlc["verdict"]) == (2, 1, "holds generically")
    assert stlc["exceptional_set"] == "cos(q2) = 0"
    assert stlc["equilibria"].startswith("every configuration")
    change = doc["partitions"][0]["stlc_input_change"]
    assert (change["verdict"], change["exceptional_set"]) == ("holds generically", "cos(q2) = 0")


def test_paper_verdicts():
    """Sect. 4.2: (29) holds wherever (20) and (21) are defined; Sect. 4.1: (28) for the PRR with
    the stated parameters is inconclusive, and after an input change Psi is indefinite on 99.6 %
    of the grid but definite on a small open set ("holds on part")."""
    ppr = _verdicts(analyze(load_robot(FILES["ppr"]), AnalysisOptions(grid=50)))
    assert ppr[("q1",)][0] == ppr[("q2",)][0] == "holds"
    assert ppr[("q1",)][1] is None
    prr = _verdicts(analyze(load_robot(FILES["prr"]), AnalysisOptions(grid=50)))
    assert prr[("q1",)][0] == "inconclusive"
    assert prr[("q1",)][3] == "holds on part"


q1, q2 = sympy.symbols("q1 q2", real=True)
RANGES = {q1: (-np.pi, np.pi), q2: (-np.pi, np.pi)}


def test_zero_set_drops_factors_that_never_vanish_or_are_singular():
    det = sympy.cos(q1)
    assert zero_set(sympy.cos(q2) * (3 + 2 * sympy.cos(q2) ** 2), det, [q1, q2], RANGES) == "cos(q2) = 0"
    assert zero_set(5 + 2 * sympy.sin(q1 + q2), det, [q1, q2], RANGES) is None  # |2 sin| < 5
    assert zero_set(sympy.cos(q1) ** 2, det, [q1, q2], RANGES) is None  # inside the singular set
    assert zero_set(sympy.Integer(7), det, [q1, q2], RANGES) is None
    # a multiple of a factor of det (5) is singular too; a factor sharing its monomials in another ratio is not
    det = (2 * sympy.cos(q1) - sympy.sin(q2)) * sympy.sin(q1)
    assert zero_set(-6 * sympy.cos(q1) + 3 * sympy.sin(q2), det, [q1, q2], RANGES) is None
    assert zero_set(6 * sympy.cos(q1) + 3 * sympy.sin(q2), det, [q1, q2], RANGES) == "sin(q2) + 2*cos(q1) = 0"


def test_zero_set_keeps_only_zeros_inside_the_ranges():
    narrow = {q1: (-1.0, 1.0), q2: (-1.0, 1.0)}
    assert zero_set(sympy.cos(q2), sympy.Integer(1), [q1, q2], narrow) is None  # pi/2 is outside
    assert zero_set(sympy.sin(q2), sympy.Integer(1), [q1, q2], narrow) == "sin(q2) = 0"
    # several angles: kept, with its equation
    assert zero_set(sympy.sin(q1 - q2), sympy.Integer(1), [q1, q2], narrow) is not None


def test_a_vertical_slider_as_q_b_relaxes_assumption_1_and_has_no_equilibrium():
    """U = g (m1 + m2 + m3) q1 + ...: e is free of q1, L is not; f~(q, 0) is the constant pull of
    gravity along q1, so there is no equilibrium and Prop. 3 says nothing."""
    doc = analyze(
        load_robot(ROOT / "tests" / "data" / "robots" / "ppr_vertical_slider.toml"),
        AnalysisOptions(grid=21, passive=("q1",)),
    )
    p = doc["partitions"][0]
    assert p["assumption1"] is True
    assert p["assumption1_detail"].startswith("relaxed: B, e and J, not U, are free of q_b")
    assert p["reasons"][0]["statement"].startswith("Assumption 1, relaxed")
    assert p["stlc"]["verdict"] == p["stlc_input_change"]["verdict"] == "inconclusive"
    assert p["stlc"]["equilibria"].startswith("none")
    # with q2 (horizontal) passive, the equilibria are the configurations with link 3 vertical
    q2 = analyze(
        load_robot(ROOT / "tests" / "data" / "robots" / "ppr_vertical_slider.toml"),
        AnalysisOptions(grid=21, passive=("q2",)),
    )["partitions"][0]
    assert q2["assumption1_detail"] == "B, e and J do not depend on q_b"
    assert "cos(q3) = 0" in q2["stlc"]["equilibria"]


def test_accessibility_over_the_grid():
    """Three sliders: B, J constant, so every bracket of order two vanishes and the rank at every
    equilibrium is 2m = 4 < 6: not accessible, hence not STLC.  The PRR has full rank 6."""
    ppp = analyze(load_robot(ROOT / "tests" / "data" / "robots" / "ppp_horizontal.toml"), AnalysisOptions(grid=11))
    for p in ppp["partitions"]:
        if p["admissible"]:
            a = p["stlc"]["accessibility"]
            assert (a["verdict"], a["generic_rank"], a["state_dimension"]) == ("not accessible", 4, 6)
            assert p["stlc"]["verdict"] == "inconclusive"
    prr = analyze(load_robot(FILES["prr"]), AnalysisOptions(grid=31, passive=("q1",)))
    a = prr["partitions"][0]["stlc"]["accessibility"]
    assert (a["generic_rank"], a["verdict"]) == (6, "accessible")
    # the fixed grid, not --grid: 64 x 64 over (q2, q3) (ACCESSIBILITY_POINTS = 4096), less the few
    # points on the singular set
    from eectl.analysis.accessibility import ACCESSIBILITY_POINTS

    assert 0.99 * ACCESSIBILITY_POINTS < a["points"] <= ACCESSIBILITY_POINTS


SLIDERS = ROOT / "tests" / "data" / "robots" / "sliders_pose.toml"


def test_psi_vectors_are_the_brackets_g_j_f_g_k_at_rest():
    """[g_j, [f, g_k]](q, 0) = (0_n; 0_m; psi~_jk(q)) for n - m = 2, as in the proof of Prop. 3."""
    from eectl.analysis.controllability import lie_bracket, psi_vectors, state_space
    from eectl.analysis.linearization import linearize
    from eectl.model.dynamics import derive

    dyn = derive(load_robot(SLIDERS))
    lin = linearize(dyn, (3, 4))
    x, f, gs = state_space(lin)
    vectors = psi_vectors(lin)
    at_rest = {d: 0 for d in dyn.dq}
    point = {q: v for q, v in zip(dyn.q, (0.2, -0.3, 0.7, 0.1, 0.4))}
    for (j, k), psi in vectors.items():
        bracket = lie_bracket(gs[j], lie_bracket(f, gs[k], x), x).xreplace(at_rest).subs(point)
        expected = [0] * (dyn.n + dyn.m) + list(psi.subs(point))
        assert np.allclose(np.array(bracket, dtype=float).ravel(), np.array(expected, dtype=float)), (j, k)


def test_generalized_condition_26_for_two_passive_coordinates():
    """B = I, p = (q1 + q4 sin q3, q2 + q5 sin q3, q3): with q_b = (q4, q5), G~ = sin(q3) [I 0],
    psi~_33 = 0 and psi~_31 = (cos q3, 0), psi~_32 = (0, cos q3) span R^2 off cos q3 = 0."""
    doc = analyze(load_robot(SLIDERS), AnalysisOptions(grid=41, passive=("q4", "q5")))
    stlc = doc["partitions"][0]["stlc"]
    assert stlc["available"] and stlc["j"] == 3
    assert (stlc["verdict"], stlc["exceptional_set"]) == ("holds generically", "cos(q3) = 0")
    assert stlc["accessibility"]["generic_rank"] == 10
    assert doc["partitions"][0]["stlc_input_change"]["available"] is False


def test_two_inputs_cannot_span_two_passive_directions_besides_u_j():
    doc = analyze(
        load_robot(ROOT / "benchmarks" / "chains" / "chain4_horizontal.toml"),
        AnalysisOptions(grid=5, passive=("q1", "q2")),
    )
    stlc = doc["partitions"][0]["stlc"]
    assert stlc["available"] is False and "m >= n - m + 1" in stlc["explanation"]


@pytest.mark.parametrize(
    "path,passive",
    [(SLIDERS, (3, 4)), (FILES["prr"], (0,)), (ROOT / "tests" / "data" / "robots" / "rrr_vertical.toml", (2,))],
)
def test_the_bad_bracket_f_f_gj_f_gj_is_a_q_b_velocity_at_rest(path, passive):
    """The step of the proof the README carries over from the paper: at rest, [f, [f, [g_j, [f, g_j]]]]
    has no component outside the q_b velocities, so the degree-4 brackets neutralize it."""
    from eectl.analysis.controllability import lie_bracket, state_space
    from eectl.analysis.linearization import linearize
    from eectl.model.dynamics import derive

    dyn = derive(load_robot(path))
    lin = linearize(dyn, passive)
    x, f, gs = state_space(lin)
    point = {q: v for q, v in zip(dyn.q, (0.2, -0.3, 0.7, 0.1, 0.4))}
    for g in gs:
        bad = lie_bracket(f, lie_bracket(f, lie_bracket(g, lie_bracket(f, g, x), x), x), x)
        value = np.array(bad.xreplace({d: 0 for d in dyn.dq}).subs(point).evalf(), dtype=float).ravel()
        assert np.abs(value[: dyn.n + dyn.m]).max() <= 1e-9 * max(1.0, np.abs(value).max())


@pytest.mark.parametrize(
    "path,passive",
    [
        (SLIDERS, (3, 4)),
        (FILES["prr"], (0,)),
        (FILES["prr"], (1,)),
        (ROOT / "tests" / "data" / "robots" / "rrr_vertical.toml", (2,)),
        (ROOT / "benchmarks" / "chains" / "chain4_horizontal.toml", (0, 2)),
    ],
)
def test_numeric_psi_from_solves_of_4_matches_the_symbolic_27(path, passive):
    from eectl.analysis.accessibility import psi_numeric
    from eectl.analysis.controllability import psi_vectors
    from eectl.analysis.linearization import linearize
    from eectl.model.dynamics import derive
    from eectl.model.numeric import lambdify

    dyn = derive(load_robot(path))
    lin = linearize(dyn, passive)
    q = np.random.default_rng(3).uniform(-1.2, 1.2, (dyn.n, 4))
    vectors = psi_vectors(lin)
    symbolic = lambdify([sympy.Matrix.hstack(*vectors.values()).xreplace(dyn.parameters)], dyn.q)(*q)[0]
    numeric = psi_numeric(lin, q)
    assert np.allclose(numeric, symbolic, rtol=1e-6, atol=1e-7 * max(1.0, np.abs(symbolic).max()))


def test_rank_at_rest_matches_the_symbolic_lie_brackets():
    """2m + 2 rank[psi~_jk] equals the rank of f, g_i and the brackets of Prop. 3's basis, computed
    symbolically, at rest (horizontal, so at equilibria)."""
    from eectl.analysis.accessibility import ranks_at_rest
    from eectl.analysis.controllability import lie_bracket, state_space
    from eectl.analysis.linearization import linearize
    from eectl.model.dynamics import derive

    for path, passive in [
        (FILES["prr"], (0,)),
        (SLIDERS, (3, 4)),
        (ROOT / "tests" / "data" / "robots" / "ppp_horizontal.toml", (0,)),
    ]:
        dyn = derive(load_robot(path))
        lin = linearize(dyn, passive)
        x, f, gs = state_space(lin)
        fields = [f, *gs] + [lie_bracket(f, g, x) for g in gs]
        for j in range(dyn.m):
            for k in range(j, dyn.m):
                b = lie_bracket(gs[j], lie_bracket(f, gs[k], x), x)
                fields += [b, lie_bracket(f, b, x)]
        point = np.array([0.3, -0.4, 0.9, 0.2, -0.1][: dyn.n])
        values = {**{qi: v for qi, v in zip(dyn.q, point)}, **{d: 0 for d in dyn.dq}}
        A = np.array(sympy.Matrix.hstack(*fields).subs(values).evalf(), dtype=float)
        assert ranks_at_rest(lin, point[:, None])[0] == np.linalg.matrix_rank(A, tol=1e-9 * max(1, np.abs(A).max()))


def test_the_search_grid_keeps_its_points_up_to_5_coordinates_and_its_budget_beyond():
    """17 a coordinate up to 5 (the grids every robot of robots/, tests/data and the chains of up to
    6 joints were decided on, unchanged) and at most SEARCH_BUDGET points beyond: 17 a coordinate
    over 6 or 7 would be 24 or 410 million points (a 7- or 8-joint chain with one free joint)."""
    from eectl.analysis.verdicts import SEARCH_BUDGET, search_points

    assert [search_points(d) for d in range(6)] == [1, 4097, 257, 41, 17, 17]
    for d in (6, 7, 8):
        assert search_points(d) ** d <= SEARCH_BUDGET < (search_points(d) + 1) ** d
    assert [search_points(d) for d in (6, 7)] == [10, 7]
