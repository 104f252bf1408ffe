"""Phase 2 in the sequential form from a moving start: j cycles (U1 = 0) share the velocity
change that stops q_b, then a rest-to-rest move (`braking_plans`), within STOP_SEARCH evaluations."""

from __future__ import annotations

import numpy as np

from eectl.steering.budget import BudgetSpent
from eectl.steering.coasts import caplygin_coast
from eectl.steering.constants import PLAN_TOL, STOP_SEARCH
from eectl.steering.cycle import cycle_pieces, propagate
from eectl.steering.solve import root_of, velocity_root


def braking_plans(model, state, p_goal, delta, U_max, js, max_cycles):
    """The first of `_stop_then_move`'s plans for j in ``js`` within STOP_SEARCH model evaluations
    (of what is left of the shooting budget), or None."""
    with model.budget.capped(STOP_SEARCH):
        try:
            return next(
                filter(None, (_stop_then_move(model, state, p_goal, delta, U_max, j, max_cycles) for j in js)), None
            )
        except BudgetSpent:
            return None


def _stop_then_move(model, state, p_goal, delta, U_max, j, max_cycles):
    """j cycles (U1 = 0) that share the velocity change -q_b', then a rest-to-rest move."""
    b = model.passive[0]
    v0 = state.dq[b]
    out = []
    for i in range(1, j + 1):
        model.budget.check_shooting()  # `braking_plans`' budget
        U2 = velocity_root(model, state, delta, U_max, v0 * (1 - i / j), U1=0.0)
        if U2 is None:
            return None
        out.append((0.0, U2))
        state = propagate(model, state, cycle_pieces(delta, (0.0, U2)))
    if abs(state.q[b] - p_goal) <= PLAN_TOL:
        return out
    for k in range(2, max_cycles - j + 1):
        rest = _rest_to_rest(model, state, p_goal, delta, U_max, k)
        if rest is not None:
            return out + rest
    coast = caplygin_coast(
        model, state, p_goal, delta, U_max
    )  # after the plans of whole cycles, which it does not change
    return out + coast if coast is not None else None


def _rest_to_rest(model, state, p_goal, delta, U_max, k):
    """q_b' = 0 at the start: a cycle gives velocity w, k - 2 cycles coast, a cycle removes w.

    With U1 = 0 in both end cycles, the final q_b is a function of the first
    cycle's U2 alone; its root is found by bracketing.
    """
    if k < 2:
        return None
    b = model.passive[0]

    def run(U2):
        model.budget.check_shooting()  # `braking_plans`' budget
        first = (0.0, U2)
        s = propagate(model, state, cycle_pieces(delta, first))
        for _ in range(k - 2):
            s = propagate(model, s, cycle_pieces(delta, (0.0, 0.0)))
        last = velocity_root(model, s, delta, U_max, 0.0, U1=0.0)
        if last is None:
            return None, None
        end = propagate(model, s, cycle_pieces(delta, (0.0, last)))
        return [first] + [(0.0, 0.0)] * (k - 2) + [(0.0, last)], end.q[b] - p_goal

    grid = np.linspace(-U_max[1], U_max[1], 17)
    values = [run(U2)[1] for U2 in grid]
    roots = []
    for x0, x1, f0, f1 in zip(grid, grid[1:], values, values[1:]):
        if f0 is not None and f1 is not None and np.sign(f0) != np.sign(f1) and f0 != 0:
            roots.append(root_of(lambda x: run(x)[1], x0, x1))
    for U2 in sorted((r for r in roots if r is not None), key=abs):
        amplitudes, error = run(U2)
        if amplitudes is not None and abs(error) <= PLAN_TOL and abs(U2) > 0:
            return amplitudes
    return None
