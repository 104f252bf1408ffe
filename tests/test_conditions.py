"""The parameter conditions of the structural decisions (eectl/analysis/conditions.py, issue 36).

Every reported equation is checked against an independent path: the robot re-derived with
numbers at a point of the equation (`derive` with the parameters substituted, its own zero tests
in `classify`), and psi (27) and f~(q, 0) from solves of (4) with central differences
(`accessibility.psi_numeric`, `reduced_qbdd`), which share no code with the symbolic
coefficients.  Reference values: the PRR of robots/prr.toml (Sect. 3.1: l2 = l3 = 1, unit
masses, d = l/2, I2 = I3 = 1); psi_22 = 0 for q_b = q1 at I3 = 1/4 is the derivation of
tests/data/robots/prr_quarter_inertia.toml (issue 12).
"""

import hashlib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import sympy

import eectl
from eectl.analysis import conditions
from eectl.analysis.accessibility import psi_numeric, reduced_qbdd
from eectl.analysis.analyze import AnalysisOptions, analyze
from eectl.analysis.conditions import _Parameters, parameter_names, partition_conditions, symbolic_robot
from eectl.analysis.controllability import brockett
from eectl.analysis.forms import classify
from eectl.analysis.linearization import linearize
from eectl.model.dynamics import derive
from eectl.model.robot import load_robot

ROOT = Path(__file__).resolve().parent.parent
PRR = ROOT / "robots" / "prr.toml"
PPR = ROOT / "robots" / "ppr.toml"
SYMBOL = {name: sympy.Symbol(name, real=True) for name in ("I3", "d3", "l3", "m3")}


def at(robot, values):
    """``robot`` with some parameters at other exact values (the others as in the file)."""
    parameters = tuple((k, sympy.nsimplify(values.get(k, v))) for k, v in robot.parameters)
    digest = hashlib.sha256(f"{robot.content_hash} {sorted(values.items())}".encode()).hexdigest()
    return replace(robot, parameters=parameters, content_hash=digest)


def vertical_prr(tmp_path):
    """The PRR in a vertical plane with gravity a parameter g (so that it can enter the conditions)."""
    text = PRR.read_text().replace('plane = "horizontal"', 'plane = "vertical"\ngravity = "g"')
    path = tmp_path / "prr_vertical.toml"
    path.write_text(text.replace("I3 = 1.0\n", "I3 = 1.0\ng = 9.81\n"))
    return load_robot(path)


def ppr_without_parameters(tmp_path):
    """robots/ppr.toml with its l = 2 written out: no [parameters], so the link fields are the symbols."""
    text = PPR.read_text().replace("[parameters]\nl = 2.0\n", "")
    text = text.replace('"l/2"', "1.0").replace('"1.0*l**2/12"', '"1/3"').replace('"l"', "2.0")
    path = tmp_path / "ppr_fields.toml"
    path.write_text(text)
    return load_robot(path)


# ---------------------------------------------------------------------------- numeric decisions


def _points(robot, count=12):
    rng = np.random.default_rng(7)
    lo, hi = np.array(robot.ranges).T
    return rng.uniform(lo, hi, (count, len(lo))).T


def zero_test(robot, passive, decision) -> bool:
    """Whether the decision's identically-zero test holds for ``robot`` (numbers, not symbols),
    decided without the conditions' code."""
    lin = linearize(derive(robot), passive)
    if decision == "admissible":
        return not lin.admissible
    q = _points(robot)
    if decision == "brockett.rank":  # the sampled rank of df~(q, 0)/dq of controllability.brockett
        return not brockett(lin, classify(lin).form, robot.plane).necessary_condition_holds
    if decision == "det_psi":  # zero: below 1e-8 of the square of the largest term at the point
        psi, size = psi_numeric(lin, q, with_size=True)
        det = psi[0, 0] * psi[0, 2] - psi[0, 1] ** 2
        return bool(np.all(np.abs(det) <= 1e-8 * size.max(axis=(0, 1)) ** 2))
    if decision.startswith("psi_"):
        j, k = int(decision[4]) - 1, int(decision[5]) - 1
        pairs = [(a, b) for a in range(lin.dynamics.m) for b in range(a, lin.dynamics.m)]
        psi, size = psi_numeric(lin, q, with_size=True)  # zero: below 1e-7 of the largest term at the point
        return bool(np.all(np.abs(psi[:, pairs.index((j, k))]) <= 1e-7 * size.max(axis=(0, 1))))
    if decision in ("equilibria", "brockett.f0"):
        f0 = reduced_qbdd(lin, q, np.zeros_like(q), np.zeros((lin.dynamics.m, q.shape[1])))
        return bool(np.all(np.abs(f0) <= 1e-9))
    return classify(lin).reasons[[r.id for r in classify(lin).reasons].index(decision)].holds


