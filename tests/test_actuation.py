"""Robots driven by joint inputs or a tip wrench (robot-format.md, ``[actuation]``).

The field's robots of tests/data/field/: the acrobot and the pendubot (Spong), 2R arms with a
free first or second joint, the 3R with a free third joint (Lynch, Shiroma, Arai and Tanie 2000),
Arai's PPR with a free revolute joint, an RPRR pushed and turned at its tip.  Each input map is
checked against its definition, each accessibility verdict against a rank of explicit Lie
brackets of the full model (3) computed here with sympy, independently of eectl's formulas.
"""

import json
from functools import cache
from pathlib import Path

import numpy as np
import pytest
import sympy
from click.testing import CliRunner

from eectl.analysis.analyze import AnalysisOptions, analyze
from eectl.cli import main
from eectl.model.dynamics import derive
from eectl.model.robot import load_robot

FIELD = Path(__file__).parent / "data" / "field"


@cache
def _analysis(name):
    """analysis.json of a field robot (a coarse grid: the verdicts do not depend on it)."""
    return analyze(load_robot(FIELD / f"{name}.toml"), AnalysisOptions(grid=11, passive=None, symbolic=False))


def _partition(doc, passive):
    return next(p for p in doc["partitions"] if p["passive"] == passive)


@pytest.mark.parametrize(
    "name, inputs, rows",
    [
        ("acrobot", ("tau_q2",), [[0, 1]]),
        ("pendubot", ("tau_q1",), [[1, 0]]),
        ("arm3_passive", ("tau_q1", "tau_q2"), [[1, 0, 0], [0, 1, 0]]),
        ("ppr_passive", ("tau_q1", "tau_q2"), [[1, 0, 0], [0, 1, 0]]),
    ],
)
def test_joint_inputs_map_is_rows_of_the_identity(name, inputs, rows):
    robot = load_robot(FIELD / f"{name}.toml")
    dyn = derive(robot)
    assert robot.inputs == inputs and robot.m == len(rows)
    assert dyn.J == sympy.Matrix(rows)


def test_tip_wrench_adds_the_last_links_angle_to_the_tip_force():
    """J of a wrench: d(x, y)/dq of the tip (the tip-force J) and d(phi)/dq, phi = q1 + q3 + q4 (q2 slides)."""
    robot = load_robot(FIELD / "rprr.toml")
    dyn = derive(robot)
    assert robot.inputs == ("Fx", "Fy", "Mz")
    assert dyn.J[2, :] == sympy.Matrix([[1, 0, 1, 1]])
    assert dyn.J[:2, :] == dyn.tip.jacobian(dyn.q)


def test_the_papers_robot_keeps_its_tip_force(robot, dynamics):
    assert robot("ppr").inputs == ("Fx", "Fy")
    assert dynamics("ppr").J == dynamics("ppr").tip.jacobian(dynamics("ppr").q)
    assert load_robot(Path(__file__).parent.parent / "robots" / "ppr_explicit.toml").inputs == ("Fx", "Fy")


def test_an_explicit_models_inputs_are_named_after_its_task(tmp_path):
    """F1, F2, ... by default (its task need not be a position), or explicit.input_names."""
    text = (Path(__file__).parent.parent / "robots" / "ppr_explicit.toml").read_text()
    plain = tmp_path / "plain.toml"
    plain.write_text(text.replace('input_names = ["Fx", "Fy"]', ""))
    named = tmp_path / "named.toml"
    named.write_text(text.replace('input_names = ["Fx", "Fy"]', 'input_names = ["push", "lift"]'))
    assert load_robot(plain).inputs == ("F1", "F2")
    assert load_robot(named).inputs == ("push", "lift")
    assert derive(load_robot(named)).input_map == "the input map J^T"


