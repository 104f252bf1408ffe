"""Steering, Sect. 5-6: phase 1 in closed form, cycles, plans, full-model verification."""

import math
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from eectl.analysis.forms import classify
from eectl.analysis.linearization import linearize
from eectl.errors import SingularConfigurationError, UnreachableGoalError
from eectl.model.dynamics import derive
from eectl.model.robot import load_robot
from eectl.pipeline import cached_steer
from eectl.steering.constants import (
    AT,
    BLOW_UP,
    CALL,
    CLEARANCE,
    CROSSING_BUDGET,
    DET_AT,
    PLAN_TOL,
    POINT,
    SHOOTING_BUDGET,
)
from eectl.steering.cycle import State, cycle_pieces, propagate
from eectl.steering.model import NumericModel
from eectl.steering.phase1 import bang_bang, phase1_pieces
from eectl.steering.plan import Task
from eectl.steering.planner import plan

ROOT = Path(__file__).resolve().parent.parent
REFERENCE = tomllib.loads((ROOT / "eectl" / "data" / "paper_reference.toml").read_text())


def _model(dynamics, name, passive):
    lin = linearize(dynamics(name), passive)
    robot = load_robot(ROOT / "robots" / f"{name}.toml")
    return NumericModel.build(lin, classify(lin).form, robot.ranges)


@pytest.fixture
def budgets(monkeypatch):
    """The `Budget` of every task `run_steer` plans, in order (each task's models share one)."""
    from eectl.steering import run
    from eectl.steering.budget import Budget

    made = []

    class Recorded(Budget):
        def __init__(self):
            super().__init__()
            made.append(self)

    monkeypatch.setattr(run, "Budget", Recorded)
    return made


# ---------------------------------------------------------------------------- phase 1


@pytest.mark.parametrize("e,v,gamma", [(1.0, 0.0, 1.0), (-0.7, 0.3, 0.5), (0.2, 1.5, 2.0), (0.0, -0.4, 1.0)])
def test_bang_bang_reaches_the_origin_in_the_time_optimal_time(e, v, gamma):
    pieces = bang_bang(e, v, gamma)
    x, w = e, v
    for duration, u in pieces:  # exact double-integrator steps
        assert abs(u) == gamma and duration >= 0
        x, w = x + w * duration + 0.5 * u * duration**2, w + u * duration
    assert abs(x) < 1e-12 and abs(w) < 1e-12
    # minimum time of x'' = u, |u| <= gamma, from (e, v) to rest at 0 (Pontryagin):
    sigma = e + v * abs(v) / (2 * gamma)
    s = math.copysign(1.0, sigma) if sigma else -math.copysign(1.0, v)
    t_min = (s * v + 2 * math.sqrt(s * gamma * e + v * v / 2)) / gamma
    assert sum(d for d, _ in pieces) == pytest.approx(t_min, rel=1e-12)


def test_the_time_optimal_curve_not_the_printed_one_of_30_is_a_single_arc():
    """From a point on e = -v|v|/(2 gamma) one arc of u = +-gamma reaches rest at 0; from a
    point on the printed switching curve of (30), e = -2 gamma v|v|, it takes two (gamma = 1)."""
    gamma, v = 1.0, 0.8
    assert len(bang_bang(-v * abs(v) / (2 * gamma), v, gamma)) == 1
    assert len(bang_bang(-2 * gamma * v * abs(v), v, gamma)) == 2
    # they coincide for gamma = 1/2 only
    assert len(bang_bang(-2 * 0.5 * v * abs(v), v, 0.5)) == 1


def test_phase1_moves_every_active_coordinate_at_once():
    pieces = phase1_pieces([0.3, 0.4], [0.0, 0.0], [0.0, 0.0], [1.0, 1.0])
    assert pieces[-1][1] == pytest.approx(2 * math.sqrt(0.4))  # the slower coordinate
    assert pieces[0][2] == (-1.0, -1.0)


# ---------------------------------------------------------------------------- cycles


@pytest.mark.parametrize("name,passive", [("ppr", (1,)), ("ppr", (0,)), ("prr", (0,))])
def test_cycle_quadratures_agree_with_an_independent_integration(dynamics, name, passive):
    """q_b after one cycle by the quadratures of cycle.py against solve_ivp on (9) directly."""
    model = _model(dynamics, name, passive)
    start = State(np.array([0.1, 0.4, 0.5]), np.array([0.0, 0.0, 0.0]))
    b = model.passive[0]
    start.dq[b] = 0.05
    U = (-0.3, 0.5)  # q3 from 0.5 to 1.0: away from the singular sets of all three models
    end = propagate(model, start, cycle_pieces(2.0, U))
    q, dq = start.q.copy(), start.dq.copy()
    for t0, t1, u in cycle_pieces(2.0, U):
        u = np.array(u)

        def rhs(t, y, u=u):
            f, G = model.reduced(y[:3], y[3:])
            qdd = np.zeros(3)
            qdd[list(model.active)] = u
            qdd[b] = f[0] + G[0] @ u
            return np.concatenate([y[3:], qdd])

        sol = solve_ivp(rhs, (t0, t1), np.concatenate([q, dq]), method="Radau", rtol=1e-12, atol=1e-14)
        q, dq = sol.y[:3, -1], sol.y[3:, -1]
    assert np.allclose(end.q, q, atol=1e-9) and np.allclose(end.dq, dq, atol=1e-9)
    # the rectangle closes in q_a
    assert np.allclose(end.q[list(model.active)], start.q[list(model.active)], atol=1e-14)


# ---------------------------------------------------------------------------- plans


def _verified(path, **given):
    result = cached_steer(path, use_cache=False, **given)
    assert result.final_error <= 1e-9
    return result.to_document(), result.trajectory_csv


def test_sect_61_task_on_the_stated_robot():
    """The Sect. 6.1 task from the file's [steer] table: one cycle, verified on the full model."""
    doc, csv = _verified(ROOT / "robots" / "ppr.toml")
    assert doc["passive"] == ["q2"] and doc["form"] == "caplygin"
    (cycle,) = doc["cycles"]
    entries = {e["id"]: e for e in REFERENCE["sect61"]}
    assert cycle["U"][1] == pytest.approx(entries["ppr.6.1.U2_star"]["derived"], abs=1e-9)
    assert cycle["U"][0] == pytest.approx(entries["ppr.6.1.U1_star"]["derived"], abs=1e-9)
    curve = doc["velocity_change_curve"]
    assert max(map(abs, curve["velocity_change"])) == pytest.approx(
        entries["ppr.fig4.max_velocity_change"]["derived"], abs=1e-9
    )
    header = csv.splitlines()[0].split(",")
    assert header == ["t", "q1", "q2", "q3", "dq1", "dq2", "dq3", "u1", "u2", "Fx", "Fy"]
    assert len(csv.splitlines()) == 1 + 801  # t = 0, 0.01, ..., 8


def test_the_variant_robot_reproduces_the_printed_numbers():
    doc, _ = _verified(ROOT / "robots" / "ppr_sect61_variant.toml")
    (cycle,) = doc["cycles"]
    entries = {e["id"]: e for e in REFERENCE["sect61"]}
    for key, value in [
        ("ppr.6.1.U2_star", cycle["U"][1]),
        ("ppr.6.1.U1_star", cycle["U"][0]),
        ("ppr.fig4.max_velocity_change", max(map(abs, doc["velocity_change_curve"]["velocity_change"]))),
    ]:
        assert value == pytest.approx(entries[key]["variant"], abs=1e-9)
        assert abs(value - entries[key]["printed"]) <= entries[key]["tolerance"]


def test_automatic_partition_avoids_the_singular_one(tmp_path):
    """Without [steer].passive, q_b = q1 is refused (start on sin q3 = 0) and (20) is chosen."""
    text = (ROOT / "robots" / "ppr.toml").read_text().replace('passive = ["q2"]\n', "")
    path = tmp_path / "ppr.toml"
    path.write_text(text)
    doc, _ = _verified(path)
    assert doc["passive"] == ["q2"]
    rejected = [c for c in doc["partition_choice"]["candidates"] if c["passive"] == ["q1"]]
    assert "singular" in rejected[0]["problem"]


def test_phase1_then_one_cycle():
    doc, _ = _verified(ROOT / "robots" / "ppr.toml", start=(0.3, -0.2, 0.4), goal=(0.0, 0.0, 0.0))
    assert doc["phase1_time"] == pytest.approx(2 * math.sqrt(0.4))
    assert len(doc["cycles"]) == 1
    assert doc["start"]["qd"] == [0.0, 0.0, 0.0]  # --start without --start-velocity starts at rest


