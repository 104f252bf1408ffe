"""Changing partition on the way: where no one partition's phase 1 keeps off its singular set,
the way from the start to the goal configuration is shared by partitions, each driving its
stretch with its own feedback (7) (the paper notes that at every point one of the PPR's two
feedbacks is defined); the last one's cycles end the plan (`planner.plan`)."""

from __future__ import annotations

import contextlib

import numpy as np

from eectl.errors import UnreachableGoalError
from eectl.steering.constants import BRIEF_COST, CLEARANCE, DETOUR_CLEARANCE, DETOUR_POINTS, LEG_CLEARANCES, MAX_LEGS
from eectl.steering.cycle import IntegrationError, propagate
from eectl.steering.plan import Task, at_rest, path_margin, then
from eectl.steering.planner import plan
from eectl.steering.route import bang_bang_move, grid_path, phase1_route
from eectl.store.results import Segment


def switching_plan(models: dict, task: Task, final=None) -> tuple:
    """A plan that changes partition on the way, where no one partition's phase 1 keeps off its
    singular set (the paper notes that at every point one of the PPR's two feedbacks is defined).

    Along the segment from the start to the goal configuration (or, where every partition's
    det (5) is small somewhere on it, a polygon around those points, `_around`), stretches are
    given to the partitions whose |det (5)| stays above LEG_CLEARANCES, each as long as it can go
    (`_legs`);
    on each stretch but the last, the phase 1 of its partition takes its active coordinates to
    the stretch's end, at rest; the partition of the last stretch then plans as `plan` does.
    The passive coordinate of a stretch moves as the reduced model says, off the segment: where
    the stretches laid out once do not lead to a plan, they are laid out again from where each
    one ends (up to MAX_LEGS of them; a 3R whose three partitions are general needs it), handing
    over midway in the overlaps, then, if that fails too, where both partitions are clearest (on
    the 3R's 40 tasks of bench_coverage each way reaches two tasks the other does not), and last
    with the way `_unwound` where a passive link was thrown by turns.  With
    ``final`` (a key of ``models``: the partition the user gave), the last stretch and the
    cycles are that partition's.  Returns (plan, passive indices of the last partition);
    UnreachableGoalError when the stretches do not cover the way.
    """
    first = None
    for relaid, widest, unwound in (
        (False, False, False),
        (True, False, False),
        (True, True, False),
        (True, False, True),
    ):
        try:
            return _switching(models, task, final, relaid, widest, unwound)
        except (UnreachableGoalError, IntegrationError) as error:
            first = first or error
    raise first


def _switching(models, task, final, relaid, widest, unwound):
    """`switching_plan`'s stretches laid out once from the start, or again (``relaid``) from the end of each;
    then a partition that cannot go on from there (its passive link meets its singular set, or its
    plan finds nothing) is left out of the next layout from the same state.  ``widest``: handing
    over where both partitions are clearest, not midway (`_legs`); ``unwound``: each layout
    `_unwound`."""

    goal_q, phase1_gain = task.goal, task.phase1_gain

    def lay(candidates, q, brief=frozenset()):
        toward, end = _unwound(candidates, q, goal_q, final) if unwound else (goal_q, final)
        return _covering(candidates, q, toward, end, widest, brief)

    legs, last = lay(models, task.start.q)
    segments, state, t, margins, barred = [], task.start, 0.0, [], set()
    for _ in range(len(legs) + MAX_LEGS + len(models)):  # the stretches laid out, then the new ones and those barred
        key = legs[0][0] if legs else last
        try:
            if not legs:
                tail = plan(models[last], task.starting(state))
                return then(segments, tail, t, last, min(margins, default=tail.margin)), last
            leg, end, margin = _stretch(models[key], key, state, legs[0][1], phase1_gain)
        except (UnreachableGoalError, IntegrationError):
            if not relaid or key == final:
                raise
            barred.add(key)
            others = {k: m for k, m in models.items() if k not in barred}
            try:
                legs, last = lay(others, state.q)
            except UnreachableGoalError:  # the others alone do not cover the way: the barred as briefly as can be
                legs, last = lay(models, state.q, brief=frozenset(barred))
            continue
        margins.append(margin)
        segments += [Segment(t + x.t0, t + x.t1, x.u, 1, key) for x in leg]
        state, t, barred = end, t + (leg[-1].t1 if leg else 0.0), set()
        legs, last = lay(models, state.q) if relaid else (legs[1:], last)
    raise UnreachableGoalError(f"no partition goes on to the goal after {MAX_LEGS} changes of partition on the way")


def _unwound(models, q, goal_q, final):
    """(the goal of the way, the partition that ends it) from q: where a revolute coordinate that is
    a partition's passive one (and not in its det (5)) lies a turn or more from its goal, the way
    goes to the goal's equivalent nearest q in it, and that partition ends the plan, its phase 2
    taking the coordinate the whole turns on.  A general form's stretch can throw its passive link
    by turns (a 3R's q3 by -6.1 rad), and the way back to the goal's value then crossed every
    singular set on the way; q_b = q3's cycles and coasts unwind two turns in 16 s."""
    for key, model in models.items():
        (c,) = model.passive
        if c in model.turns and not model.det_depends_on_passive and final in (None, key):
            k = round((q[c] - goal_q[c]) / (2 * np.pi))
            if k:
                toward = np.array(goal_q, dtype=float)
                toward[c] += 2 * np.pi * k
                return toward, key
    return goal_q, final


