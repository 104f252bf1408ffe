"""The two-phase plan of Sect. 5: phase 1, then rectangular cycles solved for U*.

Each cycle i takes q_b from its state to targets (p_i, v_i) interpolated
between the state after phase 1 and the goal (q_b^d, 0).  For a Caplygin
model whose G~ does not depend on q_a1 (the PPR) the velocity change of a
cycle depends on U2 alone: U2* is a root of a scalar function (Fig. 4) and,
with U2* fixed, q_b after the cycle is affine in U1, so U1* follows exactly
(Sect. 6, steps 1-2).  Otherwise (drift, or G~ depending on q_a1) the map
eta: U -> (P_b, V_b) of Sect. 5 is inverted numerically by bounded least
squares on a shooting integration.  When one cycle cannot do it within
|U_i| <= U_max, k cycles share the change; when q_b' = 0 already, two cycles
with velocity changes of equal size and opposite sign (and coasting cycles
between them if needed) do it; a velocity too large for one cycle is first
removed by several cycles, then the rest-to-rest move follows.

Changing partition on the way is `switching.py`'s; crossing a singular set with another
partition's feedback, `crossing.py`'s (the budget of that search is here: the plans after a
crossing spend it too).
"""

from __future__ import annotations

import contextlib
import itertools
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import brentq, least_squares
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import breadth_first_order

from eectl.errors import UnreachableGoalError
from eectl.steering.budget import BudgetSpent
from eectl.steering.constants import (
    BRIEF_SEARCH,
    CLEARANCE,
    COAST_CANDIDATES,
    COMFORT,
    DETOUR_CLEARANCE,
    DETOUR_POINTS,
    EDGE_CLEARANCE,
    EDGE_STEPS,
    ELSEWHERE_POINTS,
    ELSEWHERE_TOL,
    ELSEWHERE_TRIES,
    HALVINGS,
    PLAN_TOL,
    SHORTER,
    SKEWS,
    SLOWER,
    STOP_SEARCH,
    STOPS_PER_SPEED,
)
from eectl.steering.cycle import (
    IntegrationError,
    State,
    amplitudes,
    cycle_duration,
    cycle_pieces,
    propagate,
    propagate_many,
    qa_samples,
    qa_samples_many,
)
from eectl.steering.meeting import NoCrossing, again, meet
from eectl.steering.model import NumericModel
from eectl.steering.phase1 import phase1_pieces, straight_gains
from eectl.store.results import Cycle


@dataclass(frozen=True)
class Segment:
    """A piece of constant auxiliary input u of (8) (in the order of the active coordinates).

    ``passive`` names the partition whose feedback (7) drives it when a plan switches partitions
    (`switching_plan`); None: the plan's one partition."""

    t0: float
    t1: float
    u: tuple[float, ...]
    phase: int
    passive: tuple[int, ...] | None = None


@dataclass(frozen=True)
class Plan:
    segments: tuple[Segment, ...]
    cycles: tuple[Cycle, ...]
    phase1_time: float
    total_time: float
    after_phase1: State
    predicted: State  # end state of the reduced model
    margin: float  # smallest |det (5)| / max |det (5)| along the planned path


def plan(
    model: NumericModel,
    start: State,
    goal_q,
    cycle_time: float,
    max_accel,
    phase1_gain,
    max_cycles: int = 12,
    phase2=None,
) -> Plan:
    """Plan phase 1 and the cycles of phase 2 for one partition (n - m = 1, m = 2); ``phase2``
    (state after phase 1, q_b's goal, delta, U_max) -> amplitudes, if given, instead of `_cycles`.
    In the triangular and Caplygin forms, where the cycles at the goal's q_a find no plan, phase
    2 at another configuration (`elsewhere_plan`)."""
    given = (model, start, goal_q, cycle_time, max_accel, phase1_gain, max_cycles)
    if phase2 is not None or not model.quadrature:
        return _here(*given, phase2)

    def stage(which):
        return lambda state, p_goal, delta, U_max: _cycles(model, state, p_goal, delta, U_max, max_cycles, which)

    try:
        return _here(*given, stage("closed"))
    except SeparatedRegions:
        raise
    except UnreachableGoalError as error:
        here = error
    try:
        return elsewhere_plan(*given)
    except BudgetSpent:
        raise
    except (UnreachableGoalError, IntegrationError) as error:
        elsewhere = getattr(error, "template", str(error))
    if not _sequential(model):  # the shooting at the goal's q_a last: dear, and seldom plans what they do not
        try:
            return _here(*given, stage("shooting"))
        except UnreachableGoalError as error:
            here = error
    raise UnreachableGoalError(f"{here.template}; {elsewhere}")


