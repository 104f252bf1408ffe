"""Phase 2 with coasts: a cycle gives q_b a speed, q_b coasts (u = 0), a cycle stops it.

In the triangular and Caplygin forms a cycle's effect does not depend on (q_b, q_b'), so one
table of cycles (`cycle_effects`) serves the whole plan and the coast's length comes out in closed
form (`coast_plan`, `caplygin_coast`); in the general form the cycle, coast and cycle are found
by `meeting.meet` (`met`)."""

from __future__ import annotations

import itertools

import numpy as np

from eectl.errors import UnreachableGoalError
from eectl.steering.constants import (
    CLEARANCE,
    COAST_CANDIDATES,
    EDGE_CLEARANCE,
    EDGE_STEPS,
    PLAN_TOL,
    SHORTER,
    SKEWS,
    STOPS_PER_SPEED,
)
from eectl.steering.cycle import State, amplitudes, cycle_duration, cycle_pieces, propagate
from eectl.steering.meeting import NoCrossing, again, meet
from eectl.steering.plan import Coast, Short, clear_many, cycle_clear, ends_many, timed
from eectl.steering.solve import root_of, velocity_root


def caplygin_coast(model, state, p_goal, delta, U_max):
    """From rest in the Caplygin form: a cycle gives q_b' = w, a coast of free length tau, a
    cycle removes w.  With f~ = 0 and G~(q_a), what a cycle does to q_b does not depend on q_b,
    so the coast shifts the end by exactly w tau and tau comes out in closed form: no cap on the
    number of cycles turns a reachable move into a failure.  Of the amplitudes tried (a grid of
    the box |U| <= U_max, halving to 1/32), the largest |w| of the right sign whose cycles keep off
    the singular set of (5) and whose move does not overshoot is taken."""
    b = model.passive[0]
    distance = p_goal - state.q[b]
    if not model.caplygin or abs(state.dq[b]) > PLAN_TOL or abs(distance) <= PLAN_TOL:
        return None
    levels = [sign * 2.0**-i for i in range(6) for sign in (1.0, -1.0)]
    firsts = [(x * U_max[0], y * U_max[1]) for x in [0.0, *levels[:4]] for y in levels]
    moving = dict(zip(firsts, ends_many(model, state, [cycle_pieces(delta, U) for U in firsts])))
    for first in sorted(firsts, key=lambda U: (-abs(moving[U].dq[b]), abs(U[0]))):
        w = moving[first].dq[b]
        if abs(w) <= PLAN_TOL or np.sign(w) != np.sign(distance) or not cycle_clear(model, state, delta, first):
            continue
        for U1 in (first[0], -first[0], 0.0):
            U2 = velocity_root(model, moving[first], delta, U_max, 0.0, U1=U1)
            if U2 is None or not cycle_clear(model, moving[first], delta, (U1, U2)):
                continue
            end = propagate(model, moving[first], cycle_pieces(delta, (U1, U2)))
            tau = (p_goal - end.q[b]) / w
            if tau >= 0 and abs(end.dq[b]) <= PLAN_TOL:
                return [first, Coast(float(tau)), (U1, U2)]
    return None


def cycle_effects(model, state, delta, U_max, levels=None):
    """(rest, table): ``state`` with q_b' = 0, and (U, change of q_b', change of q_b) of a grid of
    cycles from it that keep off the singular set of (5) (`cycle_clear`), U2 on ``levels`` (fractions).

    In the triangular and Caplygin forms a cycle's effect does not depend on (q_b, q_b'), apart
    from q_b' times its duration in q_b, so one table serves every cycle of the plan at this q_a.
    The grid is U1 x U2 (17 levels by default) for both SKEWS; on each grid line where it meets the singular set, the
    last point before it clear by EDGE_CLEARANCE is added (EDGE_STEPS bisections): G~ is large
    there, and narrow windows of U2 change q_b' in the sign the rest of the grid may lack.  Sorted
    by (skew, U1, U2).
    """
    b = model.passive[0]
    rest = State(state.q, np.where(np.arange(model.n) == b, 0.0, state.dq))
    U1s = np.array([0.0, 1.0, -1.0, 0.5, -0.5, 0.25, -0.25, 0.125, -0.125]) * U_max[0]
    U2s = (np.linspace(-1.0, 1.0, 17) if levels is None else np.asarray(levels)) * U_max[1]
    table = []
    for skew in SKEWS:
        grid = [amplitudes(u1, u2, skew) for u1 in U1s for u2 in U2s]
        ok = clear_many(model, rest, delta, grid)
        far = np.reshape(clear_many(model, rest, delta, grid, EDGE_CLEARANCE), (len(U1s), len(U2s)))
        edges = [  # [U1, U2 clear by EDGE_CLEARANCE, U2 not]
            [u1, U2s[j], U2s[j + 1]] if far[i, j] else [u1, U2s[j + 1], U2s[j]]
            for i, u1 in enumerate(U1s)
            for j in range(len(U2s) - 1)
            if far[i, j] != far[i, j + 1]
        ]
        for _ in range(EDGE_STEPS if edges else 0):
            middles = [amplitudes(u1, (x + y) / 2, skew) for u1, x, y in edges]
            for edge, clear in zip(edges, clear_many(model, rest, delta, middles, EDGE_CLEARANCE)):
                edge[1 if clear else 2] = (edge[1] + edge[2]) / 2
        variants = [U for U, clear in zip(grid, ok) if clear] + [amplitudes(u1, float(x), skew) for u1, x, _ in edges]
        ends = ends_many(model, rest, [cycle_pieces(delta, U) for U in variants]) if variants else []
        table += [(U, e.dq[b], e.q[b] - rest.q[b]) for U, e in zip(variants, ends) if np.isfinite(e.dq[b])]
    return rest, sorted(table, key=lambda x: (-(x[0][2] if len(x[0]) > 2 else 1.0), x[0][0], x[0][1]))