def test_two_cycles_of_opposite_velocity_change_when_starting_at_rest():
    doc, _ = _verified(ROOT / "robots" / "ppr.toml", start=(0.0, 0.2, 0.0), goal=(0.0, 0.0, 0.0))
    first, second = doc["cycles"]
    assert first["velocity_change"] == pytest.approx(-second["velocity_change"], abs=1e-12)
    assert first["velocity_change"] != 0


def test_several_cycles_when_one_cannot_give_the_velocity_change():
    """q2' = 0.4 needs more than the 0.228 m/s one cycle gives under |U2| <= 1."""
    doc, _ = _verified(
        ROOT / "robots" / "ppr.toml", start=(0.0, 0.5, 0.0), start_velocity=(0.0, 0.4, 0.0), goal=(0.0, 0.0, 0.0)
    )
    assert len(doc["cycles"]) >= 2
    assert all(abs(U) <= 1.0 for c in doc["cycles"] for U in c["U"])


def test_prr_plan_with_drift():
    doc, _ = _verified(
        ROOT / "robots" / "prr.toml",
        start=(0.0, 0.3, 0.6),
        goal=(0.2, 0.3, 0.6),
        passive=("q1",),
        cycle_time=8.0,
        max_accel=(1.0, 1.0),
    )
    assert doc["form"] == "triangular" and len(doc["cycles"]) == 1


def test_unreachable_goal_is_refused():
    with pytest.raises(UnreachableGoalError, match="cycles"):
        cached_steer(ROOT / "robots" / "ppr.toml", use_cache=False, goal=(0.0, 3.0, 0.0), max_accel=(0.01, 0.01))


def test_singular_goal_is_refused():
    with pytest.raises(SingularConfigurationError, match="goal .* singular"):
        cached_steer(
            ROOT / "robots" / "ppr.toml",
            use_cache=False,
            start=(0.0, 0.0, 0.0),
            goal=(0.0, 0.3, math.pi / 2),
            passive=("q2",),
        )


def test_a_start_on_the_given_partitions_singular_set_leaves_it_with_another_partition():
    """q3 = pi/2 is singular for q_b = q2 (cos q3 = 0), not for q_b = q1: q_b = q1's feedback takes
    q3 off it, and the cycles are q_b = q2's, as given."""
    doc, _ = _verified(
        ROOT / "robots" / "ppr.toml", start=(0.0, 0.0, math.pi / 2), goal=(0.2, 0.3, 0.0), passive=("q2",)
    )
    assert doc["passive"] == ["q2"]
    assert doc["segments"][0]["passive"] == ["q1"] and doc["segments"][-1]["passive"] == ["q2"]


def test_fastest_cycle_is_shorter_and_still_reaches_the_goal():
    doc, _ = _verified(ROOT / "robots" / "ppr.toml", fastest=True)
    used = doc["options"]["cycle_time_used"]
    assert used < 8.0
    assert doc["total_time"] == pytest.approx(used * len(doc["cycles"]))
    assert all(abs(U) <= 1.0 + 1e-12 for c in doc["cycles"] for U in c["U"])


def test_full_model_verification_is_independent_of_the_plan(dynamics):
    """A wrong plan (U1 perturbed) is caught by the full-model simulation."""
    model = _model(dynamics, "ppr", (1,))
    start = State(np.array([0.0, 0.5, 0.0]), np.array([0.0, 0.05, 0.0]))
    good = plan(model, Task(start, [0, 0, 0], 8.0, [1, 1], [1, 1]))
    from eectl.steering.simulation import simulate
    from eectl.store.results import Segment

    bad = tuple(Segment(s.t0, s.t1, tuple(1.01 * x for x in s.u), s.phase) for s in good.segments)
    for segments, ok in [(good.segments, True), (bad, False)]:
        tr = simulate(model, start.q, start.dq, segments, 0.05)
        error = np.linalg.norm(np.concatenate([tr.final_q, tr.final_dq]))
        assert (error <= 1e-9) == ok


@pytest.mark.parametrize("name,passive", [("ppr", (1,)), ("prr", (0,)), ("prr", (1,)), ("ppr_explicit", (0,))])
def test_the_simulations_feedback_solves_the_full_model_3(dynamics, name, passive):
    """F and q'' of `NumericModel.feedback` (plain floats) satisfy B q'' + h = J^T F with q_a'' = u,
    and equal numpy's solution of (4) and of (3) for that F."""
    model = _model(dynamics, name, passive)
    a, b = list(model.active), list(model.passive)
    rng = np.random.default_rng(11)
    for _ in range(20):
        q, dq, u = rng.uniform(-1.5, 1.5, model.n), rng.uniform(-1, 1, model.n), rng.uniform(-1, 1, model.m)
        F, qdd = model.feedback(q, dq, u)
        B, h, J = model.full(q, dq)
        scale = 1 + np.abs(h).max() + np.abs(J.T @ F).max()
        assert np.abs(B @ qdd + h - J.T @ F).max() <= 1e-13 * scale
        assert np.array_equal(qdd[a], u)
        F_numpy = np.linalg.solve(np.hstack([J.T, -B[:, b]]), B[:, a] @ u + h)[: model.m]
        assert np.allclose(F, F_numpy, rtol=1e-12, atol=1e-12)
        assert np.allclose(qdd, np.linalg.solve(B, J.T @ F_numpy - h), rtol=1e-11, atol=1e-11)