def _here(model, start, goal_q, cycle_time, max_accel, phase1_gain, max_cycles, phase2) -> Plan:
    """`plan` with phase 2 at the goal's q_a."""
    b = list(model.passive)
    goal_q = np.asarray(goal_q, dtype=float)
    p1 = phase1_route(model, start, goal_q, phase1_gain)
    segments = [Segment(t0, t1, tuple(u), 1) for t0, t1, u in p1]
    T1 = p1[-1][1] if p1 else 0.0
    after1 = at_rest(model, propagate(model, start, p1), goal_q)
    U_max = np.asarray(max_accel, dtype=float)
    if phase2 is None:
        amplitudes = _cycles(model, after1, goal_q[b][0], cycle_time / 4, U_max, max_cycles)
    else:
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


def phase1_route(model, start, goal_q, phase1_gain) -> list:
    """Phase 1's pieces: the bang-bang move of q_a to the goal; where it crosses the singular set
    of (5) or comes within CLEARANCE, the move on the segment (`straight_gains`: the coordinates
    arrive at once) if it keeps what a detour's legs keep, else a `detour` around the singular
    set.  Where the way comes within
    COMFORT (triangular and Caplygin forms, where q_b' after phase 1 is a quadrature), the moves
    and detours (keeping COMFORT) at the SLOWER gains are compared too: of those that leave the
    smallest q_b' (within 20 %), the shortest.  In the general form the moves at the SLOWER gains
    are always compared, and the moves on the segment: its drift makes every later cycle and coast
    dearer the faster q_b moves (a 3R's move of q1 by 0.3 at full gain threw q3' to 7.4 rad/s),
    and q_b' can blow up in finite time off the segment and not on it (from rest, slower gains
    only retime one path)."""
    a = list(model.active)
    gain = np.asarray(phase1_gain, dtype=float)
    straight = np.asarray(straight_gains(start.q[a], goal_q[a], gain))
    move = lambda gains: phase1_pieces(start.q[a], start.dq[a], goal_q[a], gains)  # noqa: E731
    p1, used, margin = bang_bang_move(model, start, goal_q, gain)
    if not p1:
        return p1
    if used is not gain and margin <= DETOUR_CLEARANCE / 2:  # the segment keeps less than a detour's legs
        p1, used = detour(model, start, goal_q, gain), None
        margin = pieces_margin(model, start, p1)
    near = margin < COMFORT
    if not near and model.quadrature:
        return p1
    candidates, around = [p1], None
    if near:
        with contextlib.suppress(UnreachableGoalError):
            around = _waypoints(model, start, goal_q, COMFORT)
    for scale in SLOWER:
        for gains in [scale * gain] + ([] if model.quadrature else [scale * straight]):
            if used is not None and np.array_equal(gains, used):
                continue
            pieces = move(gains)
            if pieces_margin(model, start, pieces) > CLEARANCE:
                candidates.append(pieces)
        if around is not None:
            with contextlib.suppress(UnreachableGoalError):
                candidates.append(_through(model, start, *around, scale * gain))
    return gentlest(model, start, candidates)[0]


def bang_bang_move(model, start, goal_q, gain) -> tuple:
    """(pieces, their gains, their margin) of the bang-bang move of q_a to the goal: the time-optimal
    one, or where it crosses the singular set of (5) or comes within CLEARANCE (checked before
    integrating along it), the one on the segment (`straight_gains`: the coordinates arrive at
    once)."""
    a = list(model.active)
    for gains in (gain, np.asarray(straight_gains(start.q[a], goal_q[a], gain))):
        pieces = phase1_pieces(start.q[a], start.dq[a], goal_q[a], gains)
        margin = pieces_margin(model, start, pieces)
        if margin > CLEARANCE:
            break
    return pieces, gains, margin


def gentlest(model, start, candidates) -> tuple:
    """(pieces, end state or None) of the moves ``candidates`` that leave the smallest |q_b'| (within
    20 %), the shortest of them; a move whose integration fails throws q_b' infinitely far."""
    b = model.passive[0]
    ends = []
    for pieces in candidates:
        try:
            ends.append(propagate(model, start, pieces))
        except IntegrationError:
            ends.append(None)
    thrown = [np.inf if end is None else abs(end.dq[b]) for end in ends]
    least = min(thrown)
    gentle = [(x, end) for x, end, v in zip(candidates, ends, thrown) if v <= 1.2 * least + 1e-9]
    return min(gentle, key=lambda x: x[0][-1][1])


def pieces_margin(model, start, pieces) -> float:
    """`path_margin` of phase 1's ``pieces`` (t0, t1, u) from ``start``."""
    return path_margin(model, start, [Segment(t0, t1, tuple(u), 1) for t0, t1, u in pieces])