def test_one_input_gives_psi_and_accessibility_not_condition_26():
    """m = 1: (26) pairs two inputs, so it is not available; the partitions, forms and the
    accessibility rank are computed (the acrobot ended in 'min() arg is an empty sequence')."""
    doc = _analysis("acrobot")
    assert doc["inputs"] == ["tau_q2"] and doc["m"] == 1
    assert [p["passive"] for p in doc["partitions"]] == [["q1"], ["q2"]]
    for part in doc["partitions"]:
        assert part["form"] == "general"
        assert part["stlc"]["available"] is False and "one input" in part["stlc"]["explanation"]
        assert part["stlc_input_change"]["available"] is False
        assert part["stlc"]["accessibility"]["verdict"] == "accessible"
        assert "equilibria found" in part["stlc"]["accessibility"]["reason"]


def test_a_free_joint_that_nothing_pushes_keeps_its_momentum():
    """A horizontal 2R whose first joint is free: B depends on q2 only and no input pushes q1, so
    (B q')_1 is conserved: not accessible, exact, for either partition.  With the second joint free
    (q2 enters B) it is accessible off the thin set where psi~ = -9 sin(2 q2)/4 (q_b = q2) vanishes."""
    for part in _analysis("r2_passive1")["partitions"]:
        access = part["stlc"]["accessibility"]
        assert access["verdict"] == "not accessible"
        assert access["reason"].startswith("exact: the momentum (B q')_1 about q1 is conserved")
        assert access["generic_rank"] < 4
    for part in _analysis("r2_passive2")["partitions"]:
        assert part["stlc"]["accessibility"]["verdict"] == "accessible off a thin set"


def _bracket_rank(name, point, depth=3, drift_only=False):
    """The rank at ``point`` = (q, q') of g_i and the Lie brackets of f and the g_i up to ``depth``
    (``drift_only``: of f alone with the g_i, ad_f^k g_i: the linearization's columns at an
    equilibrium), for the full model (3): x' = (q', B^-1 (J^T u - c - e)), by sympy from B, c, e, J."""
    dyn = derive(load_robot(FIELD / f"{name}.toml"))
    x = sympy.Matrix([*dyn.q, *dyn.dq])
    inverse = dyn.B.inv()
    f = sympy.Matrix([*dyn.dq, *(-inverse * (dyn.c + dyn.e))])
    gs = [sympy.Matrix([*([0] * dyn.n), *(inverse * dyn.J.T)[:, i]]) for i in range(dyn.m)]
    bracket = lambda a, b: b.jacobian(x) * a - a.jacobian(x) * b  # noqa: E731
    fields = level = gs
    for _ in range(depth):
        level = [bracket(v, w) for v in ((f,) if drift_only else (f, *gs)) for w in level]
        fields = fields + level
    at = dict(zip(x, point))
    M = np.array([[float(e.xreplace(at)) for e in v] for v in fields]).T
    s = np.linalg.svd(M, compute_uv=False)
    return int((s > 1e-9 * s[0]).sum())


@pytest.mark.parametrize(
    "name, point, rank",
    [
        ("r2_passive1", (0.3, 1.1, 0, 0), 2),  # q1 = phi(q2) + const and (B q')_1 = 0: two first integrals
        ("r2_passive2", (0.3, 1.1, 0, 0), 4),
        ("acrobot", (-sympy.pi / 2, 0, 0, 0), 4),  # hanging down, an equilibrium
        ("pendubot", (-sympy.pi / 2, 0, 0, 0), 4),
    ],
)
def test_accessibility_agrees_with_explicit_lie_brackets(name, point, rank):
    verdicts = {p["stlc"]["accessibility"]["verdict"] for p in _analysis(name)["partitions"]}
    assert _bracket_rank(name, point) == rank
    accessible = {"accessible", "accessible off a thin set"}
    assert verdicts <= accessible if rank == 4 else verdicts == {"not accessible"}


@pytest.mark.parametrize("name", ["acrobot", "pendubot"])
def test_under_gravity_the_linearization_alone_is_controllable_at_rest_hanging(name):
    """ad_f^k g (k < 4) alone span R^4 hanging down: the linearization there is controllable."""
    assert _bracket_rank(name, (-sympy.pi / 2, 0, 0, 0), depth=3, drift_only=True) == 4


