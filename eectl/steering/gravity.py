"""Steering under gravity: goals that are equilibria of (9), and phase 2 solved with the drift.

In a vertical plane f~(q, 0) is not zero in general: with q_a at rest and u = 0 the passive
coordinates accelerate, unless q is an equilibrium, f~(q, 0) = 0 (where (5) holds, exactly where
e(q) is in the range of J^T, whatever the partition).  A plan ends at rest, so its goal must be
one (`equilibrium_problem`).  At the goal's q_a the coasts of the triangular form's free-coast
plan (`coasts.coast_plan`) then keep their speed, and its cycles, whose effect on q_b is a
quadrature of f~ + G~ u along the known q_a(t), carry the drift as part of the model; but the
drift makes every cycle strong (a vertical sloped PPR's 8 s cycle with |U2| = 1/8 changes q1' by
3 m/s and moves it 9 m), so that the coarse table of cycles overshoots every short move.
`gravity_plan` plans phase 2 there with the cycles down to 2^-30 of the bounds (`FINE_LEVELS`).
"""

from __future__ import annotations

from functools import partial

import numpy as np

from eectl.errors import UnreachableGoalError
from eectl.steering.coasts import coast_plan, cycle_effects
from eectl.steering.constants import EQUILIBRIUM_TOL, FINE_LEVELS, PLAN_TOL, SCALE_CLEARANCE, SCALE_POINTS
from eectl.steering.model import NumericModel
from eectl.steering.plan import Task
from eectl.steering.planner import plan
from eectl.steering.route import SeparatedRegions


def drift_scale(model: NumericModel) -> float:
    """The largest |f~(q, 0)| over a grid of the joint ranges (SCALE_POINTS per coordinate, the
    points at least SCALE_CLEARANCE off the singular set of (5)): 0 where gravity does not move
    q_b at rest (a horizontal plane, or gravity carried by the active coordinates alone)."""
    axes = [np.linspace(lo, hi, SCALE_POINTS) for lo, hi in model.ranges]
    q = np.stack([x.ravel() for x in np.meshgrid(*axes, indexing="ij")])
    f, _ = model.reduced(q, np.zeros_like(q))
    f = np.broadcast_to(f, (f.shape[0], q.shape[1]))
    clear = (np.abs(model.det(q)) >= SCALE_CLEARANCE) & np.isfinite(f).all(axis=0)
    return float(np.abs(f[:, clear]).max()) if clear.any() else 0.0


def residual(model: NumericModel, q) -> float:
    """|f~(q, 0)|: q_b'' at rest at q with u = 0."""
    q = np.asarray(q, dtype=float)
    f, _ = model.reduced(q, np.zeros_like(q))
    return float(np.abs(f).max())


def tolerance(model: NumericModel) -> float:
    """The largest `residual` of an equilibrium: EQUILIBRIUM_TOL times `drift_scale`, at least 1."""
    return EQUILIBRIUM_TOL * max(1.0, drift_scale(model))


def equilibrium_problem(model: NumericModel, names, goal) -> str | None:
    """Why ``goal`` is not an equilibrium of (9) for the partition q_b = ``names``, or None."""
    value, allowed = residual(model, goal), tolerance(model)
    if not value > allowed:  # NaN (on the singular set: `choice._singular` says so) is not refused here
        return None
    return (
        f"q_b = ({', '.join(names)}): at rest there with u = 0, |f~(q, 0)| = {value:.3g} (gravity), more than the "
        f"tolerance {allowed:.2g} ({EQUILIBRIUM_TOL:g} of the largest |f~(q, 0)| over the joint ranges, at least 1)"
    )


def gravity_plan(model: NumericModel, task: Task):
    """`planner.plan`; first, in a triangular form whose drift moves q_b at rest (`drift_scale` > 0),
    with phase 2 the free-coast plan on the cycles of FINE_LEVELS (`fine_coasts`).  Where that
    finds none, `planner.plan` as for any robot, the refusal naming both reasons."""
    if not model.quadrature or model.caplygin or drift_scale(model) == 0.0:
        return plan(model, task)
    try:
        return plan(model, task, phase2=partial(fine_coasts, model, max_cycles=task.max_cycles))
    except SeparatedRegions:  # phase 1's: the same for every phase 2
        raise
    except UnreachableGoalError as error:
        fine = error.template
    try:
        return plan(model, task)
    except UnreachableGoalError as error:
        raise type(error)(f"{error.template}; nor with cycles down to 2^-30 of the bounds: {fine}") from None


def fine_coasts(model, state, p_goal, delta, U_max, max_cycles=12) -> list:
    """Phase 2's amplitudes from ``state`` (q_a at rest at the goal, an equilibrium): `coasts.coast_plan`
    on the table of FINE_LEVELS; UnreachableGoalError if it finds none."""
    b = model.passive[0]
    if abs(state.q[b] - p_goal) <= PLAN_TOL and abs(state.dq[b]) <= PLAN_TOL:
        return []
    effects = cycle_effects(model, state, delta, U_max, FINE_LEVELS)
    found = coast_plan(model, state, p_goal, delta, U_max, max_cycles, effects)
    if found is None:
        raise UnreachableGoalError(
            f"no cycle, coast and cycle reach q_b = {p_goal:.6g} at rest under |U| <= "
            f"({U_max[0]:g}, {U_max[1]:g}); try a longer {{cycle_time}} or larger {{max_accel}}"
        )
    return found