def _cycles(model, state, p_goal, delta, U_max, max_cycles, which="all"):
    """Amplitudes of the cycles taking (q_b, q_b') to (p_goal, 0), or UnreachableGoalError.
    ``which``: "closed" leaves out a triangular form's least-squares shooting of several cycles,
    "shooting" is that alone."""
    b = model.passive[0]
    p0, v0 = state.q[b], state.dq[b]
    if abs(p0 - p_goal) <= PLAN_TOL and abs(v0) <= PLAN_TOL:
        return []
    single = lambda: _interpolated(model, state, p_goal, delta, U_max, 1)  # noqa: E731
    coast = [lambda: coast_plan(model, state, p_goal, delta, U_max, max_cycles)] if model.quadrature else []
    if coast:  # the one-cycle search first (Sect. 6.1), but not with the budget the closed forms may need
        single = _briefly(model.budget, single)
    one = [single] if abs(v0) > PLAN_TOL else []
    if _sequential(model):
        js = range(0 if abs(v0) <= PLAN_TOL else 1, max_cycles + 1)
        attempts = one + coast + [lambda: _stops(model, state, p_goal, delta, U_max, js, max_cycles)]
    elif model.quadrature:
        closed = [single] + coast
        shooting = [lambda k=k: _interpolated(model, state, p_goal, delta, U_max, k) for k in range(2, max_cycles + 1)]
        attempts = {"all": closed + shooting, "closed": closed, "shooting": shooting}[which]
    else:  # the cycle-coast-cycle search, then least-squares shooting briefly (on the benchmarks'
        # tasks, it planned none that the search did not)
        ks = range(1, max_cycles + 1)
        attempts = [
            lambda: _met(model, state, p_goal, delta, U_max),
            _briefly(
                model.budget,
                lambda: next(filter(None, (_interpolated(model, state, p_goal, delta, U_max, k) for k in ks)), None),
            ),
        ]
    spent = None
    for attempt in attempts:
        model.budget.check_crossing()  # a crossing's plan after it shares its search's budget
        try:
            amplitudes = attempt()
        except UnreachableGoalError as error:  # a search out of its budget: the closed forms may still plan
            spent = error  # the last: the whole budget's, when a brief search came first
            continue
        if amplitudes is not None and len(amplitudes) <= max_cycles:
            return amplitudes
    if spent is not None:
        raise spent
    raise UnreachableGoalError(
        f"no plan reaches q_b = {p_goal:.6g} with q_b' = 0 in up to {max_cycles} cycles of {4 * delta:g} s "
        f"under |U| <= ({U_max[0]:g}, {U_max[1]:g}); try a longer {{cycle_time}} or larger {{max_accel}}"
    )


def _briefly(budget, attempt):
    """``attempt`` with at most BRIEF_SEARCH of what is left of ``budget``'s shooting budget."""

    def run():
        budget.check_shooting()  # the whole budget spent already: its refusal, not a brief one's
        try:
            with budget.capped(BRIEF_SEARCH):
                return attempt()
        except BudgetSpent:  # the brief search's, unless a whole budget is spent too
            budget.check_crossing()
            budget.check_shooting()
            raise BudgetSpent(
                "no plan found: neither the searches of cycles and coasts nor a brief least-squares shooting "
                f"({BRIEF_SEARCH:,} model evaluations) reached the goal; {budget.suggestion()}"
            ) from None

    return run


@dataclass(frozen=True)
class Coast:
    """An interval of phase 2 with u = 0, between cycles."""

    duration: float


@dataclass(frozen=True)
class Short:
    """A cycle of amplitudes U shorter than the plan's: its own delta (the general form's search
    tries halves of the cycle time where the whole one finds no plan)."""

    U: tuple
    delta: float


def timed(U, delta: float) -> tuple:
    """(delta, U) of an entry of phase 2's amplitudes: a `Short` cycle's own delta, else ``delta``."""
    return (U.delta, U.U) if isinstance(U, Short) else (delta, U)


def _coast(model, state, p_goal, delta, U_max):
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
    moving = dict(zip(firsts, _many(model, state, [cycle_pieces(delta, U) for U in firsts])))
    for first in sorted(firsts, key=lambda U: (-abs(moving[U].dq[b]), abs(U[0]))):
        w = moving[first].dq[b]
        if abs(w) <= PLAN_TOL or np.sign(w) != np.sign(distance) or not _clear(model, state, delta, first):
            continue
        for U1 in (first[0], -first[0], 0.0):
            U2 = _velocity_root(model, moving[first], delta, U_max, 0.0, U1=U1)
            if U2 is None or not _clear(model, moving[first], delta, (U1, U2)):
                continue
            end = propagate(model, moving[first], cycle_pieces(delta, (U1, U2)))
            tau = (p_goal - end.q[b]) / w
            if tau >= 0 and abs(end.dq[b]) <= PLAN_TOL:
                return [first, Coast(float(tau)), (U1, U2)]
    return None