@pytest.mark.parametrize(
    "name, passive",
    [("arm3_passive", ["q3"]), ("ppr_passive", ["q3"]), ("chain3_free_last", ["q3"]), ("chain4_free_last", ["q4"])],
)
def test_a_free_last_joint_is_stlc_generically_after_an_input_change(name, passive):
    """(26) is inconclusive for the inputs of (8), and holds off the zero set of det Psi after u = T v."""
    part = _partition(_analysis(name), passive)
    assert part["stlc"]["verdict"] == "inconclusive"
    assert part["stlc_input_change"]["verdict"] == "holds generically"


@pytest.mark.parametrize("name", ["chain3_free_first", "chain4_free_first"])
def test_a_chain_with_a_free_base_joint_keeps_its_momentum(name):
    for part in _analysis(name)["partitions"]:
        assert part["stlc"]["accessibility"]["verdict"] == "not accessible"


def test_a_free_revolute_joint_leaves_the_sliders_partitions_caplygin():
    """Arai's PPR with a free revolute joint: with q_b a slider, f~ = 0 and G~ depends on q3 only."""
    doc = _analysis("ppr_passive")
    assert [_partition(doc, [q])["form"] for q in ("q1", "q2", "q3")] == ["caplygin", "caplygin", "general"]
    assert _partition(doc, ["q1"])["stlc"]["verdict"] == "holds"


def test_the_conditions_speak_of_the_input_map():
    reasons = {r["id"]: r["statement"] for r in _partition(_analysis("arm3_passive"), ["q3"])["reasons"]}
    assert reasons["case2"] == "Case 2: c is in the range of the input map J^T"
    paper = {r["id"]: r["statement"] for r in _partition(_analysis("rprr"), ["q1"])["reasons"]}
    assert paper["case2"] == "Case 2: c is in the range of J^T"  # a tip force or wrench: the paper's words


def test_steering_with_joint_inputs_names_the_columns(tmp_path):
    """arm3_passive's [steer] goal reached on (3) with torques at q1 and q2; trajectory.csv's input
    columns are tau_q1, tau_q2 and the torques there are J^T u = (tau_q1, tau_q2, 0) of the feedback (7)."""
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["steer", str(FIELD / "arm3_passive.toml"), "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    doc = json.loads((out / "steer.json").read_text())
    assert doc["inputs"] == ["tau_q1", "tau_q2"] and doc["passive"] == ["q3"]
    assert doc["final_error"] < 1e-6
    header = (out / "trajectory.csv").read_text().splitlines()[0]
    assert header == "t,q1,q2,q3,dq1,dq2,dq3,u1,u2,tau_q1,tau_q2"


@pytest.mark.parametrize("name", ["acrobot", "rprr"])
def test_steering_needs_two_inputs_and_one_passive_joint(tmp_path, name):
    out = tmp_path / "out"
    goal = ",".join(["0.1"] * load_robot(FIELD / f"{name}.toml").n)
    result = CliRunner().invoke(main, ["steer", str(FIELD / f"{name}.toml"), "--goal", goal, "--out", str(out)])
    assert result.exit_code == 1
    assert "rectangular cycles of Sect. 5" in result.output and "m = " in result.output
    assert not out.exists()


def test_a_plant_driven_at_other_joints_is_refused_before_anything(tmp_path):
    """Same coordinates, same m, other actuated joints: not the same robot (exit 2, nothing written)."""
    text = (FIELD / "arm3_passive.toml").read_text().replace('inputs = ["q1", "q2"]', 'inputs = ["q2", "q3"]')
    plant = tmp_path / "plant.toml"
    plant.write_text(text)
    out = tmp_path / "out"
    args = ["steer", str(FIELD / "arm3_passive.toml"), "--plant", str(plant), "--out", str(out)]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 2
    assert "inputs tau_q2, tau_q3" in result.output and "inputs tau_q1, tau_q2" in result.output
    assert not out.exists()
