"""The plan's vocabulary: its segments and cycles, phase 2's entries, and the clearance of a path.

A plan (`Plan`) is phase 1 and the cycles of phase 2 (Sect. 5) as segments of constant auxiliary
input u of (8); how one is found is `planner.plan`'s.  Here too the batched evaluations every
strategy shares: the end states of several cycles at once (`ends_many`) and whether a path keeps
off the singular set of (5) (`path_margin`, `clear_many`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from eectl.steering.constants import CLEARANCE, HALVINGS
from eectl.steering.cycle import State, cycle_pieces, propagate, propagate_many, qa_samples, qa_samples_many
from eectl.store.results import Cycle, Segment


@dataclass(frozen=True)
class Task:
    """What one plan is asked (Sect. 5): from ``start`` to ``goal`` (q_d, at rest), with cycles of
    ``cycle_time`` (s; delta = cycle_time / 4), |U_i| <= ``max_accel`` (the bound U_max of the
    auxiliary input u), phase 1 at ``phase1_gain``, and at most ``max_cycles`` cycles."""

    start: State
    goal: np.ndarray
    cycle_time: float
    max_accel: tuple[float, ...]
    phase1_gain: tuple[float, ...]
    max_cycles: int = 12

    def __post_init__(self):
        object.__setattr__(self, "goal", np.asarray(self.goal, dtype=float))

    def starting(self, start: State) -> Task:
        """The same task from another state (after a crossing, a stretch, a measurement)."""
        return replace(self, start=start)


@dataclass(frozen=True)
class Plan:
    segments: tuple[Segment, ...]
    cycles: tuple[Cycle, ...]
    phase1_time: float
    total_time: float
    after_phase1: State
    predicted: State  # end state of the reduced model
    margin: float  # smallest |det (5)| / max |det (5)| along the planned path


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


def cycle_clear(model, state, delta, U):
    """Whether the cycle U from ``state`` keeps off the singular set of (5) (by CLEARANCE)."""
    return clear_many(model, state, delta, [U])[0]


def clear_many(model, state, delta, Us, clearance=CLEARANCE) -> list[bool]:
    """`cycle_clear` of several cycles from one state (by ``clearance``), their q_a paths evaluated in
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
            out[i] = det_margin(det) > clearance
    return out


def det_margin(det) -> float:
    """Smallest |det| along a path; 0 where it changes sign between samples (it crosses the set)."""
    if np.any(np.sign(det[1:]) * np.sign(det[:-1]) < 0):
        return 0.0
    return float(np.abs(det).min())


def ends_many(model, state, variants, alone=True):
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


def path_margin(model, start, segments):
    """Smallest normalized |det (5)| on the planned q_a path (q_b held at its start value);
    0 where det (5) changes sign between samples (the path crosses the singular set)."""
    a = list(model.active)
    samples = qa_samples(start.q[a], start.dq[a], [(s.t0, s.t1, s.u) for s in segments])
    path = np.repeat(start.q.astype(float)[:, None], len(samples), axis=1)
    path[a] = samples.T
    return det_margin(model.det(path))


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