def cycle_effects(model, state, delta, U_max, levels=None):
    """(rest, table): ``state`` with q_b' = 0, and (U, change of q_b', change of q_b) of a grid of
    cycles from it that keep off the singular set of (5) (`_clear`), U2 on ``levels`` (fractions).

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
        ok = _clear_many(model, rest, delta, grid)
        far = np.reshape(_clear_many(model, rest, delta, grid, EDGE_CLEARANCE), (len(U1s), len(U2s)))
        edges = [  # [U1, U2 clear by EDGE_CLEARANCE, U2 not]
            [u1, U2s[j], U2s[j + 1]] if far[i, j] else [u1, U2s[j + 1], U2s[j]]
            for i, u1 in enumerate(U1s)
            for j in range(len(U2s) - 1)
            if far[i, j] != far[i, j + 1]
        ]
        for _ in range(EDGE_STEPS if edges else 0):
            middles = [amplitudes(u1, (x + y) / 2, skew) for u1, x, y in edges]
            for edge, clear in zip(edges, _clear_many(model, rest, delta, middles, EDGE_CLEARANCE)):
                edge[1 if clear else 2] = (edge[1] + edge[2]) / 2
        variants = [U for U, clear in zip(grid, ok) if clear] + [amplitudes(u1, float(x), skew) for u1, x, _ in edges]
        ends = _many(model, rest, [cycle_pieces(delta, U) for U in variants]) if variants else []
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
    brackets = _brackets(model, rest, delta, table)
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
            last = _last_cycle(model, rest, delta, key, x0, x1, -w)
            if last is None:
                continue
            dv2, dp2 = _effect(model, rest, delta, last)
            tau = (p_goal - p0 - moved - w * cycle_duration(delta, last) - dp2) / w
            if tau >= 0 and abs(w + dv2) <= PLAN_TOL:
                return ([] if first is None else [first] * j) + [Coast(float(tau)), last]
    return None


def _met(model, state, p_goal, delta, U_max):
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
        stop = _last_cycle(model, rest, delta, (last[0], skew), *ends, -w)
        if stop is not None:
            dv, dp = _effect(model, rest, delta, stop)
            tau = (p_goal - state.q[b] - w * cycle_duration(delta, stop) - dp) / w
            if tau >= 0 and abs(w + dv) <= PLAN_TOL:
                return [Coast(float(tau)), stop]
    raise UnreachableGoalError("the coast's stopping cycle could not be solved again")


def _brackets(model, rest, delta, table) -> list:
    """[((U1, skew), U2 below, U2 above, change of q_b' at each)]: neighbours on a grid line of
    `cycle_effects`' ``table``, not across the singular set of (5), the smallest cycles first."""
    lines = {}  # (U1, skew) -> [(U2, change of q_b')], U2 ascending (the table's order)
    for U, dv, _ in table:
        lines.setdefault((U[0], U[2] if len(U) > 2 else 1.0), []).append((U[1], dv))
    pairs = [(key, x0, x1, f0, f1) for key, pts in lines.items() for (x0, f0), (x1, f1) in zip(pts, pts[1:])]
    middles = [amplitudes(key[0], (x0 + x1) / 2, key[1]) for key, x0, x1, _, _ in pairs]
    return sorted(
        (pair for pair, clear in zip(pairs, _clear_many(model, rest, delta, middles)) if clear),
        key=lambda k: abs(k[0][0]) + min(abs(k[1]), abs(k[2])),
    )


def _effect(model, rest, delta, U):
    end = propagate(model, rest, cycle_pieces(delta, U))
    b = model.passive[0]
    return end.dq[b], end.q[b] - rest.q[b]


def _last_cycle(model, rest, delta, key, x0, x1, target):
    """The cycle on the grid line ``key`` = (U1, skew) between U2 = x0 and x1 whose change of q_b'
    is ``target``, clear of the singular set; None if Brent's method finds none."""
    shape = lambda x: amplitudes(key[0], x, key[1])  # noqa: E731
    x = _root(lambda x: _effect(model, rest, delta, shape(x))[0] - target, x0, x1)
    if x is None or not _clear(model, rest, delta, shape(float(x))):
        return None
    return shape(float(x))


def _clear(model, state, delta, U):
    """Whether the cycle U from ``state`` keeps off the singular set of (5) (by CLEARANCE)."""
    return _clear_many(model, state, delta, [U])[0]


def _clear_many(model, state, delta, Us, clearance=CLEARANCE) -> list[bool]:
    """`_clear` of several cycles from one state (by ``clearance``), their q_a paths evaluated in
    one call of det (5)."""
    if not Us:
        return []
    a, by_times = list(model.active), {}
    for i, U in enumerate(Us):  # cycles of one shape share their piece times
        pieces = cycle_pieces(delta, U)
        by_times.setdefault(tuple((t0, t1) for t0, t1, _ in pieces), []).append((i, pieces))
    out = [False] * len(Us)
    for group in by_times.values():
        paths = qa_samples_many(state.q[a], state.dq[a], [pieces for _, pieces in group])  # (V, k, m)
        q = np.repeat(state.q.astype(float)[:, None], paths.shape[0] * paths.shape[1], axis=1)
        q[a] = paths.reshape(-1, len(a)).T
        for (i, _), det in zip(group, model.det(q).reshape(paths.shape[:2])):
            out[i] = _margin(det) > clearance
    return out


def _margin(det) -> float:
    """Smallest |det| along a path; 0 where it changes sign between samples (it crosses the set)."""
    if np.any(np.sign(det[1:]) * np.sign(det[:-1]) < 0):
        return 0.0
    return float(np.abs(det).min())


def _interpolated(model, state, p_goal, delta, U_max, k):
    """k cycles whose targets split the changes of q_b and q_b' into equal parts."""
    b = model.passive[0]
    p0, v0 = state.q[b], state.dq[b]
    out = []
    for i in range(1, k + 1):
        target = (p0 + (p_goal - p0) * i / k, v0 * (1 - i / k))
        U = solve_cycle(model, state, delta, U_max, target)
        if U is None:
            return None
        state = propagate(model, state, cycle_pieces(delta, U))
        out.append(U)
    return out


def _stops(model, state, p_goal, delta, U_max, js, max_cycles):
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
        model.budget.check_shooting()  # `_stops`' budget
        U2 = _velocity_root(model, state, delta, U_max, v0 * (1 - i / j), U1=0.0)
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
    coast = _coast(model, state, p_goal, delta, U_max)  # after the plans of whole cycles, which it does not change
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
        model.budget.check_shooting()  # `_stops`' budget
        first = (0.0, U2)
        s = propagate(model, state, cycle_pieces(delta, first))
        for _ in range(k - 2):
            s = propagate(model, s, cycle_pieces(delta, (0.0, 0.0)))
        last = _velocity_root(model, s, delta, U_max, 0.0, U1=0.0)
        if last is None:
            return None, None
        end = propagate(model, s, cycle_pieces(delta, (0.0, last)))
        return [first] + [(0.0, 0.0)] * (k - 2) + [(0.0, last)], end.q[b] - p_goal

    grid = np.linspace(-U_max[1], U_max[1], 17)
    values = [run(U2)[1] for U2 in grid]
    roots = []
    for x0, x1, f0, f1 in zip(grid, grid[1:], values, values[1:]):
        if f0 is not None and f1 is not None and np.sign(f0) != np.sign(f1) and f0 != 0:
            roots.append(_root(lambda x: run(x)[1], x0, x1))
    for U2 in sorted((r for r in roots if r is not None), key=abs):
        amplitudes, error = run(U2)
        if amplitudes is not None and abs(error) <= PLAN_TOL and abs(U2) > 0:
            return amplitudes
    return None


def solve_cycle(model, state, delta, U_max, target):
    """U = (U1, U2) with |U_i| <= U_max_i taking (q_b, q_b') of ``state`` to ``target`` in one cycle."""
    if _sequential(model):
        return _solve_sequential(model, state, delta, U_max, target)
    return _solve_shooting(model, state, delta, U_max, target)


def _sequential(model):
    """Whether a cycle's velocity change depends on U2 alone (Caplygin, G~ free of q_a1)."""
    return model.caplygin and not model.G_depends_on_first_active


def _solve_sequential(model, state, delta, U_max, target):
    """Sect. 6: U2* from the velocity change, then U1* from the position (affine in U1)."""
    b = model.passive[0]
    U2 = _velocity_root(model, state, delta, U_max, target[1], U1=0.0)
    if U2 is None:
        return None
    p = [propagate(model, state, cycle_pieces(delta, (U1, U2))).q[b] - target[0] for U1 in (0.0, 1.0)]
    if abs(p[1] - p[0]) <= 1e-14:
        return None  # U1 does not move q_b (e.g. U2 = 0): no solution in this class
    U1 = -p[0] / (p[1] - p[0])
    if abs(U1) > U_max[0]:
        return None
    end = propagate(model, state, cycle_pieces(delta, (U1, U2)))
    if abs(end.q[b] - target[0]) > PLAN_TOL or abs(end.dq[b] - target[1]) > PLAN_TOL:
        return None
    return (float(U1), float(U2))


def _velocity_root(model, state, delta, U_max, v_target, U1):
    """The U2 of smallest size, |U2| <= U_max_2, whose cycle ends with q_b' = v_target."""
    b = model.passive[0]

    def excess(U2):
        return propagate(model, state, cycle_pieces(delta, (U1, U2))).dq[b] - v_target

    grid = np.linspace(-U_max[1], U_max[1], 9)
    values = np.array([s.dq[b] - v_target for s in _many(model, state, [cycle_pieces(delta, (U1, x)) for x in grid])])
    clear = _clear_many(model, state, delta, [(U1, x) for x in grid])  # a bracket across the singular set means nothing
    roots = [float(x) for x, f, ok in zip(grid, values, clear) if ok and abs(f) <= PLAN_TOL]
    roots += [
        _root(excess, x0, x1)
        for x0, x1, f0, f1, ok0, ok1 in zip(grid, grid[1:], values, values[1:], clear, clear[1:])
        if ok0 and ok1 and f0 * f1 < 0
    ]
    roots = [r for r in roots if r is not None]
    return float(min(roots, key=abs)) if roots else None


def _root(f, x0, x1):
    """A root of f in [x0, x1] by Brent's method, or None where f is undefined inside the bracket
    (NaN, or no value: the cycle meets the singular set of (7)) or the integration fails."""

    def value(x):
        y = f(x)
        if y is None or not np.isfinite(y):
            raise _Undefined
        return y

    try:
        return brentq(value, x0, x1, xtol=1e-15, rtol=1e-15)
    except (_Undefined, IntegrationError, ValueError):
        return None


class _Undefined(Exception):
    """f has no finite value at a point of the bracket."""


def _many(model, state, variants, alone=True):
    """End states of several cycles from one state: one batched evaluation where the form allows.
    Where its Gauss rules disagree (a cycle near the singular set of (5)), every piece of those
    cycles is halved and they are evaluated again together, up to HALVINGS times, before each is
    integrated on its own (`propagate`, adaptive; None for those, without ``alone``)."""
    if not variants:
        return []
    ends = propagate_many(model, state, variants) if model.quadrature else [None] * len(variants)
    todo = [i for i, end in enumerate(ends) if end is None] if model.quadrature else []
    for level in range(1, HALVINGS + 1):
        if not todo:
            break
        parts = 2**level
        finer = [
            [
                (t0 + (t1 - t0) * k / parts, t0 + (t1 - t0) * (k + 1) / parts, u)
                for t0, t1, u in variants[i]
                for k in range(parts)
            ]
            for i in todo
        ]
        for i, end in zip(todo, propagate_many(model, state, finer)):
            ends[i] = end
        todo = [i for i in todo if ends[i] is None]
    if not alone:
        return ends
    return [end if end is not None else propagate(model, state, pieces) for end, pieces in zip(ends, variants)]


def _solve_shooting(model, state, delta, U_max, target):
    """eta(U) = target by bounded least squares, from the first of several starts that converges.

    In a triangular or Caplygin form a residual comes with its forward-difference Jacobian (the
    steps of scipy's '2-point' rule) from one batched evaluation of the three cycles (`_many`),
    instead of three evaluations one after the other; a cycle that comes within CLEARANCE of the
    singular set of (5) (`_clear_many`) is not integrated, and counts as far off like one that
    runs into it (its quadratures would take a thousand subintervals, for a cycle no plan keeps)."""
    b = model.passive[0]

    def residuals(Us):
        model.budget.check_shooting()
        variants = [cycle_pieces(delta, U) for U in Us]
        clear = _clear_many(model, state, delta, Us) if model.quadrature else [True] * len(Us)
        ends = iter(_many(model, state, [x for x, ok in zip(variants, clear) if ok], alone=False))
        out = []
        for pieces, ok in zip(variants, clear):
            end = next(ends) if ok else None
            if ok and end is None:
                try:
                    end = propagate(model, state, pieces)
                except IntegrationError:  # the cycle runs into the singular set of (7)
                    ok = False
            out.append(np.array([end.q[b] - target[0], end.dq[b] - target[1]]) if ok else np.array([1e3, 1e3]))
        return out

    def residual(U):
        return residuals([U])[0]

    jacobians = {}

    def with_jacobian(U):
        """The residual at U, its Jacobian kept for `jacobian` (least_squares asks for it next)."""
        steps = _forward_steps(U, U_max)
        values = residuals([U] + [U + np.eye(len(U))[i] * h for i, h in enumerate(steps)])
        jacobians[tuple(U)] = np.column_stack([(v - values[0]) / h for v, h in zip(values[1:], steps)])
        return values[0]

    def jacobian(U):
        known = jacobians.pop(tuple(U), None)
        if known is None:
            with_jacobian(U)
            known = jacobians.pop(tuple(U))
        return known

    fun, jac = (with_jacobian, jacobian) if model.quadrature else (residual, "2-point")

    for s1, s2 in [
        (0.3, 0.3),
        (-0.3, 0.3),
        (0.3, -0.3),
        (-0.3, -0.3),
        (0.7, 0.7),
        (-0.7, 0.7),
        (0.7, -0.7),
        (-0.7, -0.7),
    ]:
        x0 = np.array([s1, s2]) * U_max
        jacobians.clear()
        fit = least_squares(fun, x0, jac=jac, bounds=(-U_max, U_max), xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=100)
        if np.abs(fit.fun).max() <= PLAN_TOL:
            return (float(fit.x[0]), float(fit.x[1]))
    return None


def _forward_steps(x, upper):
    """The steps of scipy's '2-point' rule at x in the box |x_i| <= upper_i: sqrt(eps) max(1, |x_i|)
    with the sign of x_i (+ at 0), reversed where it would leave the box, made exact in floats."""
    x = np.asarray(x, dtype=float)
    h = np.sqrt(np.finfo(float).eps) * np.where(x >= 0, 1.0, -1.0) * np.maximum(1.0, np.abs(x))
    h = np.where(np.abs(x + h) > upper, -h, h)
    return (x + h) - x


def path_margin(model, start, segments):
    """Smallest normalized |det (5)| on the planned q_a path (q_b held at its start value);
    0 where det (5) changes sign between samples (the path crosses the singular set)."""
    a = list(model.active)
    samples = qa_samples(start.q[a], start.dq[a], [(s.t0, s.t1, s.u) for s in segments])
    path = np.repeat(start.q.astype(float)[:, None], len(samples), axis=1)
    path[a] = samples.T
    return _margin(model.det(path))


# ---------------------------------------------------------------------------- phase 1 around the singular set


def detour(model: NumericModel, start: State, goal_q, phase1_gain) -> list:
    """Phase 1 through waypoints, when the straight move of q_a crosses the singular set of (5).

    On a grid of the active coordinates' ranges, widened to the start and the goal (q_b held at
    its start: partitions whose det (5) does not depend on q_b), the points with
    normalized |det (5)| above DETOUR_CLEARANCE on the start's side, and the start's and the
    goal's own points, are joined to their 8 neighbours; a path from the start's point to the
    goal's is shortened to the fewest waypoints whose bang-bang legs (rest to rest) keep half of
    DETOUR_CLEARANCE, or half the smaller margin of the start and the goal.  When they are on
    opposite sides of the singular set, or in different regions of the regular set, no motion of
    q_a under this partition's feedback joins them: `SeparatedRegions` says so.
    """
    return _through(model, start, *_waypoints(model, start, goal_q, DETOUR_CLEARANCE), phase1_gain)


_CROSSING = (
    "phase 1, the bang-bang move of q_a from the start to the goal, crosses (or comes within "
    f"{CLEARANCE:g} of) the singular set of (5) of this partition, where the feedback (7) is undefined"
)


def _waypoints(model, start, goal_q, clearance) -> tuple[list, float]:
    """`detour`'s waypoints of q_a (the goal's last) and the margin its legs keep; they do not
    depend on the gains, so phase 1 at several gains (`phase1_route`) searches the grid once."""
    a = list(model.active)
    if model.det_depends_on_passive or len(a) != 2 or not model.ranges:
        raise UnreachableGoalError(_CROSSING)
    goal_q = np.asarray(goal_q, dtype=float)
    ends = [(start.q[i], goal_q[i]) for i in a]  # the grid covers them where they are outside the ranges
    axes = [np.linspace(min(*model.ranges[i], *x), max(*model.ranges[i], *x), DETOUR_POINTS) for i, x in zip(a, ends)]
    grid = np.repeat(start.q.astype(float)[:, None], DETOUR_POINTS**2, axis=1)
    mesh = np.meshgrid(*axes, indexing="ij")
    for i, values in zip(a, mesh):
        grid[i] = values.ravel()
    det = model.det(grid).reshape(DETOUR_POINTS, DETOUR_POINTS)
    side = np.sign(model.det(start.q.astype(float)[:, None])[0])
    ok = side * det > clearance  # clear, and on the start's side: neighbours never jump across
    cell = lambda q: tuple(int(np.argmin(np.abs(ax - x))) for ax, x in zip(axes, q[a]))  # noqa: E731
    first, last = cell(start.q), cell(goal_q)
    if side * model.det(goal_q[:, None])[0] < 0:
        raise SeparatedRegions(
            _CROSSING + "; the start and the goal of q_a lie on opposite sides of it, so no motion under this "
            "partition's feedback joins them"
        )
    ends = side * model.det(np.stack([start.q.astype(float), goal_q], axis=1))
    nearest = min(ends)
    if nearest <= 2 * CLEARANCE:  # the start alone that near: another partition may take it off
        raise (NearStart if ends[1] > 2 * CLEARANCE else UnreachableGoalError)(
            _CROSSING + f"; the start or the goal of q_a is within {2 * CLEARANCE:g} of it, too close for a way around"
        )
    ok[first] = ok[last] = True  # the ends themselves are clear: their cells join the grid's clear ones
    keep = min(clearance, nearest) / 2  # what the legs keep: less only where an end is nearer
    route = grid_path(ok, first, last)
    if route is None:
        raise SeparatedRegions(
            _CROSSING + "; the start and the goal of q_a lie in different regions of this partition's regular "
            "set, so no motion under its feedback joins them"
        )
    return [np.array([axes[0][i], axes[1][j]]) for i, j in route[1:-1]] + [goal_q[a]], keep


def _through(model, start, points, keep, phase1_gain) -> list:
    """Phase 1's pieces from ``start`` through the waypoints ``points``: rest-to-rest bang-bang
    legs, each to the farthest waypoint it reaches keeping ``keep`` off the singular set."""
    a = list(model.active)
    pieces, q, dq = [], start.q.astype(float).copy(), start.dq.astype(float).copy()  # q_b as at the start
    while points:
        for k in range(len(points) - 1, -1, -1):  # the farthest waypoint reachable in one clear leg
            leg = phase1_pieces(q[a], dq[a], points[k], phase1_gain)
            if path_margin(model, State(q, dq), [Segment(t0, t1, u, 1) for t0, t1, u in leg]) > keep:
                break
        else:
            raise UnreachableGoalError(_CROSSING + "; no detour around it keeps clear")
        t = pieces[-1][1] if pieces else 0.0
        pieces += [(t + t0, t + t1, u) for t0, t1, u in leg]
        q[a], dq[a], points = points[k], 0.0, points[k + 1 :]  # each leg ends at rest
    return pieces


class SeparatedRegions(UnreachableGoalError):
    """The start's q_a and the goal's lie in different regions of the partition's regular set."""


class NearStart(SeparatedRegions):
    """The start's q_a is too near the partition's singular set for a way around (the goal is not):
    as for separated regions, another partition's feedback may take it off (`crossing_plan`)."""


def grid_path(ok, first, last):
    """Cells from ``first`` to ``last`` through ``ok`` cells (8 neighbours; breadth first, the
    neighbours in index order), or None."""
    rows, cols = ok.shape
    index = np.arange(ok.size).reshape(ok.shape)
    edges = []
    for di, dj in itertools.product((-1, 0, 1), repeat=2):
        if di or dj:  # the cells with a neighbour at (di, dj), and those neighbours
            here = (slice(max(0, -di), rows - max(0, di)), slice(max(0, -dj), cols - max(0, dj)))
            there = (slice(max(0, di), rows - max(0, -di)), slice(max(0, dj), cols - max(0, -dj)))
            both = ok[here] & ok[there]
            edges.append((index[here][both], index[there][both]))
    tail, head = (np.concatenate(x) for x in zip(*edges))
    graph = coo_matrix((np.ones(tail.size), (tail, head)), shape=(ok.size, ok.size)).tocsr()
    graph.sort_indices()
    start, goal = np.ravel_multi_index(first, ok.shape), np.ravel_multi_index(last, ok.shape)
    _, came = breadth_first_order(graph, start, directed=True, return_predecessors=True)
    if goal != start and came[goal] < 0:
        return None
    route = [goal]
    while route[-1] != start:
        route.append(came[route[-1]])
    return [tuple(int(x) for x in np.unravel_index(k, ok.shape)) for k in route[::-1]]


# ---------------------------------------------------------------------------- the crossing's budget; plans joined


def then(head, tail: Plan, t: float, key, margin: float) -> Plan:
    """The segments ``head`` (ending at time t), then the plan ``tail`` from t, its segments driven
    by partition ``key`` where they name none; its margin at most ``margin``."""
    return Plan(
        tuple(head) + tuple(replace(s, t0=t + s.t0, t1=t + s.t1, passive=s.passive or key) for s in tail.segments),
        tuple(replace(c, t0=t + c.t0) for c in tail.cycles),
        t + tail.phase1_time,
        t + tail.total_time,
        tail.after_phase1,
        tail.predicted,
        min(margin, tail.margin),
    )


def at_rest(model, state, target):
    """``state`` with the active coordinates exactly at ``target``'s values and at rest (the end of phase 1)."""
    on = np.isin(range(model.n), model.active)
    return State(np.where(on, target, state.q), np.where(on, 0.0, state.dq))


# ---------------------------------------------------------------------------- phase 2 elsewhere


def elsewhere_plan(model, start: State, goal_q, cycle_time, max_accel, phase1_gain, max_cycles=12) -> Plan:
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
    goal_q = np.asarray(goal_q, dtype=float)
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
        move = phase1_pieces(qa, np.zeros(len(a)), goal_q[a], phase1_gain)
        if not move or pieces_margin(model, rest, move) <= COMFORT:  # none: the goal's own q_a
            continue
        try:
            moved = propagate(model, rest, move)
            V, P, T = moved.dq[b], moved.q[b] - here[b], move[-1][1]

            def phase2(state, _, delta, U_max, V=V, P=P, T=T):  # after phase 1 (not before: it may fail)
                effects = cycle_effects(model, state, delta, U_max)
                launch = _launch(model, *effects, delta, -V)
                p = goal_q[b] - _effect(model, effects[0], delta, launch)[1] + V * T - P
                found = coast_plan(model, state, p, delta, U_max, max_cycles - 1, effects)
                if found is None and not (abs(state.q[b] - p) <= PLAN_TOL and abs(state.dq[b]) <= PLAN_TOL):
                    raise UnreachableGoalError("no cycles at q_a* bring q_b to rest")
                return [*(found or []), launch]

            head = _here(model, start, here, cycle_time, max_accel, phase1_gain, max_cycles, phase2)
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
    """A cycle from ``rest`` that changes q_b' by ``target`` (`_last_cycle` on the brackets of
    `cycle_effects`' ``table``, the smallest cycles first); UnreachableGoalError if none does."""
    for key, x0, x1, f0, f1 in _brackets(model, rest, delta, table):
        if (f0 - target) * (f1 - target) <= 0:
            cycle = _last_cycle(model, rest, delta, key, x0, x1, target)
            if cycle is not None:
                return cycle
    raise UnreachableGoalError(f"no cycle at q_a* changes q_b' by {target:.3g}")