def solved(robot, condition):
    """A point of the condition's equation: the first parameter it is linear in, solved with the
    others at the file's values (masses kept positive, inertias non-negative); None if none."""
    (equation,) = condition.equation.split(" and ")
    names = {s.name: s for s in sympy.sympify(equation.removesuffix(" = 0"), locals=_locals(robot)).free_symbols}
    f = sympy.sympify(equation.removesuffix(" = 0"), locals=_locals(robot))
    values = {sympy.Symbol(k, real=True): v for k, v in symbolic_robot(robot).parameters}
    for name in sorted(names):
        s = names[name]
        if sympy.degree(f, s) != 1:
            continue
        value = sympy.solve(f.xreplace({t: v for t, v in values.items() if t != s}), s)
        if len(value) == 1 and value[0].is_real and value[0] > 0:
            return name, value[0]
    return None


def _locals(robot):
    return {k: sympy.Symbol(k, real=True) for k, _ in symbolic_robot(robot).parameters}


# ---------------------------------------------------------------------------- the examples


def test_prr_psi22_condition_for_q1_holds_at_a_quarter_inertia():
    """Issue 36: psi_22 = 0 for q_b = q1 at I3 = 1/4 (the other values as in the file), not at I3 = 1."""
    prr = load_robot(PRR)
    found = [c for c in partition_conditions(prr, (0,)) if c.decision == "psi_22"]
    equations = [c.equation for c in found]
    assert "I3 + d3**2*m3 - d3*l3*m3 = 0" in equations
    assert not any(c.holds_at_file for c in found)
    f = sympy.sympify("I3 + d3**2*m3 - d3*l3*m3", locals=SYMBOL)
    file_values = {SYMBOL["d3"]: sympy.Rational(1, 2), SYMBOL["l3"]: 1, SYMBOL["m3"]: 1}
    assert f.subs(file_values) == SYMBOL["I3"] - sympy.Rational(1, 4)
    assert zero_test(at(prr, {"I3": "1/4"}), (0,), "psi_22")
    assert not zero_test(prr, (0,), "psi_22")


def test_at_a_quarter_inertia_the_file_lies_on_the_condition_and_the_verdict_is_generic():
    """On the condition the decision holds at the file's values: leaving it is the change; the
    verdict of (28) for q_b = q1 becomes 'holds generically' (issue 36, from I2 = I3 = 1 'inconclusive')."""
    quarter = at(load_robot(PRR), {"I3": "1/4"})
    found = [c for c in partition_conditions(quarter, (0,)) if c.decision == "psi_22"]
    assert [(c.equation, c.holds_at_file) for c in found] == [("I3 + d3**2*m3 - d3*l3*m3 = 0", True)]
    assert found[0].effect.startswith("the file's values lie on it; off it, psi_22 is not 0")
    doc = analyze(quarter, AnalysisOptions(grid=5, passive=("q1",)))
    assert doc["partitions"][0]["stlc"]["verdict"] == "holds generically"


# ---------------------------------------------------------------------------- each condition flips its decision


@pytest.mark.parametrize("passive", [(0,), (1,), (2,)])
@pytest.mark.parametrize("which", ["prr", "vertical"])
def test_each_condition_flips_its_decision_there_and_not_nearby(tmp_path, which, passive):
    """For every single-equation condition solvable for one parameter: at that value the decision
    differs from the file's (numeric model), and 10 % beside it, off the equation, it does not."""
    robot = load_robot(PRR) if which == "prr" else vertical_prr(tmp_path)
    at_file, decisions = {}, set()
    checked = 0
    for condition in partition_conditions(robot, passive):
        if " and " in condition.equation or not condition.equation:
            continue
        point = solved(robot, condition)
        if point is None:
            continue
        name, value = point
        on, beside = at(robot, {name: value}), at(robot, {name: value * sympy.Rational(11, 10)})
        if condition.decision != "admissible" and not linearize(derive(on), passive).admissible:
            continue  # a point of the equation where no feedback (7) exists: nothing is decided there
        if condition.decision not in at_file:
            at_file[condition.decision] = zero_test(robot, passive, condition.decision)
        assert zero_test(on, passive, condition.decision) != at_file[condition.decision], (condition, name, value)
        assert zero_test(beside, passive, condition.decision) == at_file[condition.decision], (condition, name)
        checked += 1
        decisions.add(condition.decision)
    assert checked >= 2
    if which == "vertical":  # gravity enters Brockett's condition
        assert {"brockett.f0", "brockett.rank"} <= decisions


