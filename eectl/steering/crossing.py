"""Crossing the singular set of a triangular or Caplygin partition with another partition's
feedback, where that set separates the start's q_a from the goal's: no motion under the
partition's own feedback joins them (`route.SeparatedRegions`)."""

from __future__ import annotations

import itertools
from typing import NamedTuple

import numpy as np

from eectl.errors import UnreachableGoalError
from eectl.steering.constants import (
    APPROACH_GAINS,
    CLEARANCE,
    CROSSING_BACKOFF,
    CROSSING_DEPTHS,
    CROSSING_EVALUATIONS,
    DETOUR_CLEARANCE,
    SLOWER,
)
from eectl.steering.cycle import IntegrationError, State, propagate
from eectl.steering.phase1 import phase1_pieces
from eectl.steering.plan import Plan, Task, at_rest, path_margin, then
from eectl.steering.planner import plan
from eectl.steering.route import SeparatedRegions, gentlest, pieces_margin
from eectl.store.results import Segment


def crossing_plan(models: dict, key, task: Task, crossings=3) -> Plan:
    """A plan for the triangular or Caplygin partition ``key`` whose singular set of (5) separates
    the start's q_a from the goal's (`SeparatedRegions`): no motion under its feedback joins them,
    but the robot can cross where another partition's feedback is defined.

    Phase 1 of ``key`` takes q_a to rest just before the singular set (`_crossings`), a stretch of
    another partition of ``models`` (any form: its phase 1, the reduced model (9) integrated)
    takes ``key``'s q_a past it, and `plan` of ``key`` goes on from there, crossing again (up to
    ``crossings`` times) if need be.
    """
    with models[key].budget.crossing():  # the outermost call sets the budget of the whole search
        return _crossing_plan(models, key, task, crossings)


def _crossing_plan(models, key, task, crossings, outermost=True):
    model, problem = models[key], None
    # slower stretches only in the outermost search: the nested ones share its budget
    for approach, crossed, margin in _crossings(models, key, task.start, task.goal, task.phase1_gain, outermost):
        try:
            try:
                tail = plan(model, task.starting(crossed))
            except SeparatedRegions:
                if crossings <= 1:
                    raise
                tail = _crossing_plan(models, key, task.starting(crossed), crossings - 1, False)
        except (UnreachableGoalError, IntegrationError) as error:
            problem = error
            continue
        return then(approach, tail, approach[-1].t1, key, margin)
    if problem is not None:
        raise UnreachableGoalError(f"after crossing the singular set of (5) with another partition: {problem}")
    raise UnreachableGoalError(
        "no other partition's phase 1 takes q_a across the singular set of (5) clear of its own singular set"
    )


class _Stretch(NamedTuple):
    """Another partition's phase 1 that takes ``key``'s q_a across, from the end of an approach."""

    margin: float  # its partition's smallest normalized |det (5)| along its q_a path
    end: int  # the sample of the ray it ends at
    partition: tuple  # its passive coordinates
    target: np.ndarray  # the configuration it takes the active coordinates to
    pieces: list  # its phase 1 at full gain


class _Way(NamedTuple):
    """The approach along one ray of `_crossings` and the stretches that may cross from its end."""

    approach: list  # segments of key's phase 1 to rest before the singular set
    state: State  # at the approach's end
    t: float  # the approach's duration
    margin: float  # its smallest normalized |det (5)|
    side: float  # the sign of key's det (5) before the singular set
    far: np.ndarray  # key's |det (5)| on the far side, along the ray's samples
    stretches: list  # `_Stretch`, the largest margin first