def coast_plan(model, state, p_goal, delta, U_max, max_cycles=12, effects=None):
    """Triangular and Caplygin forms, q_a at rest: a cycle (or none) takes q_b' to a speed w toward
    the goal, q_b coasts at w for a free time tau (u = 0: f~(q_a, 0) = 0), a cycle removes w.
    When one cycle cannot turn a speed away from the goal round, the same cycle is run several
    times (up to ``max_cycles`` in all; each adds the same change to q_b').

    Every cycle's effect is that of `cycle_effects`, so tau comes out in closed form and only the
    last cycle's velocity equation is solved (Brent, between neighbours of the grid).  Rectangles
    and skewed cycles are both tried: where a rectangle changes q_b' one way only, the skewed
    cycle gives the other sign.  None when no pair of the grid, clear of the singular set of (5),
    does it.  ``effects``: `cycle_effects` at this q_a, if computed already.
    """
    b = model.passive[0]
    p0, v0 = state.q[b], state.dq[b]
    rest, table = effects or cycle_effects(model, state, delta, U_max)
    brackets = grid_brackets(model, rest, delta, table)
    speeds = [(None, 1, v0, 0.0)]  # (first cycle, times run, q_b' then, q_b's move meanwhile); None: no cycle
    for first, dv, dp in table:
        T = cycle_duration(delta, first)
        for j in range(1, max_cycles - 1):  # the same cycle j times: q_b' changes by j dv
            speeds.append((first, j, v0 + j * dv, j * v0 * T + dv * T * j * (j - 1) / 2 + j * dp))
            if np.sign(v0 + j * dv) != np.sign(v0):  # turned round: one stopping cycle can take it
                break
    ahead = lambda x: np.sign(x[2]) == np.sign(p_goal - p0 - x[3])  # noqa: E731

    def duration(x):  # the cycles before the coast and the coast, roughly (the last cycle aside)
        first, j, w, moved = x
        return (0.0 if first is None else j * cycle_duration(delta, first)) + (p_goal - p0 - moved) / w

    ends = np.array([k[3:] for k in brackets]).reshape(-1, 2)  # the changes of q_b' at each bracket's ends

    def stops(w):  # which pairs of neighbours on a grid line bracket the stopping cycle's change -w
        return (ends[:, 0] + w) * (ends[:, 1] + w) <= 0

    # the shortest maneuvers first, of the speeds a stopping cycle can remove: a speed away from the
    # goal is braked by the cycles that turn it round fastest, not by one that leaves a crawl back
    # over the distance braking took
    speeds = sorted((x for x in speeds if abs(x[2]) > 1e-9 and ahead(x) and stops(x[2]).any()), key=duration)
    for first, j, w, moved in speeds[: 2 * COAST_CANDIDATES]:
        for key, x0, x1, _, _ in itertools.islice(itertools.compress(brackets, stops(w)), STOPS_PER_SPEED):
            last = last_cycle(model, rest, delta, key, x0, x1, -w)
            if last is None:
                continue
            dv2, dp2 = cycle_effect(model, rest, delta, last)
            tau = (p_goal - p0 - moved - w * cycle_duration(delta, last) - dp2) / w
            if tau >= 0 and abs(w + dv2) <= PLAN_TOL:
                return ([] if first is None else [first] * j) + [Coast(float(tau)), last]
    return None