def test_ppr_caplygin_for_q1_and_q2_no_design_change_breaks_it(tmp_path):
    """Sect. 3.2: the PPR is Caplygin for q_b = q1 and q_b = q2; with every link field a parameter
    (named as eectl sweep names them), no value of them changes that (no condition), while other
    decisions do have conditions (psi_22 = 0 on I + m d^2 - m d l = 0, checked numerically)."""
    ppr = ppr_without_parameters(tmp_path)
    assert parameter_names(ppr) == ["q1.mass", "q2.mass", "q3.mass", "q3.inertia", "q3.length", "q3.com"]
    for passive in [(0,), (1,)]:
        found = partition_conditions(ppr, passive)
        assert classify(linearize(derive(ppr), passive)).form == "caplygin"
        assert not [c for c in found if c.decision in ("def.16-17", "def.11-12")]
        (psi22,) = [c for c in found if c.decision == "psi_22"]
        assert psi22.equation == "q3.com**2*q3.mass - q3.com*q3.length*q3.mass + q3.inertia = 0"


def test_vertical_gravity_enters_and_its_factor_is_dropped(tmp_path):
    """A vertical robot: f~(q, 0) = 0 identically (every configuration an equilibrium) needs the
    gravity terms to cancel; the factor g is dropped (gravity > 0), the rest is an equation in the links."""
    robot = vertical_prr(tmp_path)
    (found,) = [c for c in partition_conditions(robot, (0,)) if c.decision == "equilibria"]
    assert found.equation == "d2*l3*m2 - d3*l2*m3 + l2*l3*m3 = 0"
    assert found.excluded == ("g = 0: never 0 for masses > 0, inertias >= 0, gravity > 0",)
    assert not zero_test(robot, (0,), "equilibria")
    assert zero_test(at(robot, {"d2": "-1/2"}), (0,), "equilibria")  # d2 l3 m2 = d3 l2 m3 - l2 l3 m3 = -1/2


def test_brockett_fails_on_the_gravity_condition_and_holds_beside_it(tmp_path):
    """A vertical robot, q_b = q1: Brockett's condition holds at the file's values (the sampled rank
    of df~(q, 0)/dq is n - m = 1) and fails where f~(q, 0) = 0 identically, on d2 l3 m2 - d3 l2 m3
    + l2 l3 m3 = 0 (g dropped); both the exact part and the rank part report it."""
    robot = vertical_prr(tmp_path)
    found = [c for c in partition_conditions(robot, (0,)) if c.decision.startswith("brockett")]
    equation = "d2*l3*m2 - d3*l2*m3 + l2*l3*m3 = 0"
    assert {c.decision for c in found if c.equation == equation} == {"brockett.f0", "brockett.rank"}
    assert all("g = 0: never 0" in c.excluded[0] and not c.holds_at_file for c in found)
    assert not zero_test(robot, (0,), "brockett.rank")
    assert zero_test(at(robot, {"d2": "-1/2"}), (0,), "brockett.rank")  # on it: -1/2 - 1/2 + 1 = 0
    assert not zero_test(at(robot, {"d2": "-11/20"}), (0,), "brockett.rank")  # 10 % beside it


def test_a_horizontal_robot_has_no_brockett_condition():
    """Cor. 1: e = 0, so f~(q, 0) = 0 for every parameter value: Brockett fails at any, no condition."""
    for passive in [(0,), (1,), (2,)]:
        assert not [c for c in partition_conditions(load_robot(PRR), passive) if c.decision.startswith("brockett")]


def test_det_psi_vanishes_identically_on_its_condition_and_not_beside_it():
    """The input change's det Psi, q_b = q1 on the PRR (exact: 22 000 term products, within the
    budget): l2 = 0 makes it 0 at every configuration (numeric psi from solves of (4)), l2 = 1/10 not."""
    prr = load_robot(PRR)
    found = [c for c in partition_conditions(prr, (0,)) if c.decision == "det_psi"]
    assert "l2 = 0" in [c.equation for c in found] and all(c.method.startswith("exact") for c in found)
    assert not zero_test(prr, (0,), "det_psi")
    assert zero_test(at(prr, {"l2": "0"}), (0,), "det_psi")
    assert not zero_test(at(prr, {"l2": "1/10"}), (0,), "det_psi")