def _stretch(model, key, state, waypoint, phase1_gain):
    """(segments from 0, state at rest at their end, margin) of the phase 1 of ``model`` that takes
    its active coordinates to those of ``waypoint``."""
    if model.quadrature:  # the time-optimal move, else the one on the segment its covering checked
        pieces = bang_bang_move(model, state, waypoint, np.asarray(phase1_gain, dtype=float))[0]
    else:  # a general form's leg at the gain that throws q_b' least, as its phase 1 (`phase1_route`)
        pieces = phase1_route(model, state, waypoint, phase1_gain)
    leg = [Segment(t0, t1, tuple(float(x) for x in u), 1, key) for t0, t1, u in pieces]
    margin = path_margin(model, state, leg)
    if margin <= CLEARANCE:
        raise UnreachableGoalError("a change of partition on the way would cross the singular set of (5)")
    return leg, at_rest(model, propagate(model, state, pieces), waypoint), margin


def _covering(models, q0, q1, final, widest=False, brief=frozenset()):
    """`_legs` (`_brief_legs` where some partitions are ``brief``) at the first of LEG_CLEARANCES
    that covers the way from q0 to q1: the straight way, else a way around the points where every
    partition's det (5) is small (`_around`)."""
    for way in (lambda c: [q0, q1], lambda c: _around(models, q0, q1, c)):
        for clearance in LEG_CLEARANCES:
            with contextlib.suppress(UnreachableGoalError):
                return _legs_along(models, way(clearance), final, clearance, widest, brief)
    raise UnreachableGoalError(
        f"no sequence of partitions keeps |det (5)| above {LEG_CLEARANCES[-1]:g} along the way from the start "
        "to the goal configuration, straight or around"
    )


def _legs_along(models, corners, final, clearance, widest, brief=frozenset()):
    """`_legs` along the polygon through ``corners``: each side's last partition goes on to the
    corner at its end (a stretch moves its active coordinates to one waypoint: it would cut a
    corner between)."""
    legs = []
    for k in range(len(corners) - 1):
        last_side = k == len(corners) - 2
        ends = final if last_side else None
        if brief:
            side, last = _brief_legs(models, corners[k], corners[k + 1], ends, clearance, brief)
        else:
            side, last = _legs(models, corners[k], corners[k + 1], ends, clearance, widest=widest)
        legs += side if last_side else [*side, (last, corners[k + 1])]
    return legs, last


def _around(models, q0, q1, clearance) -> list:
    """The corners of a way from q0 to q1 on which some partition keeps |det (5)| above twice
    ``clearance`` (so that the partitions' runs overlap where one hands over to the next), where
    the straight way does not: the way of `grid_path` on a grid of the two coordinates the dets
    depend on (q0's values elsewhere, the others' moved in proportion), shortened to the fewest
    straight sides that keep it.  The straight way of a 3R passes near its stretched
    configuration, where J loses rank and no partition's (5) holds."""
    coords = sorted({i for model in models.values() for i in model.det_coordinates})
    if len(coords) != 2 or not all(model.ranges for model in models.values()):
        raise UnreachableGoalError("no way around: the dets (5) do not depend on two coordinates")
    ranges = next(iter(models.values())).ranges
    axes = [np.linspace(min(*ranges[i], q0[i], q1[i]), max(*ranges[i], q0[i], q1[i]), DETOUR_POINTS) for i in coords]

    def clear(points):  # (2, N) values of coords -> whether some partition keeps the clearance
        q = np.repeat(np.asarray(q0, dtype=float)[:, None], points.shape[1], axis=1)
        q[coords] = points
        return np.max([np.abs(model.det(q)) for model in models.values()], axis=0) > 2 * clearance

    ok = clear(np.stack([x.ravel() for x in np.meshgrid(*axes, indexing="ij")])).reshape(DETOUR_POINTS, DETOUR_POINTS)
    cell = lambda q: tuple(int(np.argmin(np.abs(ax - q[i]))) for ax, i in zip(axes, coords))  # noqa: E731
    first, last = cell(q0), cell(q1)
    ok[first] = ok[last] = True
    route = grid_path(ok, first, last)
    if route is None:
        raise UnreachableGoalError("no way around the singular sets")
    points = [np.asarray(q0, dtype=float)[coords]]
    points += [np.array([axes[0][i], axes[1][j]]) for i, j in route[1:-1]] + [np.asarray(q1, dtype=float)[coords]]
    corners, k, s = [0], 0, np.linspace(0.0, 1.0, 101)
    while k < len(points) - 1:  # the farthest point the side from the last corner reaches clear
        k = next(
            j
            for j in range(len(points) - 1, k, -1)
            if j == k + 1 or clear(points[k][:, None] + s * (points[j] - points[k])[:, None]).all()
        )
        corners.append(k)
    out = []
    for k in corners:
        f = k / (len(points) - 1)
        q = (1.0 - f) * np.asarray(q0, dtype=float) + f * np.asarray(q1, dtype=float)
        q[coords] = points[k]
        out.append(q)
    return out