def met(model, state, p_goal, delta, U_max):
    """The general form's cycle, coast and cycle (`meeting.meet`) as amplitudes, with the given
    delta or the first of the SHORTER ones that plans; None if none does.  The shorter ones only
    where the given one's search found crossings that did not refine: after a search that found
    none, no shorter cycle's planned (the 3R's 40 tasks of bench_coverage: none of 23 such
    searches, 0.45 s each)."""
    for fraction in SHORTER:
        try:
            found = meet(model, state, p_goal, fraction * delta, U_max, PLAN_TOL, CLEARANCE)
        except NoCrossing:
            return None
        if found is not None:
            first, tau, last = found
            cycles = [U if fraction == 1.0 else Short(U, fraction * delta) for U in (first, last) if U is not None]
            return cycles[:-1] + [Coast(tau), cycles[-1]]
    return None


def coast_again(model, state, p_goal, delta, U_max, last, tau):
    """From a coast's start (q_a at rest, q_b' = w): the coast's length and its stopping cycle
    ``last`` solved again for this w (Brent on U2 within 0.1, 2 or 10 % of U_max on either side
    of ``last``'s; in the general form, Newton's method from the coast's old length ``tau`` and
    ``last``, `meeting.again`), as amplitudes [Coast, cycle]; UnreachableGoalError if that fails."""
    if not model.quadrature:
        own, U = timed(last, delta)
        found = again(model, state, p_goal, own, U_max, U, tau, PLAN_TOL)
        if found is None:
            raise UnreachableGoalError("the coast's stopping cycle could not be solved again")
        return [Coast(found[0]), Short(found[1], own) if isinstance(last, Short) else found[1]]
    b = model.passive[0]
    w = state.dq[b]
    rest = State(state.q, np.where(np.arange(model.n) == b, 0.0, state.dq))
    skew = last[2] if len(last) > 2 else 1.0
    sides = itertools.product((1e-3, 2e-2, 0.1), (-1.0, 1.0)) if abs(w) > PLAN_TOL else ()
    for span, sign in sides:  # one side of the old root at a time: a pole can lie just across it
        ends = sorted((last[1], float(np.clip(last[1] + sign * span * U_max[1], -U_max[1], U_max[1]))))
        stop = last_cycle(model, rest, delta, (last[0], skew), *ends, -w)
        if stop is not None:
            dv, dp = cycle_effect(model, rest, delta, stop)
            tau = (p_goal - state.q[b] - w * cycle_duration(delta, stop) - dp) / w
            if tau >= 0 and abs(w + dv) <= PLAN_TOL:
                return [Coast(float(tau)), stop]
    raise UnreachableGoalError("the coast's stopping cycle could not be solved again")


def grid_brackets(model, rest, delta, table) -> list:
    """[((U1, skew), U2 below, U2 above, change of q_b' at each)]: neighbours on a grid line of
    `cycle_effects`' ``table``, not across the singular set of (5), the smallest cycles first."""
    lines = {}  # (U1, skew) -> [(U2, change of q_b')], U2 ascending (the table's order)
    for U, dv, _ in table:
        lines.setdefault((U[0], U[2] if len(U) > 2 else 1.0), []).append((U[1], dv))
    pairs = [(key, x0, x1, f0, f1) for key, pts in lines.items() for (x0, f0), (x1, f1) in zip(pts, pts[1:])]
    middles = [amplitudes(key[0], (x0 + x1) / 2, key[1]) for key, x0, x1, _, _ in pairs]
    return sorted(
        (pair for pair, clear in zip(pairs, clear_many(model, rest, delta, middles)) if clear),
        key=lambda k: abs(k[0][0]) + min(abs(k[1]), abs(k[2])),
    )


def cycle_effect(model, rest, delta, U):
    end = propagate(model, rest, cycle_pieces(delta, U))
    b = model.passive[0]
    return end.dq[b], end.q[b] - rest.q[b]


def last_cycle(model, rest, delta, key, x0, x1, target):
    """The cycle on the grid line ``key`` = (U1, skew) between U2 = x0 and x1 whose change of q_b'
    is ``target``, clear of the singular set; None if Brent's method finds none."""
    shape = lambda x: amplitudes(key[0], x, key[1])  # noqa: E731
    x = root_of(lambda x: cycle_effect(model, rest, delta, shape(x))[0] - target, x0, x1)
    if x is None or not cycle_clear(model, rest, delta, shape(float(x))):
        return None
    return shape(float(x))