def test_det_psi_too_dear_to_expand_is_said_and_decided_at_random_points():
    """q_b = q2 on the PRR: det Psi takes 849 924 term products (744 x 312 + 786^2 terms of psi),
    over the budget: one entry says so, with no equation; not 0 at the file's values (exact, as
    the numeric psi shows), so the set where it is 0 is proper and its equations are not given.
    The same file gives the same text."""
    prr = load_robot(PRR)
    (found,) = [c for c in partition_conditions(prr, (1,)) if c.decision == "det_psi"]
    assert (found.equation, found.holds_at_file) == ("", False)
    assert found.method.startswith("randomized, not exact: multiplying out takes 849924 term products")
    assert "whose equations are not computed" in found.method
    assert not zero_test(prr, (1,), "det_psi")
    assert [c for c in partition_conditions(prr, (1,)) if c.decision == "det_psi"] == [found]


@pytest.mark.parametrize("passive", [(0,), (2,)])
def test_the_randomized_test_agrees_with_the_exact_one(tmp_path, monkeypatch, passive):
    """With the budget below 0 det Psi and Brockett's rank are randomized: the test must find the
    file's values on the set where the exact conditions say so, and say that no value changes the
    decision exactly where the exact method reports no condition (the PRR on and off det Psi's
    l2 = 0, and vertical)."""
    for robot in (load_robot(PRR), at(load_robot(PRR), {"l2": "0"}), vertical_prr(tmp_path)):
        exact = partition_conditions(robot, passive)
        monkeypatch.setattr(conditions, "MAX_EXPANSION", -1)
        randomized = partition_conditions(robot, passive)
        monkeypatch.undo()
        if any(c.decision == "admissible" and c.holds_at_file for c in exact):
            continue  # q_b = q3 at l2 = 0: not admissible, nothing else is decided
        for decision in ("det_psi", "brockett.rank"):  # brockett.f0 is the equilibria's, always exact
            (guess,) = [c for c in randomized if c.decision == decision]
            known = [c for c in exact if c.decision == decision]
            assert guess.method.startswith("randomized") and guess.equation == ""
            assert guess.effect.startswith("no parameter value changes it") == (not known), (robot.name, decision)
            if known:
                assert guess.holds_at_file == any(c.holds_at_file for c in known), (robot.name, decision)


def test_the_randomized_test_states_its_failure_probability(monkeypatch):
    """Where every point gives 0 the answer "for every value" can be wrong: the bound (d/2^62)^2 is
    stated (here d = 0, so 1/2^124: f~(q, 0) = 0 of a horizontal robot, every product has a zero factor)."""
    monkeypatch.setattr(conditions, "MAX_EXPANSION", -1)
    (found,) = [c for c in partition_conditions(load_robot(PRR), (0,)) if c.decision == "brockett.rank"]
    assert found.holds_at_file and found.effect.startswith("no parameter value changes it")
    assert found.method.endswith(f"wrong with probability <= {2.0**-124:.1e}")


def test_never_zero_needs_one_sign_and_signed_parameters():
    m, inertia, length = (sympy.Symbol(x, real=True) for x in ("m", "I", "l"))
    ring = _Parameters({m: 1, inertia: 1, length: 1}, {m}, {inertia})
    I, l, m = ring.ctx.gens()  # noqa: E741 -- the symbols sorted by name: I, l, m
    assert ring.never_zero(m + I)
    assert ring.never_zero(m * l**2 + 1)
    assert not ring.never_zero(m - I)
    assert not ring.never_zero(m * l)  # a length may be 0 or negative
    assert not ring.never_zero(I)  # an inertia may be 0


# ---------------------------------------------------------------------------- the document and the API


def test_conditions_only_when_asked_and_typed():
    plain = eectl.analyze(PPR, grid=5)
    assert plain.partition("q3").parameter_conditions is None
    assert "conditions" not in plain.to_document()["options"]
    asked = eectl.analyze(PPR, grid=5, conditions=True)
    doc = asked.to_document()
    assert doc["options"]["conditions"] is True and doc["condition_parameters"] == ["l"]
    (admissible,) = asked.partition("q3").parameter_conditions
    assert (admissible.decision, admissible.equation, admissible.holds_at_file) == ("admissible", "l = 0", False)
    assert plain.partition("q2").form == asked.partition("q2").form  # the analysis is otherwise the same
    with pytest.raises(eectl.OptionError):
        eectl.analyze(PPR, conditions="yes")