def _crossings(models, key, start, goal_q, phase1_gain, slower=True):
    """(segments, state at their end, smallest margin) of ways across the singular set of ``key``.

    Along a ray of q_a from the start (toward the goal first, then along each active coordinate
    of ``key`` both ways, within the joint ranges), phase 1 of ``key`` goes to rest where the
    normalized |det (5)| is still CROSSING_BACKOFF (none when the start is nearer than that; of
    the APPROACH_GAINS, the one that throws q_b' least, `gentlest`: near (5)'s zeros G~ is large,
    and a PPR's approach at full gain threw q2 to 37 m/s, braked by the helper in 89 s), and
    phase 1 of another partition takes ``key``'s q_a to where it is CROSSING_DEPTHS on the far
    side, or to the ray's end (the goal, however near the singular set).  The stretches whose
    partition keeps its q_a path off its own singular set are integrated, the largest margin
    first, and kept when the end state (that partition's passive coordinate integrated by (9))
    is on the far side, clear by DETOUR_CLEARANCE or by half the target's margin if less.  With
    ``slower``, after every ray's at full gain, those of the rays where none got across are
    integrated again at the SLOWER gains.
    """
    model = models[key]
    a = list(model.active)
    rays = [(goal_q - start.q, list(models))]  # (direction to the far end, the partitions that may cross along it)
    for i, sign in itertools.product(a, (1.0, -1.0)):
        lo, hi = model.ranges[i] if model.ranges else (-np.pi, np.pi)
        ray = np.zeros(model.n)
        ray[i] = (hi if sign > 0 else lo) - start.q[i]
        rays.append((ray, [k for k, x in models.items() if i in x.active and k != key]))  # those that drive q_i
    ways = []
    for ray, helpers in rays:
        path = start.q[:, None] + np.linspace(0.0, 1.0, 401) * ray[:, None]
        det = model.det(path)
        clear = np.flatnonzero(np.abs(det) >= CROSSING_BACKOFF)
        if not clear.size:
            continue
        if clear[0] > 0:  # a start on (or near) the singular set: the other partition takes q_a off it
            side, k = -np.sign(det[clear[0]]), 0
        else:
            side = np.sign(det[0])
            beyond = np.flatnonzero(side * det <= 0)
            if not beyond.size:
                continue
            k = beyond[0]
        before = np.flatnonzero(side * det[:k] >= CROSSING_BACKOFF)
        approach, state, margin = [], start, 1.0
        if before.size and before[-1] > 0:  # the gentlest approach: it ends near the zeros of det (5)
            gain = np.asarray(phase1_gain, dtype=float)
            moves = [phase1_pieces(start.q[a], start.dq[a], path[a, before[-1]], x * gain) for x in APPROACH_GAINS]
            moves = [x for x in moves if pieces_margin(model, start, x) > CLEARANCE]
            pieces, end = gentlest(model, start, moves) if moves else (None, None)
            if end is None:
                continue
            approach = [Segment(t0, t1, tuple(float(x) for x in u), 1, key) for t0, t1, u in pieces]
            margin = path_margin(model, start, approach)
            state = at_rest(model, end, path[:, before[-1]])
        t = approach[-1].t1 if approach else 0.0
        far = -side * det
        ends = {int(k + np.argmax(far[k:] >= depth)) for depth in CROSSING_DEPTHS if (far[k:] >= depth).any()}
        ends |= {len(far) - 1} if far[-1] > CLEARANCE else set()
        stretches = []
        for end, other in itertools.product(sorted(ends), [x for x in helpers if x != key]):
            helper = models[other]
            h = list(helper.active)
            target = state.q.copy()
            target[a] = path[a, end]  # key's q_a past the crossing; key's q_b where it is
            pieces = phase1_pieces(state.q[h], state.dq[h], target[h], phase1_gain)
            helper_margin = path_margin(helper, state, [Segment(t0, t1, u, 1) for t0, t1, u in pieces])
            if pieces and helper_margin > CLEARANCE:
                stretches.append(_Stretch(helper_margin, end, other, target, pieces))
        ways.append(_Way(approach, state, t, margin, side, far, sorted(stretches, key=lambda x: -x.margin)))
    # every ray's stretches at full gain, then, on the rays where none got across, slower: the
    # helper's passive coordinate drifts less on the way
    crossed_along = set()
    for scale in SLOWER if slower else (1.0,):
        for index, way in enumerate(ways):
            if scale != 1.0 and index in crossed_along:
                continue
            state = way.state
            for x in way.stretches:
                pieces = x.pieces
                if scale != 1.0:
                    h = list(models[x.partition].active)
                    pieces = phase1_pieces(state.q[h], state.dq[h], x.target[h], scale * np.asarray(phase1_gain))
                models[key].budget.check_crossing()
                try:
                    crossed = propagate(models[x.partition], state, pieces, evaluations=CROSSING_EVALUATIONS)
                except IntegrationError:
                    continue
                crossed = at_rest(models[x.partition], crossed, x.target)
                far_enough = max(CLEARANCE, min(DETOUR_CLEARANCE, way.far[x.end] / 2))
                if -way.side * model.det(crossed.q[:, None])[0] > far_enough:
                    crossed_along.add(index)
                    t = way.t
                    stretch = [
                        Segment(t + t0, t + t1, tuple(float(v) for v in u), 1, x.partition) for t0, t1, u in pieces
                    ]
                    yield way.approach + stretch, crossed, min(way.margin, x.margin)