def _sampled(models, q0, q1, final, clearance, samples):
    """(the way's samples (n, samples), {partition: |det (5)| there}, {partition: whether it keeps
    ``clearance`` there}) on the segment q0 -> q1; ``final``'s last stretch ends in phase 1 of
    `plan`, which keeps its own clearance (DETOUR_CLEARANCE)."""
    path = (q0[:, None] + np.linspace(0.0, 1.0, samples) * (q1 - q0)[:, None]).astype(float)
    dets = {key: np.abs(model.det(path)) for key, model in models.items()}
    return path, dets, {key: dets[key] > (DETOUR_CLEARANCE if key == final else clearance) for key in models}


def _legs(models, q0, q1, final, clearance, samples=401, widest=False):
    """([(partition, waypoint q)] of the stretches before the last, last partition) along q0 -> q1,
    each keeping ``clearance``; the last is ``final`` when it is given.  A stretch hands over
    midway in the overlap of the two partitions' runs, or, ``widest``, where the smaller of their
    two |det (5)| is largest (a general form's passive link is thrown less there)."""
    path, dets, ok = _sampled(models, q0, q1, final, clearance, samples)

    def reach(key, i):  # the last sample of the regular run of ``key`` from i
        run = ok[key][i:]
        return i - 1 + (len(run) if run.all() else int(np.argmin(run)))

    legs, i, current = [], 0, None
    while True:
        ends = {key: reach(key, i) for key in models if ok[key][i] and key != current}
        if not ends:
            break
        if final in ends and ends[final] == samples - 1:
            return legs, final
        key = max(ends, key=ends.get)
        if ends[key] == samples - 1 and final is None:
            return legs, key
        # hand over to the partition that goes farthest from a sample of this run, midway in the overlap
        handover = {}
        for other in models:
            if other == key:
                continue
            run = [c for c in range(i, ends[key] + 1) if ok[other][c]]
            starts = [c for c in run if reach(other, c) > ends[key]]
            if other == final:  # the given partition takes over wherever it can go on to the goal
                starts = [c for c in run if reach(other, c) == samples - 1] or starts
            if starts:
                c = (starts[0] + ends[key]) // 2
                if widest:
                    c = starts[0] + int(np.argmax(np.minimum(dets[key], dets[other])[starts[0] : ends[key] + 1]))
                handover[other] = (reach(other, starts[0]), c)
        if not handover:
            break
        following = max(handover, key=lambda k: (handover[k][0], k == final))
        c = handover[following][1]
        legs.append((key, path[:, c]))
        i, current = c, key
    raise UnreachableGoalError(f"no sequence of partitions keeps |det (5)| above {clearance:g}")


def _brief_legs(models, q0, q1, final, clearance, brief, samples=401):
    """`_legs` where the partitions ``brief`` (whose plan or stretch failed from q0: a general
    form's passive link blew up) go as short a part of the way as they can and do not end it:
    the covering of fewest changes of partition, each change counting one and each sample of a
    brief partition BRIEF_COST, by dynamic programming over the samples.  A partition takes over
    where it keeps twice ``clearance`` (its passive link moved on the brief stretch before), and
    the brief stretch hands over at the first such sample (with q_b = q1 the 3R's base link is
    thrown without bound on the way to the goal; it takes the elbow a quarter of the way, across
    the singular set of q_b = q3's feedback, which then plans)."""
    keys = list(models)
    path, dets, ok = _sampled(models, q0, q1, final, clearance, samples)
    dets, ok = (np.array([x[key] for key in keys]) for x in (dets, ok))
    enter = dets > 2 * clearance
    step = np.array([BRIEF_COST if key in brief else 0.0 for key in keys])
    cost = np.where(ok[:, 0], 0.0, np.inf)
    came = np.full((samples, len(keys)), -1)  # the partition before a change at the sample, else -1
    for i in range(samples):
        if i:
            cost = np.where(ok[:, i], cost + step, np.inf)
        best = int(np.argmin(cost))
        switched = np.where(enter[:, i] & (cost > cost[best] + 1.0), cost[best] + 1.0, cost)
        came[i] = np.where(switched < cost, best, -1)
        cost = switched
    ends = [k for k, key in enumerate(keys) if key not in brief and (final is None or key == final)]
    k = min(ends, key=lambda j: cost[j], default=None)
    if k is None or not np.isfinite(cost[k]):
        raise UnreachableGoalError(f"no sequence of partitions keeps |det (5)| above {clearance:g}")
    legs, last = [], keys[k]
    for i in range(samples - 1, -1, -1):  # back from the goal: each change is the end of the stretch before
        if came[i, k] >= 0:
            k = int(came[i, k])
            legs.append((keys[k], path[:, i]))
    return legs[::-1], last