def test_a_run_given_its_head_equals_the_whole_run(dynamics):
    """`simulate` with head = (an earlier run, T) integrates only the segments after T: a plan
    whose cycles after T differ (as one planned again from T) gives the same trajectory, forces,
    smallest det and end state as when it is integrated from the start."""
    from eectl.steering.simulation import simulate
    from eectl.store.results import Segment

    model = _model(dynamics, "ppr", (1,))
    start = State(np.array([0.0, 0.5, 0.0]), np.array([0.0, 0.05, 0.0]))
    first = plan(model, Task(start, [0, 0, 0], 8.0, [1, 1], [1, 1]))
    T = first.segments[len(first.segments) // 2].t1
    changed = tuple(
        s if s.t1 <= T else Segment(s.t0, s.t1, tuple(0.9 * x for x in s.u), s.phase) for s in first.segments
    )
    known = simulate(model, start.q, start.dq, first.segments, 0.05)
    spliced = simulate(model, start.q, start.dq, changed, 0.05, head=(known, T))
    whole = simulate(model, start.q, start.dq, changed, 0.05)
    for name in ("t", "q", "dq", "u", "F", "final_q", "final_dq"):
        assert np.array_equal(getattr(spliced, name), getattr(whole, name)), name
    assert (spliced.max_force, spliced.min_det) == (whole.max_force, whole.min_det)
    assert not np.allclose(whole.final_q, known.final_q)  # the tails differ indeed


def test_plain_float_elimination_pivots_and_refuses_a_singular_matrix():
    from eectl.steering.model import _solve

    rng = np.random.default_rng(5)
    for n in (2, 3, 5):
        A, y = rng.normal(size=(n, n)), rng.normal(size=n)
        A[0, 0] = 0.0  # needs a row exchange
        x = _solve(np.column_stack([A, y]).tolist())
        assert np.allclose(x, np.linalg.solve(A, y), rtol=1e-12, atol=1e-12)
    with pytest.raises(np.linalg.LinAlgError):
        _solve([[1.0, 2.0, 1.0], [2.0, 4.0, 0.0]])


# ---------------------------------------------------------------------------- issue 13: free coasts, skewed cycles


def _ppr_q2_model():
    from eectl.model.dynamics import derive

    robot = load_robot(ROOT / "robots" / "ppr.toml")
    return NumericModel.build(linearize(derive(robot), (1,)), "caplygin", robot.ranges)


def test_at_q3_beyond_pi_over_2_rectangles_change_dq2_one_way_and_skewed_cycles_both():
    """PPR, q_b = q2: a rectangle's change of q2' is 2/9 int sin q3 / cos^2 q3 q3'^2 dt, positive wherever
    sin q3 > 0; the skewed cycle adds - int dg1/dq3 q1' q3' dt, of the sign of U1 U2."""
    from eectl.steering.coasts import cycle_effects

    model = _ppr_q2_model()
    state = State(np.array([-0.55, 0.0, 2.35]), np.zeros(3))
    _, table = cycle_effects(model, state, 2.0, np.array([1.0, 1.0]))
    rectangles = [dv for U, dv, _ in table if len(U) == 2 and U[1] != 0]
    skewed = [dv for U, dv, _ in table if len(U) == 3 and U[1] != 0 and U[0] != 0]
    # most of the 9 x 16 rectangles with U2 != 0 of the grid keep off cos q3 = 0 from q3 = 2.35
    assert len(rectangles) > 9 * 16 // 2 and min(rectangles) > 0
    assert min(skewed) < 0 < max(skewed)


def test_a_skewed_cycle_closes_in_q_a_and_lasts_3_plus_skew_delta():
    from eectl.steering.cycle import cycle_duration

    model = _ppr_q2_model()
    start = State(np.array([0.1, 0.2, 0.4]), np.array([0.0, 0.05, 0.0]))
    U = (0.7, -0.4, 0.5)
    pieces = cycle_pieces(2.0, U)
    assert pieces[-1][1] == cycle_duration(2.0, U) == 7.0
    end = propagate(model, start, pieces)
    assert np.allclose(end.q[[0, 2]], start.q[[0, 2]], atol=1e-14) and np.allclose(end.dq[[0, 2]], 0, atol=1e-14)
    assert cycle_pieces(2.0, (0.7, -0.4, 1.0)) == cycle_pieces(2.0, (0.7, -0.4))  # skew 1: the rectangle


def test_caplygin_move_that_needs_the_other_sign_uses_a_skewed_cycle_and_a_coast():
    """Refused before: at q3 = 2.35 no rectangle clear of cos q3 = 0 makes q2' negative."""
    doc, csv = _verified(
        ROOT / "robots" / "ppr.toml", start=(0.25, 0.79, 1.73), goal=(-0.55, -0.4, 2.35), passive=("q2",)
    )
    assert any(c.get("skew", 1.0) < 1 for c in doc["cycles"])
    assert doc["final_state"]["q"] == pytest.approx([-0.55, -0.4, 2.35], abs=1e-9)
    assert float(csv.strip().splitlines()[-1].split(",")[0]) == pytest.approx(doc["total_time"])


def test_triangular_rest_to_rest_move_with_a_coast():
    """PRR, q_b = q1 (triangular: f~ = 0 at rest in q_a, so q1 coasts at constant speed between
    cycles).  Phase 1 leaves q1' = 0.09 m/s; the same cycle twice turns it round (the shortest
    maneuver estimated), q1 coasts, the last cycle stops it."""
    doc, _ = _verified(ROOT / "robots" / "prr.toml", start=(0.0, 0.3, 0.6), goal=(-0.7, 0.9, 1.2), passive=("q1",))
    assert doc["form"] == "triangular" and len(doc["cycles"]) == 3
    *braking, last = doc["cycles"]
    assert braking[0]["U"] == braking[1]["U"] and braking[0]["velocity_change"] * last["velocity_change"] < 0
    gap = [
        s
        for s in doc["segments"]
        if s["t0"] >= braking[-1]["t0"] + braking[-1]["duration"] - 1e-9 and s["t1"] <= last["t0"] + 1e-9
    ]
    assert [s["u"] for s in gap] == [[0.0, 0.0]]
    assert doc["total_time"] < 25.0  # measured 23.9 s; 26.3 s with the fastest single first cycle


def test_a_phase_1_across_the_singular_set_is_refused_by_the_one_partition_with_the_reason():
    """q3 from 3.06 to 0.9 crosses cos q3 = 0: q_b = q2's feedback alone cannot join them
    (`eectl steer` then hands over to q_b = q1 on the way)."""
    from eectl.steering.planner import plan
    from eectl.steering.route import SeparatedRegions

    model = _ppr_q2_model()
    start = State(np.array([0.075, -0.9, 3.06]), np.zeros(3))
    with pytest.raises(SeparatedRegions, match=r"phase 1, the bang-bang move of q_a .* opposite sides"):
        plan(model, Task(start, (0.13, -0.58, 0.9), 8.0, (1.0, 1.0), (1.0, 1.0)))


def test_a_task_across_both_singular_sets_changes_partition_on_the_way(tmp_path):
    """PPR, eectl choosing: q3 from -2.873 to 2.95 crosses sin q3 = 0 (q_b = q1 singular) and cos q3 = 0
    (q_b = q2 singular); each stretch goes to the partition that is regular there, and the plan is
    verified on the full model like any other."""
    text = (ROOT / "robots" / "ppr.toml").read_text().replace('passive = ["q2"]\n', "")
    path = tmp_path / "ppr.toml"
    path.write_text(text)
    first = cached_steer(path, start=(-0.923, -0.641, -2.873), goal=(0.647, 0.148, 2.95))
    doc = first.to_document()
    assert first.final_error <= 1e-9
    used = [tuple(s["passive"]) for s in doc["segments"]]
    assert len(set(used)) == 2 and used[-1] == tuple(doc["passive"])
    assert "changes partition on the way" in doc["partition_choice"]["reason"]
    assert doc["final_state"]["q"] == pytest.approx([0.647, 0.148, 2.95], abs=1e-9)
    again = cached_steer(path, start=(-0.923, -0.641, -2.873), goal=(0.647, 0.148, 2.95))
    assert again.timing["cached"] and again.to_document()["segments"] == doc["segments"]  # the schema takes it


PRR_AROUND = ((-0.011, -1.897, -0.501), (0.656, 2.058, -0.165))  # start, goal: one region, the way crosses


def _prr_q1():
    robot = load_robot(ROOT / "robots" / "prr.toml")
    return NumericModel.build(linearize(derive(robot), (0,)), "triangular", robot.ranges)


@pytest.mark.parametrize("start", [(0.0, 2.9, 1.0), (0.0, 0.5, 1.2)])
def test_phase_2_at_another_configuration_where_every_cycle_at_the_goal_changes_q1_one_way(start):
    """issue 13: PRR, q_b = q1 (triangular).  At the goal's q_a = (0.15, 2.34) every cycle of the
    grid changes q1' by a non-negative amount, so no cycles there bring q1 to rest at its goal from
    the state phase 1 leaves (the plan at the goal's q_a, `plan.here_plan`, fails: it was refused).
    Phase 2 at another q_a* (`elsewhere_plan`), then the bang-bang move to the goal, which changes
    q1' by the same V whatever q1 is: the reduced model ends at the goal within 1e-9."""
    from eectl.steering import coasts, here, planner

    model = _prr_q1()
    goal = np.array([0.3, 0.15, 2.34])
    _, table = coasts.cycle_effects(model, State(goal, np.zeros(3)), 2.0, np.ones(2))
    assert min(dv for _, dv, _ in table) >= 0 and max(dv for _, dv, _ in table) > 1  # measured 66
    start = State(np.array(start), np.zeros(3))
    at_goal = lambda *task: planner.phase2_amplitudes(model, *task, 12)  # noqa: E731
    with pytest.raises(UnreachableGoalError):
        here.here_plan(model, Task(start, goal, 8.0, (1.0, 1.0), (1.0, 1.0)), at_goal)
    found = planner.plan(model, Task(start, goal, 8.0, (1.0, 1.0), (1.0, 1.0)))
    assert np.hypot(found.predicted.q[0] - goal[0], found.predicted.dq[0]) <= 1e-9
    assert found.predicted.q[1:] == pytest.approx(goal[1:], abs=1e-12) and not found.predicted.dq[1:].any()
    # the cycles run at q_a*, a point of the 9 x 9 grid of the ranges (spacing 0.79), not the goal's
    assert np.abs(found.after_phase1.q[1:] - goal[1:]).max() > 0.1
    end_of_cycles = found.cycles[-1].t0 + found.cycles[-1].duration
    move = [s for s in found.segments if s.t0 >= end_of_cycles - 1e-9]
    assert move and all(s.phase == 2 and any(s.u) for s in move)  # then q_a moves to the goal


def test_phase_1_goes_around_the_singular_set_inside_its_region():
    """PRR, q_b = q1: the straight bang-bang move of (q2, q3) crosses 4 sin q3 + sin(2 q2 + q3) = 0,
    but start and goal lie in one region of the regular set: the detour's legs keep clear and end
    at the goal's q_a at rest."""
    from eectl.steering import constants, plan, route
    from eectl.steering.cycle import qa_samples

    model = _prr_q1()
    start, goal = State(np.array(PRR_AROUND[0]), np.zeros(3)), np.array(PRR_AROUND[1])
    straight = phase1_pieces(start.q[1:], start.dq[1:], goal[1:], np.ones(2))
    assert plan.path_margin(model, start, [plan.Segment(t0, t1, u, 1) for t0, t1, u in straight]) == 0.0
    pieces = route.detour(model, start, goal, np.ones(2))
    path = qa_samples(start.q[1:], start.dq[1:], pieces)
    q = np.repeat(start.q[:, None], len(path), axis=1)
    q[1:] = path.T
    assert np.abs(model.det(q)).min() > constants.DETOUR_CLEARANCE / 2
    assert np.sign(model.det(q)).min() == np.sign(model.det(q)).max()  # never across
    assert path[-1] == pytest.approx(goal[1:], abs=1e-12)
    end = np.sum([np.asarray(u) * (t1 - t0) for t0, t1, u in pieces], axis=0)  # q_a' at the end
    assert end == pytest.approx(np.zeros(2), abs=1e-12)


def test_straight_gains_move_q_a_on_the_segment_and_the_slowest_at_its_bound():
    from eectl.steering.cycle import qa_samples
    from eectl.steering.phase1 import straight_gains

    q0, q1, bounds = np.array([0.9, -0.2, 0.0]), np.array([-1.1, 0.3, 0.0]), np.array([1.0, 0.5, 2.0])
    gains = straight_gains(q0, q1, bounds)
    assert gains == pytest.approx([1.0, 0.25, 2.0])  # q1 is the slowest; q3 does not move
    pieces = phase1_pieces(q0, np.zeros(3), q1, gains)
    path = qa_samples(q0, np.zeros(3), pieces)
    along = (path - q0) @ (q1 - q0) / ((q1 - q0) @ (q1 - q0))  # the fraction of the way
    assert path == pytest.approx(q0 + along[:, None] * (q1 - q0), abs=1e-12)
    assert pieces[-1][1] == pytest.approx(2 * math.sqrt(2.0 / 1.0))  # rest to rest in 2 sqrt(d / gamma)


def test_switching_times_apart_by_rounding_alone_make_no_sliver_of_a_piece():
    """On a move where both coordinates arrive at once their switching times differ by rounding
    (here they switch at 0.9232551110067033 and ...034 s and arrive at 1.8465102220134066 and
    ...069 s): one accelerating and one braking piece, not slivers of 1e-16 s between, which a
    refinement took for the coast after phase 1 (a 3R task then ended 3.8e-9 off the goal
    instead of 1.2e-10)."""
    from eectl.steering.phase1 import bang_bang, straight_gains

    q0, q1 = np.array([2.1444, -2.7985]), np.array([1.3779, -1.9461])
    gains = straight_gains(q0, q1, [1.0, 1.0])
    arrivals = {sum(d for d, _ in bang_bang(x - xd, 0.0, g)) for x, xd, g in zip(q0, q1, gains)}
    assert len(arrivals) == 2 and np.ptp(list(arrivals)) < 1e-14  # apart, by rounding
    pieces = phase1_pieces(q0, np.zeros(2), q1, gains)
    assert len(pieces) == 2 and pieces[-1][1] == max(arrivals)
    assert [p[0] for p in pieces[1:]] == [p[1] for p in pieces[:-1]]  # contiguous
    # a time within SAME_TIME of the start (a coordinate at its goal at 2e-14 m/s: braked in 2e-14 s) is the start
    assert phase1_pieces([0.0, 0.0], [2e-14, 0.0], [0.0, 1.0], [1.0, 1.0])[0][0] == 0.0


def test_phase_1_takes_the_segment_where_the_time_optimal_move_crosses_the_singular_set():
    """PRR, q_b = q1: moving (q2, q3) from (0.93, -2.16) to (3.0, -2.92) under equal bounds, q3
    arrives first and q2 goes on alone, across 4 sin q3 + sin(2 q2 + q3) = 0; on the segment both
    arrive at once and stay clear (|det| >= 0.15), so phase 1 takes it, not a detour."""
    from eectl.steering import constants, phase1, route

    model = _prr_q1()
    start, goal = State(np.array([0.02, 0.93, -2.16]), np.zeros(3)), np.array([0.02, 3.0, -2.92])
    bent = phase1_pieces(start.q[1:], start.dq[1:], goal[1:], np.ones(2))
    assert route.pieces_margin(model, start, bent) <= constants.CLEARANCE
    pieces = route.phase1_route(model, start, goal, np.ones(2))
    assert route.pieces_margin(model, start, pieces) > 0.15
    assert pieces == phase1_pieces(
        start.q[1:], start.dq[1:], goal[1:], phase1.straight_gains(start.q[1:], goal[1:], np.ones(2))
    )


def test_the_detours_grid_route_is_a_shortest_one_through_clear_cells():
    """A 5 x 7 grid with a wall in column 3 open only at row 4: the route from (0, 0) to (0, 6)
    steps to neighbours (diagonals too) through clear cells, through the gap in 8 steps (4 rows
    down to it and 4 back up, one row a step: no shorter route exists); with the gap closed, None."""
    from eectl.steering.route import grid_path

    ok = np.ones((5, 7), dtype=bool)
    ok[:4, 3] = False
    route = grid_path(ok, (0, 0), (0, 6))
    assert route[0] == (0, 0) and route[-1] == (0, 6) and len(route) - 1 == 8
    assert (4, 3) in route and all(ok[x] for x in route)
    assert all(max(abs(i - k), abs(j - l)) == 1 for (i, j), (k, l) in zip(route, route[1:]))
    ok[4, 3] = False
    assert grid_path(ok, (0, 0), (0, 6)) is None
    assert grid_path(ok, (2, 1), (2, 1)) == [(2, 1)]


def test_a_task_around_the_singular_set_is_planned_and_verified():
    s = cached_steer(ROOT / "robots" / "prr.toml", start=PRR_AROUND[0], goal=PRR_AROUND[1], use_cache=False)
    assert s.passive == ("q1",) and s.final_error <= 1e-9
    assert s.final_q == pytest.approx(PRR_AROUND[1], abs=1e-9)


def test_start_and_goal_in_different_regions_are_refused_by_the_one_partition_with_that_reason():
    """PPR, q_b = q2: cos q3 = 0 cuts q3 in [-pi, pi] into three regions; -2.5 and 2.5 are in two of
    them, on the same side (cos q3 < 0 at both)."""
    from eectl.steering.route import SeparatedRegions

    start = State(np.array([0.0, 0.0, -2.5]), np.zeros(3))
    with pytest.raises(SeparatedRegions, match="lie in different regions of this partition's regular set"):
        plan(_ppr_q2_model(), Task(start, (0, 0.2, 2.5), 8.0, (1.0, 1.0), (1.0, 1.0)))


def test_a_refinement_that_converges_at_its_last_newton_step_is_kept(monkeypatch):
    """`meeting._refine` on the PPR (q_b = q2, Caplygin: a cycle changes q_b' alike at any q_b'):
    from q2' = w, a coast of tau* = 3 s and the cycle (0.5, 0.4) of delta 2 that stops it end at
    q2 = p, by construction.  From 1e-6 off, one Newton step lands within 1e-9; with the steps
    capped at one, that step's result is returned (it was dropped: the loop tested the residual
    before each step only)."""
    from eectl.steering import meeting

    model, delta, U1, U2, tau = _ppr_q2_model(), 2.0, 0.5, 0.4, 3.0
    q0 = np.array([0.1, 0.2, 0.3])
    rest = propagate(model, State(q0, np.zeros(3)), cycle_pieces(delta, (U1, U2)))
    w, dp = -rest.dq[1], rest.q[1] - q0[1]
    start, goal = State(q0, np.array([0.0, w, 0.0])), State(q0 + [0.0, w * (tau + 4 * delta) + dp, 0.0], np.zeros(3))
    monkeypatch.setattr(meeting, "NEWTON_STEPS", 1)
    found = meeting._refine(model, start, goal, delta, np.ones(2), (U1, 1.0), tau + 1e-6, U2 + 1e-6, 1e-9)
    assert found is not None
    assert found[0] == pytest.approx(tau, abs=1e-8) and found[1] == pytest.approx((U1, U2), abs=1e-8)


def test_a_plan_missing_on_the_full_model_is_mended_keeping_its_first_cycles(monkeypatch):
    """PRR, q_b = q1, a moving start (bench_coverage's task 16 of the moving set): the plan's
    first cycle, a coast and a stopping cycle miss by about 3e-8 on the full model (a phase 1 of
    29 s leaves q_b' a little off).  Solving the coast and its stopping cycle again from the coast's
    start does not mend it; from the end of phase 1, keeping the first cycle and solving the coast
    and its stopping cycle again does, without the whole search again."""
    from eectl.steering import run

    calls, refined = [], run._refined

    def spy(*args):
        out = refined(*args)
        calls.append((args[-1], out is not None))
        return out

    monkeypatch.setattr(run, "_refined", spy)
    s = cached_steer(
        ROOT / "robots" / "prr.toml",
        start=(0.759937, 0.908186, -2.556313),
        start_velocity=(-0.068992, 0.084034, 0.038922),
        goal=(-0.684123, -2.397656, 2.995583),
        passive=("q1",),
        use_cache=False,
    )
    assert calls == [(False, True), (True, True)]  # the coast's, then phase 1's keeping the cycles
    assert s.final_error <= 1e-9  # measured 5.7e-12 (2.8e-8 before, 3.3e-8 after the coast's)
    assert len(s.cycles) == 2


def test_a_crossing_search_and_the_plans_after_its_crossings_share_one_budget(budgets):
    """PRR, q_b = q1 given, a moving start whose goal (q3 = -3.10) lies across q1's singular set
    and within 0.02 of it (bench_coverage's task 14 of the moving set): no crossing leads to a
    plan, and the refusal says the search's budget ran out.  The plans tried after each crossing
    count against it too: the whole refusal spent 100,000 model evaluations (7.9 s) with the budget
    at 40,000 when only the crossing stretches were checked, 43,000 when they all were; at
    100,000 (since e1cbf86), 100,200."""
    with pytest.raises(
        UnreachableGoalError, match=f"no way across the singular set of .5. found within the {CROSSING_BUDGET:,}"
    ):
        cached_steer(
            ROOT / "robots" / "prr.toml",
            start=(-0.445042, -1.816672, 2.130059),
            start_velocity=(-0.086086, 0.063676, -0.073051),
            goal=(0.745566, -0.088532, -3.102536),
            passive=("q1",),
            use_cache=False,
        )
    # measured 100,200 (43,300 at 40,000): the budget, the attempt running when it ran out, and the
    # other partition's plans; 10,000 is that overshoot's bound here (60,000 over it when the plans
    # were not counted)
    (budget,) = budgets
    assert budget.spent <= CROSSING_BUDGET + 10_000


def test_a_fast_passive_joint_is_braked_by_repeated_cycles():
    """PRR, q_b = q1, a start with q1' = 50 m/s away from the goal: no cycle of the grid changes
    q1' by more than 24 m/s there.  The same braking cycle is run until q1' turns round, then q1
    coasts back and one cycle stops it; verified on the full model."""
    s = cached_steer(
        ROOT / "robots" / "prr.toml",
        start=(0.0, 0.3, 0.6),
        start_velocity=(50.0, 0.0, 0.0),
        goal=(0.5, 0.3, 0.6),
        passive=("q1",),
        use_cache=False,
    )
    assert s.final_error <= 1e-9  # measured 3.3e-10; eectl's own bound is 1e-6
    braking = s.cycles[:-1]
    assert len(braking) >= 2 and len({c.U for c in braking}) == 1  # one cycle, repeated
    assert all(abs(c.velocity_change) < 50.0 for c in s.cycles)
    changes = [c.velocity_change for c in s.cycles]
    assert changes[0] * changes[-1] < 0  # the last cycle undoes the speed the braking left
    assert s.total_time < 200.0  # measured 144 s


def test_the_coast_speed_is_one_a_stopping_cycle_can_remove():
    """PRR, q_b = q1: after phase 1 q1 is 11 m from the goal, moving away at 0.86 m/s; at the
    goal's q_a cycles raise q1' by up to 47 m/s but lower it by at most 0.105 m/s.  The coast
    plans are tried among the speeds a stopping cycle of the table can remove: turned round by two
    cycles, q1 coasts back at 0.07 m/s and the last cycle stops it (before, every speed tried was
    too fast to stop, and the task was refused)."""
    s = cached_steer(
        ROOT / "robots" / "prr.toml",
        start=(-0.501, -0.833, 0.151),
        start_velocity=(-0.0446, 0.0948, 0.0008),
        goal=(0.226, 1.476, -2.168),
        passive=("q1",),
        use_cache=False,
    )
    assert s.final_error <= 1e-8  # measured 1.0e-9
    *turning, last = s.cycles
    after_phase1 = s.to_document()["after_phase1"]["qd"][0]
    assert after_phase1 == pytest.approx(-0.86, abs=0.01)
    speed = after_phase1 + sum(c.velocity_change for c in turning)
    assert 0 < speed <= 0.105 and last.velocity_change == pytest.approx(-speed, abs=1e-9)


def test_phase_1_near_the_singular_set_goes_slower_and_throws_q_b_less():
    """`plan.phase1_route` where the way to the goal comes within COMFORT of the singular set (the
    straight move crosses it; the detour at full gain passes within 0.02): the move it takes
    leaves q_b' at most half of what that detour leaves."""
    from eectl.steering import constants, route

    model = _prr_q1()
    start, goal = State(np.array([0.419, -1.913, -2.281]), np.zeros(3)), np.array([-0.357, 1.685, -0.075])
    straight = phase1_pieces(start.q[1:], start.dq[1:], goal[1:], np.ones(2))
    assert route.pieces_margin(model, start, straight) <= constants.CLEARANCE
    full_gain = route.detour(model, start, goal, np.ones(2))
    assert route.pieces_margin(model, start, full_gain) < constants.COMFORT
    chosen = route.phase1_route(model, start, goal, np.ones(2))
    thrown = [abs(propagate(model, start, x).dq[0]) for x in (full_gain, chosen)]
    assert thrown[1] <= 0.5 * thrown[0]
    end = propagate(model, start, chosen)
    assert np.allclose(end.q[1:], goal[1:], atol=1e-9) and np.allclose(end.dq[1:], 0.0, atol=1e-9)
    assert all(abs(u) <= 1.0 for *_, us in chosen for u in us)
    # the whole task: 43 s, verified (606 s, ten braking cycles, with the detour at full gain)
    s = cached_steer(ROOT / "robots" / "prr.toml", start=tuple(start.q), goal=tuple(goal), use_cache=False)
    assert s.final_error <= 1e-9 and s.total_time < 100.0


def test_the_given_partition_is_kept_when_its_singular_set_lies_between_start_and_goal():
    """PPR, q_b = q2: cos q3 = 0 at q3 = -pi/2 and pi/2 cuts q3 from -2.873 to 2.95 into three
    regions no motion under q2's feedback joins.  Phase 1 hands q_a over to q_b = q1 across each
    of them; the cycles are q_b = q2's, as given."""
    doc, _ = _verified(
        ROOT / "robots" / "ppr.toml", start=(-0.923, -0.641, -2.873), goal=(0.647, 0.148, 2.95), passive=("q2",)
    )
    by_partition = {}
    for s in doc["segments"]:
        by_partition.setdefault(tuple(s["passive"]), set()).add(s["phase"])
    assert doc["passive"] == ["q2"] and by_partition == {("q1",): {1}, ("q2",): {1, 2}}


def test_triangular_prr_crosses_its_singular_set_with_a_general_partition():
    """PRR, q_b = q1 (triangular): 4 sin q3 + sin(2 q2 + q3) has opposite signs at the start and
    the goal, so no motion under q1's feedback joins them.  A stretch of a general-form partition
    (its reduced model (9) integrated) takes (q2, q3) across; the rest is q1's plan."""
    doc, _ = _verified(
        ROOT / "robots" / "prr.toml", start=(-0.517, 0.403, 3.06), goal=(-0.794, -2.484, 2.139), passive=("q1",)
    )
    partitions = {tuple(s["passive"]) for s in doc["segments"]}
    assert doc["passive"] == ["q1"] and doc["form"] == "triangular"
    assert partitions - {("q1",)} <= {("q2",), ("q3",)} and len(partitions) > 1


def test_a_crossing_whose_helper_drifts_at_full_gain_is_made_slower(tmp_path, monkeypatch):
    """PRR, eectl choosing, a moving start in q3 > 0 and a goal in q3 < 0, across q_b = q1's singular
    set.  The approach to it at 1/16 of the gains throws q1' least (`plan.gentlest`), and a
    stretch of another partition at full gain gets across.  With the approach at full gain (forced
    here: eectl's choice before), every stretch at full gain leaves (q2, q3) short of the far side
    (the helper's passive coordinate drifts on the way: q2 from -0.86 to -1.46), so the stretches
    are integrated again at a quarter of the gains, and one of those gets across.  Both verified."""
    from eectl.steering import crossing as C

    text = (ROOT / "robots" / "prr.toml").read_text().replace('passive = ["q1"]\n', "")
    (tmp_path / "prr.toml").write_text(text)
    task = {
        "start": (-0.25, -0.828, 1.364),
        "start_velocity": (-0.055, 0.066, -0.045),
        "goal": (-0.679, -0.931, -2.423),
    }

    def crossing():
        doc, _ = _verified(tmp_path / "prr.toml", **task)
        first = next(i for i, s in enumerate(doc["segments"]) if s["passive"] != ["q1"])
        helper = [s for s in doc["segments"][first:] if s["passive"] != ["q1"]]
        assert doc["passive"] == ["q1"] and first > 0
        return max(abs(x) for s in doc["segments"][:first] for x in s["u"]), max(abs(x) for s in helper for x in s["u"])

    assert crossing() == (1 / 16, 1.0)
    monkeypatch.setattr(C, "APPROACH_GAINS", (1.0,))
    assert crossing() == (1.0, 0.25)


def test_the_sequential_forms_stop_then_move_plans_have_a_budget(tmp_path, budgets):
    """issue 13 (nothing hangs): the PPR (explicit), eectl choosing, from a moving start (bench_coverage,
    seed 11, moving task 19: the figures as drawn; rounded, q_b = q1 plans).  With
    q_b = q1 neither the single cycle nor the coast plans it, and `_stop_then_move`'s plans (j
    braking cycles, then k-cycle moves from rest, each a bracketed search) ran for 73 s, 3.3
    million model evaluations, and planned nothing (q_b = q2 then planned it).  They now share
    STOP_SEARCH, and phase 2 elsewhere plans q_b = q1: the whole task takes 79,000 (measured)."""
    text = (ROOT / "robots" / "ppr_explicit.toml").read_text()
    (tmp_path / "ppr_explicit.toml").write_text(
        "".join(x for x in text.splitlines(True) if not x.startswith("passive ="))
    )
    doc, _ = _verified(
        tmp_path / "ppr_explicit.toml",
        start=(-2.9612622679579848, -2.168245027166531, 1.8803337976615904),
        start_velocity=(0.05110468066741114, -0.040243106610215754, 0.028973305242528558),
        goal=(1.7832583549176508, 0.8605852539812284, 2.524581720734809),
    )
    (budget,) = budgets
    assert budget.spent < SHOOTING_BUDGET + CROSSING_BUDGET  # the two budgets, not 3.3 million
    assert doc["effort"]["model_evaluations"] == pytest.approx(budget.spent)
    assert doc["partition_choice"]["candidates"][0]["passive"] == ["q1"]


def test_a_start_near_the_given_partitions_singular_set_leaves_it_with_another_partition():
    """issue 13: PRR, q_b = q1 given, a start at normalized |det (5)| = 0.001 (above the 1e-6 of a
    start on the singular set, below the 0.002 a way around needs) and a clear goal: it was refused
    as "too close for a way around" (bench_coverage seed 11).  Another partition's feedback takes
    q_a off (`plan.NearStart`, crossed as separated regions are), and q_b = q1's plan goes on,
    verified on (3)."""
    from scipy.optimize import brentq

    model = _prr_q1()
    q = lambda q3: np.array([0.6, 0.3, q3])  # noqa: E731
    q3 = brentq(lambda x: model.det(q(x)[:, None])[0] - 0.001, 2.6, 3.1)  # just off 4 sin q3 + sin(2 q2 + q3) = 0
    assert abs(model.det(q(q3)[:, None])[0]) == pytest.approx(0.001)
    doc, _ = _verified(ROOT / "robots" / "prr.toml", start=tuple(q(q3)), goal=(-0.6, 0.34, -0.1), passive=("q1",))
    assert doc["passive"] == ["q1"] and doc["segments"][0]["passive"] != ["q1"]


def test_a_plan_whose_full_model_run_drifts_is_replanned_from_the_full_models_state():
    """PRR, q_b = q1, q3 from 3.068 to -2.942 across its singular set: the reduced model's phase 1
    (a crossing stretch of a general form's (9) integrated) left q1' off by about 1e-10, and the
    coasts of phase 2 made that a full-model miss of 1.1e-7.  Phase 2 planned again from the full
    model's state after phase 1 ends within 1e-9."""
    s = cached_steer(
        ROOT / "robots" / "prr.toml",
        start=(-0.073, -0.697, 3.068),
        goal=(-0.562, 1.036, -2.942),
        passive=("q1",),
        use_cache=False,
    )
    assert s.final_error <= 1e-9


def test_a_goal_that_is_not_an_equilibrium_is_refused_saying_so():
    """A PPR with a vertical first slider: at rest with u = 0, q_b = q1 falls (q1'' = -g = -9.81,
    the file's gravity), so no rest-to-rest plan can end there: bad input, refused before any
    planning with the residual (it was a planning failure, exit 1, after the searches)."""
    from eectl.errors import OptionError

    with pytest.raises(OptionError, match=r"not an equilibrium of \(9\) for q_b = \(q1\): .* \|f~\(q, 0\)\| = 9\.81"):
        cached_steer(
            ROOT / "tests" / "data" / "robots" / "ppr_vertical_slider.toml",
            start=(0.0, 0.0, 0.2),
            goal=(0.0, 0.0, 0.3),
            passive=("q1",),
            use_cache=False,
        )


def test_the_full_model_simulation_stops_at_the_singular_set_with_the_reason():
    """PPR, q_b = q2's feedback driving q3 from 1.3 through pi/2 (cos q3 = 0): F of (7) has a pole
    there.  With u = 0, q3 moves at its start speed of 1 rad/s and reaches pi/2 at t = pi/2 - 1.3
    = 0.271 s, where the verification says so at once instead of creeping (DOP853 took up to 190 s
    to give 'Required step size is less than spacing between numbers')."""
    from eectl.errors import ComputationError
    from eectl.steering.simulation import simulate
    from eectl.store.results import Segment

    model = _ppr_q2_model()
    with pytest.raises(ComputationError, match=r"meets the singular set of \(5\) at t = 0\.2\d* s"):
        simulate(model, (0.0, 0.0, 1.3), (0.0, 0.0, 1.0), [Segment(0.0, 2.0, (0.0, 0.0), 1)], 0.01)


def test_the_planners_budgets_count_model_evaluations_not_seconds(dynamics, monkeypatch):
    """issue 13: the shooting and crossing budgets are model evaluations (`budget.Budget`), so a plan is found or
    refused alike however busy the machine: the same work spends the same effort, and a clock
    that jumps by a minute per read changes nothing."""
    import time

    m = _model(dynamics, "prr", (0,))
    q, dq = np.full(3, 0.3), np.full(3, 0.1)
    before = m.budget.spent
    m.at(q, dq, (0.5, -0.5))
    m.reduced(np.full((3, 40), 0.3), np.full((3, 40), 0.1))
    assert m.budget.spent - before == pytest.approx(AT + DET_AT + CALL + 40 * POINT)

    # the all-general 3R (tests/data), its cycle-coast-cycle search left out, shoots until its
    # budget is spent: the same effort however the wall clock runs (a budget in seconds would stop
    # at the first read of a jumping clock)
    from eectl.steering import coasts

    monkeypatch.setattr(coasts, "meet", lambda *args: None)

    robot = load_robot(ROOT / "tests" / "data" / "robots" / "rrr_horizontal.toml")
    lin = linearize(derive(robot), (2,))
    general = NumericModel.build(lin, classify(lin).form, robot.ranges)
    start = State(np.array([0.1, 0.9, -0.7]), np.zeros(3))

    def spent():
        at = general.budget.spent
        with general.budget.shooting(2_000), pytest.raises(UnreachableGoalError, match="2,000 model evaluations"):
            plan(general, Task(start, [0.3, 0.5, -0.4], 8.0, [1.0, 1.0], [1.0, 1.0]))
        return general.budget.spent - at

    quiet = spent()
    clock = iter(range(0, 10**9, 60))
    monkeypatch.setattr(time, "monotonic", lambda: float(next(clock)))
    assert spent() == pytest.approx(quiet, rel=1e-12) and quiet > 2_000


def test_shooting_with_the_batched_jacobian_recovers_a_known_cycle(monkeypatch):
    """PRR, q_b = q1 (triangular): the target is the end of a known cycle U = (0.4, -0.3);
    solve_shooting, whose Jacobian comes from one batched evaluation of three cycles, finds a
    cycle that ends there (not necessarily that one: the equations have several roots), the same
    as with scipy's own '2-point' Jacobian (the same steps: `forward_steps`), with fewer
    evaluations of the model."""
    from scipy.optimize import least_squares

    from eectl.steering import constants, solve

    model = _prr_q1()
    state = State(np.array([0.1, 0.3, 0.6]), np.array([0.05, 0.0, 0.0]))
    delta, U_max, known = 2.0, np.array([1.0, 1.0]), (0.4, -0.3)
    end = propagate(model, state, cycle_pieces(delta, known))
    target = (end.q[0], end.dq[0])

    def solved():
        before = model.budget.spent
        return solve.solve_shooting(model, state, delta, U_max, target), model.budget.spent - before

    batched, spent = solved()
    reached = propagate(model, state, cycle_pieces(delta, batched))
    assert abs(reached.q[0] - target[0]) <= constants.PLAN_TOL and abs(reached.dq[0] - target[1]) <= constants.PLAN_TOL
    assert np.all(np.abs(batched) <= U_max)
    monkeypatch.setattr(solve, "least_squares", lambda fun, x0, jac, **kw: least_squares(fun, x0, jac="2-point", **kw))
    by_scipy, spent_by_scipy = solved()
    assert by_scipy == pytest.approx(batched, abs=1e-12)
    assert spent < spent_by_scipy
    steps = solve.forward_steps([0.0, -0.5, 1.0], np.array([1.0, 1.0, 1.0]))
    eps = np.sqrt(np.finfo(float).eps)
    assert steps == pytest.approx([eps, -eps, -eps])  # + at 0, the sign of x, reversed at the bound


def test_clear_many_is_clear_one_cycle_at_a_time():
    """clear_many (the cycles' q_a paths in one evaluation of det (5)) says what `path_margin`
    says of each cycle, rectangles and skewed cycles mixed, on the PRR with q_b = q1 near its
    singular set (some cycles cross it, some keep clear)."""
    from eectl.steering import constants, plan
    from eectl.steering.cycle import qa_samples, qa_samples_many

    model = _prr_q1()
    state = State(np.array([0.0, -1.7, -0.4]), np.array([0.0, 0.02, -0.01]))
    Us = [(u1, u2) for u1 in (-1.0, 0.0, 0.5) for u2 in (-1.0, -0.25, 0.5, 1.0)] + [(0.5, -1.0, 0.5), (-1.0, 1.0, 0.5)]
    one_at_a_time = [
        plan.path_margin(model, state, [plan.Segment(t0, t1, tuple(u), 2) for t0, t1, u in cycle_pieces(1.5, U)])
        > constants.CLEARANCE
        for U in Us
    ]
    assert plan.clear_many(model, state, 1.5, Us) == one_at_a_time
    assert any(one_at_a_time) and not all(one_at_a_time)
    pieces = [cycle_pieces(1.5, U) for U in Us[:4]]
    batched = qa_samples_many(state.q[1:], state.dq[1:], pieces)
    assert all(np.array_equal(batched[v], qa_samples(state.q[1:], state.dq[1:], p)) for v, p in enumerate(pieces))


# ---------------------------------------------------------------------------- general form: cycle, coast, cycle


def _rrr(passive):
    robot = load_robot(ROOT / "tests" / "data" / "robots" / "rrr_horizontal.toml")
    lin = linearize(derive(robot), passive)
    return NumericModel.build(lin, classify(lin).form, robot.ranges)


def test_a_way_around_the_points_where_every_partitions_det_vanishes():
    """switching._around on the 3R: the straight way from (q2, q3) = (1.2, -2.6) to (-0.6, 1.2) passes
    within 0.011 of (0, 0), where J loses rank, and no sequence of partitions covers it at any of
    LEG_CLEARANCES.  The polygon around keeps twice the clearance on every side (as sampled there;
    1.9 times, sampled ten times finer), ends at the start and the goal (q1 moved in proportion),
    and is covered (`_legs_along`)."""
    from eectl.steering import constants, switching

    models = {(i,): _rrr((i,)) for i in range(3)}
    q0, q1 = np.array([0.5, 1.2, -2.6]), np.array([-0.3, -0.6, 1.2])
    for clearance in constants.LEG_CLEARANCES:
        with pytest.raises(UnreachableGoalError):
            switching._legs_along(models, [q0, q1], None, clearance, False)
    clearance = constants.LEG_CLEARANCES[0]
    corners = switching._around(models, q0, q1, clearance)
    assert len(corners) >= 3
    assert np.array_equal(corners[0], q0) and np.array_equal(corners[-1], q1)
    for a, b in zip(corners, corners[1:]):
        for samples, keeps in ((101, 2 * clearance), (1001, 1.9 * clearance)):  # as _around samples, and finer
            side = a[:, None] + np.linspace(0.0, 1.0, samples) * (b - a)[:, None]
            assert np.max([np.abs(m.det(side)) for m in models.values()], axis=0).min() > keeps
        assert np.all(np.diff(side[0]) <= 0)  # q1 goes from 0.5 to -0.3 in proportion
    legs, last = switching._legs_along(models, corners, None, clearance, False)
    assert legs and last in models


def test_the_searchs_batched_flow_follows_the_accurate_integration_both_ways():
    """meeting.flow_many (fixed-step Runge-Kutta, every cycle at once) against propagate (DOP853,
    one cycle at a time) on the 3R, q_b = q1 (general form): the ends agree to 1e-6, and the flow
    run backward from those ends comes back to the start; a cycle across the singular set of (5)
    gets margin 0."""
    from eectl.steering.meeting import flow_many

    m = _rrr((0,))
    start = State(np.array([0.3, 0.7, -0.5]), np.array([0.15, 0.0, 0.0]))
    shapes = [(0.25, 0.5), (-0.5, 0.25, 0.5), (0.0, -1.0)]
    variants = [cycle_pieces(2.0, U) for U in shapes]
    q, dq, margin = flow_many(m, start, variants)
    for k, pieces in enumerate(variants):
        end = propagate(m, start, pieces)
        assert np.abs(q[:, k] - end.q).max() < 1e-6 and np.abs(dq[:, k] - end.dq).max() < 1e-6
        assert margin[k] > 1e-3
        back = flow_many(m, State(end.q, end.dq), [pieces], backward=True)
        assert np.abs(back[0][:, 0] - start.q).max() < 1e-6 and np.abs(back[1][:, 0] - start.dq).max() < 1e-6
    # with q_b = q3, det (5) is -sin(q2)/6: a cycle taking q2 from 0.3 down by 1 crosses q2 = 0
    crossing = flow_many(_rrr((2,)), State(np.array([0.0, 0.3, 0.0]), np.zeros(3)), [cycle_pieces(2.0, (0.0, -1.0))])
    assert crossing[2][0] == 0.0


def test_the_general_forms_move_from_rest_to_rest_is_a_cycle_a_coast_and_a_cycle():
    """meeting.meet on the 3R, q_b = q1, from rest: (A, tau, B) whose accurate integration ends at
    the goal at rest within the plan's tolerance, both cycles clear of the singular set; q1'
    changes one way under nearly every cycle from rest here, so B starts from the speed the coast
    leaves (not from rest)."""
    from eectl.steering.meeting import meet
    from eectl.steering.plan import cycle_clear

    m = _rrr((0,))
    start = State(np.array([0.3, 0.7, -0.5]), np.zeros(3))
    for goal in (0.6, -1.2):
        first, tau, last = meet(m, start, goal, 2.0, (1.0, 1.0), PLAN_TOL, CLEARANCE)
        assert first is not None and tau > 0 and all(abs(x) <= 1.0 for x in first[:2] + last[:2])
        moving = propagate(m, start, cycle_pieces(2.0, first))
        coasted = propagate(m, moving, [(0.0, tau, (0.0, 0.0))])
        end = propagate(m, coasted, cycle_pieces(2.0, last))
        assert abs(end.q[0] - goal) <= PLAN_TOL and abs(end.dq[0]) <= PLAN_TOL
        assert np.allclose(end.q[1:], start.q[1:], atol=1e-12) and np.allclose(end.dq[1:], 0.0, atol=1e-12)
        assert abs(coasted.dq[0]) > 1e-3  # the last cycle brakes a real speed
        assert cycle_clear(m, start, 2.0, first) and cycle_clear(m, coasted, 2.0, last)


def test_a_general_forms_coast_and_last_cycle_are_solved_again_from_a_perturbed_speed():
    """The verification's refinement (`coast_again`) in the general form: from the coast's start
    with q1' off by 1e-6 (what the full model's state can differ by), Newton's method from the old
    coast length and last cycle (`meeting.again`) lands on the goal at rest again."""
    from eectl.steering.coasts import coast_again
    from eectl.steering.meeting import meet
    from eectl.steering.plan import Coast

    m = _rrr((0,))
    start = State(np.array([0.3, 0.7, -0.5]), np.zeros(3))
    first, tau, last = meet(m, start, 0.6, 2.0, (1.0, 1.0), PLAN_TOL, CLEARANCE)
    moving = propagate(m, start, cycle_pieces(2.0, first))
    off = State(moving.q, moving.dq + np.array([1e-6, 0.0, 0.0]))
    coast, stop = coast_again(m, off, 0.6, 2.0, np.ones(2), last, tau)
    assert isinstance(coast, Coast) and abs(coast.duration - tau) < 1e-3 and coast.duration != tau
    end = propagate(m, propagate(m, off, [(0.0, coast.duration, (0.0, 0.0))]), cycle_pieces(2.0, stop))
    assert abs(end.q[0] - 0.6) <= PLAN_TOL and abs(end.dq[0]) <= PLAN_TOL


def test_a_drift_that_blows_up_is_named_with_how_far_the_singular_set_is():
    """The 3R with q_b = q1: (9)'s drift grows with q1'^2, so along a straight rest-to-rest move of
    (q2, q3) from (0.12, 1.67) to (-2.19, 2.72), clear of the singular set (normalized |det (5)| >=
    0.25), q1' grows without bound in finite time.  The reason names that and the |det (5)| where
    the solver stopped (not DOP853's 'Required step size is less than spacing between numbers')."""
    from eectl.steering.cycle import IntegrationError
    from eectl.steering.phase1 import straight_gains
    from eectl.steering.plan import path_margin
    from eectl.store.results import Segment

    m = _rrr((0,))
    start, goal = np.array([-0.9085, 0.12, 1.6666]), np.array([2.5709, -2.1924, 2.7233])
    pieces = phase1_pieces(start[1:], np.zeros(2), goal[1:], straight_gains(start[1:], goal[1:], [1.0, 1.0]))
    assert path_margin(m, State(start, np.zeros(3)), [Segment(t0, t1, u, 1) for t0, t1, u in pieces]) > 0.25
    with pytest.raises(IntegrationError) as info:
        propagate(m, State(start, np.zeros(3)), pieces)
    message = str(info.value)
    assert message.startswith("q_b' grows without bound (q_b' = -")
    speed, near = (float(x) for x in re.search(r"q_b' = (\S+) after .* is (\S+)\)$", message).groups())
    assert -speed > BLOW_UP and near > 0.25


# ---------------------------------------------------------------------------- steering under gravity

SLOPED = ROOT / "tests" / "data" / "robots" / "ppr_sloped_vertical.toml"
#: The sloped PPR's equilibria (the file's comment): 3 cos(0.2) cos q3 = 2 sin(0.2) sin q3.
Q3_EQUILIBRIA = tuple(math.atan2(3 * math.cos(0.2), 2 * math.sin(0.2)) - k * math.pi for k in (0, 1))


def _chooser(tmp_path):
    """The sloped PPR without [steer].passive: eectl chooses the partition."""
    path = tmp_path / "ppr_sloped_vertical.toml"
    path.write_text("".join(x for x in SLOPED.read_text().splitlines(keepends=True) if not x.startswith("passive")))
    return path


@pytest.mark.parametrize("passive", [("q1",), ("q2",), None], ids=["q1", "q2", "chosen"])
@pytest.mark.parametrize(
    "start,goal",
    [
        ((0.3, -0.2, Q3_EQUILIBRIA[0]), (-0.2, 0.4, Q3_EQUILIBRIA[0])),  # the file's task
        ((0.5, 0.3, Q3_EQUILIBRIA[1]), (-0.4, -0.6, Q3_EQUILIBRIA[1])),  # the other equilibrium of the rod
        # bench_coverage's seed 20261216: a move of q_b by about 1e-3 after phase 1 (cycles of |U2| ~ 1e-5)
        ((0.0822, 0.6356, Q3_EQUILIBRIA[1]), (0.0441, 0.1591, Q3_EQUILIBRIA[1])),
    ],
    ids=["file", "hanging", "short"],
)
def test_plans_between_equilibria_of_a_vertical_ppr_under_gravity(tmp_path, passive, start, goal):
    """issue 32: both triangular partitions of a vertical PPR with a sloped slider (f~ = f~(q3) != 0,
    gravity) and eectl's choice plan a rest-to-rest move between equilibria, verified on the full
    model (3); they gave up after the shooting's budget (given) or ran into the time limit (chosen).
    The drift is in the cycles' quadratures; at the goal's q_a, an equilibrium, the coast keeps its
    speed, and the cycles that fit the move are small (|U2| from 1/500 to 1e-5 of its bound)."""
    path = SLOPED if passive else _chooser(tmp_path)
    doc, _ = _verified(path, start=start, goal=goal, passive=passive)
    assert doc["form"] == "triangular" and doc["passive"] in (["q1"], ["q2"])
    assert doc["passive"] == list(passive or doc["passive"])
    assert doc["final_state"]["q"] == pytest.approx(goal, abs=1e-9)
    assert max(abs(c["U"][1]) for c in doc["cycles"]) < 1 / 64  # cycles finer than the default grid's 1/8


def test_the_cycles_quadratures_converge_near_an_equilibrium(dynamics):
    """Near an equilibrium f~ cancels to about zero but keeps the rounding of its terms (of the size
    of gravity, ~1e-16): the batched rule and its halves agree to that, instead of every piece being
    halved ten times (a cycle moving q3 of the sloped PPR by 1e-3 took 0.1 s, now 1 ms)."""
    from eectl.steering.cycle import propagate_many

    robot = load_robot(SLOPED)
    lin = linearize(derive(robot), (0,))
    model = NumericModel.build(lin, classify(lin).form, robot.ranges)
    state = State(np.array([0.35, 0.4, Q3_EQUILIBRIA[0]]), np.zeros(3))
    variants = [cycle_pieces(2.0, (U1, U2)) for U1 in (-1.0, 0.0, 1.0) for U2 in (0.01, 0.001)]
    ends = propagate_many(model, state, variants)
    assert all(end is not None for end in ends)  # all were None: the adaptive rule followed
    for pieces, end in zip(variants, ends):  # against the adaptive rule on (9) itself
        q, dq = state.q.copy(), state.dq.copy()
        for t0, t1, u in pieces:
            y = solve_ivp(
                lambda t, y, u=u, q=q, dq=dq: [y[1], _q1dd(model, *_along(q, dq, u, t, y), u)],
                (0.0, t1 - t0),
                [q[0], dq[0]],
                rtol=1e-12,
                atol=1e-14,
            ).y[:, -1]
            q, dq = _along(q, dq, u, t1 - t0, y)
        assert end.q[0] == pytest.approx(q[0], abs=1e-10) and end.dq[0] == pytest.approx(dq[0], abs=1e-10)


def _q1dd(model, q, dq, u):
    """q1'' = f~ + G~ u of (9) at one state."""
    f, G = model.reduced(q, dq)
    return float(f[0] + np.reshape(G, (1, 2))[0] @ np.array(u))


def _along(q, dq, u, t, y):
    """(q, q') at time t of a piece of constant u = (q2'', q3'') from (q, q'), with (q1, q1') = y."""
    q, dq = q.copy(), dq.copy()
    q[1:], dq[1:] = q[1:] + dq[1:] * t + 0.5 * np.array(u) * t * t, dq[1:] + np.array(u) * t
    q[0], dq[0] = y
    return q, dq


def test_eectl_choosing_gives_every_partition_a_share_of_the_search(tmp_path, monkeypatch, budgets):
    """issue 32 (c): with phase 2 as before this change (no finer cycles), the sloped PPR's task
    is planned by no partition; eectl choosing spent 1.35 million model evaluations (174 s) on it,
    most in the general form q_b = q3 after the triangular ones had failed. Under a budget of
    60,000 shared by weight, the search stops within it, and every candidate is tried and named."""
    from eectl.steering import choice, shares

    monkeypatch.setattr(shares, "CHOICE_BUDGET", 60_000)
    monkeypatch.setattr(choice, "gravity_plan", plan)
    with pytest.raises(UnreachableGoalError) as refusal:
        cached_steer(_chooser(tmp_path), start=(0.3, -0.2, Q3_EQUILIBRIA[0]), use_cache=False)
    (budget,) = budgets
    assert budget.spent <= 1.01 * 60_000  # and the equilibrium checks and the weights, before it
    message = str(refusal.value)
    assert all(f"q_b = ({x})" in message for x in ("q1", "q2", "q3")), message
    assert "share of the search" in message
