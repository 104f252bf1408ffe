"""A plan with phase 2 at the goal's q_a: phase 1's route, then the cycles a phase-2 strategy
gives, assembled into a `plan.Plan` (segments, cycles, the predicted end state, the margin)."""

from __future__ import annotations

import numpy as np

from eectl.steering.cycle import cycle_duration, cycle_pieces, propagate
from eectl.steering.plan import Coast, Plan, Task, at_rest, path_margin, timed
from eectl.steering.route import phase1_route
from eectl.store.results import Cycle, Segment


def here_plan(model, task: Task, phase2) -> Plan:
    """`planner.plan` with phase 2 at the goal's q_a: ``phase2`` (state after phase 1, q_b's goal,
    delta, U_max) -> the amplitudes of the cycles and coasts (`plan.Coast`, `plan.Short`)."""
    b, start, goal_q, cycle_time = list(model.passive), task.start, task.goal, task.cycle_time
    p1 = phase1_route(model, start, goal_q, task.phase1_gain)
    segments = [Segment(t0, t1, tuple(u), 1) for t0, t1, u in p1]
    T1 = p1[-1][1] if p1 else 0.0
    after1 = at_rest(model, propagate(model, start, p1), goal_q)
    U_max = np.asarray(task.max_accel, dtype=float)
    amplitudes = phase2(after1, goal_q[b][0], cycle_time / 4, U_max)
    cycles, state, t = [], after1, T1
    for U in amplitudes:
        if isinstance(U, Coast):  # u = 0: q_a rests, q_b moves at constant velocity
            if U.duration <= 0:
                continue
            state = propagate(model, state, [(0.0, U.duration, (0.0, 0.0))])
            segments.append(Segment(t, t + U.duration, (0.0, 0.0), 2))
            t += U.duration
            continue
        delta, U = timed(U, cycle_time / 4)
        end = propagate(model, state, cycle_pieces(delta, U))
        duration = cycle_duration(delta, U)
        cycles.append(
            Cycle(
                t,
                duration,
                (float(U[0]), float(U[1])),
                position_change=float(end.q[b][0] - state.q[b][0]),
                velocity_change=float(end.dq[b][0] - state.dq[b][0]),
                skew=float(U[2]) if len(U) > 2 else 1.0,
            )
        )
        segments += [Segment(t + t0, t + t1, tuple(float(x) for x in u), 2) for t0, t1, u in cycle_pieces(delta, U)]
        state, t = end, t + duration
    return Plan(tuple(segments), tuple(cycles), T1, t, after1, state, path_margin(model, start, segments))
