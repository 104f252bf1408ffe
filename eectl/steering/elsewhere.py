"""Phase 2 at another configuration q_a* (triangular and Caplygin forms), where the cycles at
the goal's q_a cannot plan the move: there every cycle may change q_b' one way only."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from eectl.errors import UnreachableGoalError
from eectl.steering.coasts import coast_plan, cycle_effect, cycle_effects, grid_brackets, last_cycle
from eectl.steering.constants import COMFORT, ELSEWHERE_POINTS, ELSEWHERE_TOL, ELSEWHERE_TRIES, PLAN_TOL
from eectl.steering.cycle import IntegrationError, State, propagate
from eectl.steering.here import here_plan
from eectl.steering.phase1 import phase1_pieces
from eectl.steering.plan import Plan, Task, path_margin
from eectl.steering.route import pieces_margin
from eectl.store.results import Segment


def elsewhere_plan(model, task: Task) -> Plan:
    """Triangular and Caplygin forms: phase 2 at another configuration q_a*, where the cycles at
    the goal's q_a cannot plan the move.  There every cycle may change q_b' one way: on a PRR's
    rectangle q1' changes by the integrals of k(q_a) q2'^2 over its q2 sides (f~ and G~ u1 both
    give such terms), of one sign where k is.

    Phase 1 takes q_a to q_a*; the cycles there take q_b to rest at p'; a launch cycle gives
    q_b' = -V; the bang-bang move of q_a from q_a* to the goal, which in these forms changes q_b'
    by V and q_b by P + q_b' T whatever q_b is (found once, from rest), ends at the goal at rest:
    p' = q_b^d - (the launch's move) + V T - P.  The q_a* are the points of a grid of the active
    ranges clear of the singular set of (5) by COMFORT, the nearest to the goal first, whose move to
    the goal keeps COMFORT too (near the singular set G~ throws q_b' far)."""
    a, b = list(model.active), model.passive[0]
    start, goal_q = task.start, task.goal
    if np.abs(model.reduced(goal_q, np.zeros(model.n))[0]).max() > ELSEWHERE_TOL:
        raise UnreachableGoalError("the goal is not an equilibrium of (9)")  # run_steer says why
    problem = UnreachableGoalError(
        f"from no configuration of q_a on the grid does the move to the goal keep {COMFORT:g} off the singular set "
        "of (5)"
    )
    for qa in _places(model, goal_q):
        model.budget.check_crossing()  # a crossing's plan after it shares its search's budget
        here = goal_q.copy()
        here[a] = qa
        rest = State(here, np.zeros(model.n))
        move = phase1_pieces(qa, np.zeros(len(a)), goal_q[a], task.phase1_gain)
        if not move or pieces_margin(model, rest, move) <= COMFORT:  # none: the goal's own q_a
            continue
        try:
            moved = propagate(model, rest, move)
            V, P, T = moved.dq[b], moved.q[b] - here[b], move[-1][1]

            def phase2(state, _, delta, U_max, V=V, P=P, T=T):  # after phase 1 (not before: it may fail)
                effects = cycle_effects(model, state, delta, U_max)
                launch = _launch(model, *effects, delta, -V)
                p = goal_q[b] - cycle_effect(model, effects[0], delta, launch)[1] + V * T - P
                found = coast_plan(model, state, p, delta, U_max, task.max_cycles - 1, effects)
                if found is None and not (abs(state.q[b] - p) <= PLAN_TOL and abs(state.dq[b]) <= PLAN_TOL):
                    raise UnreachableGoalError("no cycles at q_a* bring q_b to rest")
                return [*(found or []), launch]

            head = here_plan(model, replace(task, goal=here), phase2)
            end = propagate(model, head.predicted, move)
        except (UnreachableGoalError, IntegrationError) as error:
            problem = error
            continue
        if not np.hypot(end.q[b] - goal_q[b], end.dq[b]) <= ELSEWHERE_TOL:
            problem = UnreachableGoalError(f"the plan through q_a* = {np.round(qa, 6).tolist()} misses q_b's goal")
            continue
        t = head.total_time
        last = tuple(Segment(t + t0, t + t1, tuple(float(x) for x in u), 2) for t0, t1, u in move)
        segments = head.segments + last
        margin = path_margin(model, start, segments)
        return replace(head, segments=segments, total_time=t + T, predicted=end, margin=margin)
    raise UnreachableGoalError(
        f"nor with phase 2 at another configuration of q_a: {getattr(problem, 'template', problem)}"
    )


def _places(model, goal_q) -> list:
    """`elsewhere_plan`'s q_a*: the grid points clear by COMFORT, the nearest to the goal's q_a first."""
    a = list(model.active)
    axes = [np.linspace(*model.ranges[i], ELSEWHERE_POINTS) for i in a]
    points = np.stack([x.ravel() for x in np.meshgrid(*axes, indexing="ij")])
    q = np.repeat(goal_q[:, None], points.shape[1], axis=1)
    q[a] = points
    clear = np.abs(model.det(q)) > COMFORT
    order = np.argsort(np.linalg.norm(points - goal_q[a][:, None], axis=0), kind="stable")
    return [points[:, k] for k in order if clear[k]][:ELSEWHERE_TRIES]


def _launch(model, rest, table, delta, target):
    """A cycle from ``rest`` that changes q_b' by ``target`` (`last_cycle` on the brackets of
    `cycle_effects`' ``table``, the smallest cycles first); UnreachableGoalError if none does."""
    for key, x0, x1, f0, f1 in grid_brackets(model, rest, delta, table):
        if (f0 - target) * (f1 - target) <= 0:
            cycle = last_cycle(model, rest, delta, key, x0, x1, target)
            if cycle is not None:
                return cycle
    raise UnreachableGoalError(f"no cycle at q_a* changes q_b' by {target:.3g}")
