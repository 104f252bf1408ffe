"""Re-planning from the measured state, stretch by stretch, on a plant (issue 15, part 2).

The open-loop plan misses on a plant whose parameters differ from the model's. With re-planning
the controller runs one stretch of the current plan, measures the plant's state, and plans the
rest from there with the model: a stretch is phase 1 when q_a is off its goal by more than the
tolerance, else the next cycle (with the coast before it).  Each re-plan asks for the change of
(q_b, q_b') still missing, so the miss of a stretch is the model's relative error times the
change it was asked for: the error contracts by about that factor per cycle (the velocity change
of a cycle is cubic in U2 near 0, Fig. 4, so small corrections take small but finite amplitudes
and stay within the bounds).  It stops when every |q_i - q_d,i| and |q_i'| measured is at most
the tolerance, or after ``max_cycles`` cycles.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from eectl.errors import EectlError
from eectl.steering.cycle import State
from eectl.steering.plan import Task
from eectl.steering.planner import plan
from eectl.steering.simulation import joined, measure, plant_rows


@dataclass(frozen=True)
class Replanned:
    """The re-planned run: its trajectory, one history entry per stretch, whether it reached the
    tolerance, and why it stopped when it did not."""

    trajectory: object
    history: tuple[dict, ...]
    reached: bool
    stopped: str | None


def replanned_run(model, models, plant, nominal, options, noise, rng, hold, tolerance, max_cycles) -> Replanned:
    """Run ``nominal`` (a `Plan`) stretch by stretch on ``plant``, re-planning after each."""
    a = list(model.active)
    goal = np.asarray(options.goal, float)
    x = np.concatenate([np.asarray(options.start, float), np.asarray(options.start_velocity, float)])
    n = model.n
    pieces, history, cycles, t, current = [], [], 0, 0.0, nominal
    # a plan that changes partition runs its hand-over legs first, as planned
    legs = [s for s in current.segments if s.passive is not None]
    stretch, label = (legs, "hand-over legs") if legs else _stretch(current, x, goal, a, tolerance)
    stopped = None
    for _ in range(3 * max_cycles + 3):  # a stretch is phase 1 or a cycle: at most about 2 per cycle
        rows = plant_rows(model, plant, x[:n], x[n:], stretch, options.dt, models, noise=noise, rng=rng, hold=hold)
        pieces.append(rows)
        x, t = rows[-1][1], rows[-1][0]
        cycles += label == "cycle"
        measured = measure(x, noise, rng)
        off = np.concatenate([measured[:n] - goal, measured[n:]])
        history.append(
            {
                "t": float(t),
                "after": label,
                "error": float(np.linalg.norm(np.concatenate([x[:n] - goal, x[n:]]))),
                "largest_measured": float(np.abs(off).max()),
            }
        )
        if np.abs(off).max() <= tolerance:
            break
        if cycles >= max_cycles:
            stopped = f"{max_cycles} cycle{'s' if max_cycles > 1 else ''} run"
            break
        try:
            task = Task(
                State(measured[:n], measured[n:]), goal, options.cycle_time, options.max_accel, options.phase1_gain
            )
            current = plan(model, task)
        except EectlError as error:
            stopped = f"no plan from the measured state at t = {t:.6g} s ({error})"
            break
        stretch, label = _stretch(current, measured, goal, a, tolerance)
        if not stretch:
            stopped = "the model plans no further motion, but the plant is off by more than the tolerance"
            break
        stretch = [replace(s, t0=s.t0 + t, t1=s.t1 + t) for s in stretch]
    else:
        stopped = "too many stretches"
    reached = stopped is None
    return Replanned(joined(model, pieces), tuple(history), reached, stopped)


def _stretch(current, x, goal, a, tolerance):
    """The segments of ``current`` to run before the next measurement, and what they are."""
    n = len(goal)
    drift = max(np.abs(x[a] - goal[a]).max(), np.abs(x[n:][a]).max())
    phase1 = [s for s in current.segments if s.phase == 1]
    if phase1 and drift > tolerance:
        return phase1, "phase 1"
    if not current.cycles:
        return list(current.segments), "phase 1" if phase1 else "coast"
    end = current.cycles[0].t0 + current.cycles[0].duration
    return [s for s in current.segments if s.t1 <= end + 1e-12], "cycle"
