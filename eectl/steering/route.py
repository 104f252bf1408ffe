"""Phase 1's route (Sect. 5): the bang-bang move of q_a to the goal, on the segment or around the
singular set of (5) (`detour`), the gentlest of several gains where it passes near it."""

from __future__ import annotations

import contextlib
import itertools

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import breadth_first_order

from eectl.errors import UnreachableGoalError
from eectl.steering.constants import CLEARANCE, COMFORT, DETOUR_CLEARANCE, DETOUR_POINTS, SLOWER
from eectl.steering.cycle import IntegrationError, State, propagate
from eectl.steering.model import NumericModel
from eectl.steering.phase1 import phase1_pieces, straight_gains
from eectl.steering.plan import path_margin
from eectl.store.results import Segment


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
            around = waypoints(model, start, goal_q, COMFORT)
    for scale in SLOWER:
        for gains in [scale * gain] + ([] if model.quadrature else [scale * straight]):
            if used is not None and np.array_equal(gains, used):
                continue
            pieces = move(gains)
            if pieces_margin(model, start, pieces) > CLEARANCE:
                candidates.append(pieces)
        if around is not None:
            with contextlib.suppress(UnreachableGoalError):
                candidates.append(through(model, start, *around, scale * gain))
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
    return through(model, start, *waypoints(model, start, goal_q, DETOUR_CLEARANCE), phase1_gain)


_CROSSING = (
    "phase 1, the bang-bang move of q_a from the start to the goal, crosses (or comes within "
    f"{CLEARANCE:g} of) the singular set of (5) of this partition, where the feedback (7) is undefined"
)


def waypoints(model, start, goal_q, clearance) -> tuple[list, float]:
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


def through(model, start, points, keep, phase1_gain) -> list:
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
