"""The full dynamics (3) under a plan, with the end-effector forces F of (7).

Every plan is verified here: the input u of each segment is turned into F by
(7) computed on the full state, and B q'' + h = J^T F is integrated; the
reduced model is not used.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from eectl.errors import ComputationError
from eectl.steering.constants import HOLD_STEP, VERIFY_ATOL, VERIFY_RTOL, VERIFY_SINGULAR_STOP
from eectl.steering.model import NumericModel


class _Singular(Exception):
    """The state reached the singular set of (5) (args: the time)."""


@dataclass(frozen=True)
class Trajectory:
    """Samples of the simulated motion (read-only arrays).

    t : (k,); q, dq : (k, n); u : (k, m); F : (k, m); final_q, final_dq : (n,).
    max_force : largest |F| at the samples and on both sides of every switch.
    min_det : smallest normalized |det (5)| at the samples.
    ends : {t1: (q, dq, largest |F|, smallest normalized |det (5)| so far)} at the end of every
    segment (`simulate`'s; empty for a plant's run).
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    u: np.ndarray
    F: np.ndarray
    final_q: np.ndarray
    final_dq: np.ndarray
    max_force: float
    min_det: float
    ends: dict = field(default_factory=dict)


def simulate(model: NumericModel, q0, dq0, segments, dt: float, models=None, head=None) -> Trajectory:
    """Integrate (3) with F from (7) over the piecewise-constant segments, sampled every dt and at
    the end.  A segment whose ``passive`` is set is driven by the feedback of ``models[passive]``
    (a plan that changes partition); the others by ``model``'s.

    ``head`` = (trajectory, T): the segments that end by T are those ``trajectory`` (this
    function's) ran from the same start, so its samples before T and its state at T are taken
    instead of integrating them again (a plan planned again from T, `run._refined`)."""
    n = model.n
    x = np.concatenate([np.asarray(q0, float), np.asarray(dq0, float)])
    total = segments[-1].t1 if segments else 0.0
    # every dt, and always a last sample at the end (trajectory.csv ends at total_time, issue 13)
    times = np.arange(0.0, total, dt)
    times = np.append(times[times < total - 1e-9 * dt], total)
    rows_t, rows_x, rows_u, rows_F, ends = [], [], [], [], {}
    peak, low = 0.0, np.inf
    if head is not None:
        known, T = head
        done = [s for s in segments if s.t1 <= T + 1e-12]
        if 0 < len(done) < len(segments):
            q, dq, peak, low = known.ends[done[-1].t1]
            x = np.concatenate([q, dq])
            before = known.t < done[-1].t1
            rows_t, rows_u, rows_F = [known.t[before]], [known.u[before]], [known.F[before]]
            rows_x = [np.hstack([known.q[before], known.dq[before]])]
            ends = {t1: value for t1, value in known.ends.items() if t1 <= done[-1].t1}
            segments = segments[len(done) :]
    for index, seg in enumerate(segments):
        u = np.asarray(seg.u, float)
        feedback = model if seg.passive is None else models[seg.passive]

        side = np.sign(feedback.det_at(x[:n]))

        def rhs(t, y, u=u, feedback=feedback, side=side):
            if not side * feedback.det_at(y[:n]) > VERIFY_SINGULAR_STOP:  # on it, or across it
                raise _Singular(t)
            _, qdd = feedback.feedback(y[:n], y[n:], u)
            return np.concatenate([y[n:], qdd])

        peak = max(peak, _force(feedback, x, u))
        try:
            sol = solve_ivp(
                rhs, (seg.t0, seg.t1), x, method="DOP853", rtol=VERIFY_RTOL, atol=VERIFY_ATOL, dense_output=True
            )
        except _Singular as stop:
            raise ComputationError(
                f"the simulation of the full model meets the singular set of (5) at t = {stop.args[0]:.6g} s "
                f"(normalized |det| below {VERIFY_SINGULAR_STOP:g}), where the feedback (7) is undefined"
            ) from None
        if not sol.success:
            raise ComputationError(f"the simulation of the full model failed at t = {sol.t[-1]:.6g} s: {sol.message}")
        last = index == len(segments) - 1
        inside = times[(times >= seg.t0) & ((times < seg.t1) | (last & (times <= seg.t1)))]
        if inside.size:
            X = sol.sol(inside).T
            U = np.repeat(u[None, :], inside.size, axis=0)
            rows_t.append(inside)
            rows_x.append(X)
            rows_u.append(U)
            F = feedback.forces(X[:, :n], X[:, n:], U)
            rows_F.append(F)
            peak = max(peak, float(np.linalg.norm(F, axis=1).max()))
            low = min(low, float(np.abs(feedback.det(X[:, :n].T)).min()))
        x = sol.y[:, -1]
        peak = max(peak, _force(feedback, x, u))
        ends[seg.t1] = (x[:n].copy(), x[n:].copy(), peak, low)
    if not rows_t:
        rows_t, rows_x, rows_u = [np.array([0.0])], [x[None, :]], [np.zeros((1, model.m))]
        rows_F = [model.forces(x[None, :n], x[None, n:], rows_u[0])]
        peak, low = float(np.linalg.norm(rows_F[0])), float(np.abs(model.det(x[:n])))
    t, X, U, F = np.concatenate(rows_t), np.concatenate(rows_x), np.concatenate(rows_u), np.concatenate(rows_F)
    arrays = [a.copy() for a in (t, X[:, :n], X[:, n:], U, F, x[:n], x[n:])]
    for a in arrays:
        a.setflags(write=False)
    return Trajectory(*arrays, max_force=peak, min_det=low, ends=ends)


def execute(model: NumericModel, plant, q0, dq0, segments, dt: float, models=None, **measurement) -> Trajectory:
    """`plant_rows` as a Trajectory."""
    return joined(model, [plant_rows(model, plant, q0, dq0, segments, dt, models, **measurement)])


def plant_rows(model: NumericModel, plant, q0, dq0, segments, dt: float, models=None, noise=0.0, rng=None, hold=False):
    """The segments run on ``plant`` (`eectl.steering.plant.Plant`): F of (7) from the model's
    dynamics at the measured state, the motion by the plant's (3).

    Continuous (no noise, no hold): F follows the true state, integrated as in `simulate`.
    Sampled: at every t = k dt and at each switching instant the controller measures the state
    (plus Gaussian noise of standard deviation ``noise`` from the generator ``rng``) and holds
    its F until the next sample; the trajectory is sampled at those instants and at the end.
    The segments may start after t = 0 (a re-planned stretch): the samples stay on t = k dt.
    Returns the rows (t, x = (q, q'), u, F), the last one at the end of the last segment.
    """
    n = model.n
    x = np.concatenate([np.asarray(q0, float), np.asarray(dq0, float)])
    sampled = hold or noise > 0
    total = segments[-1].t1 if segments else 0.0
    begin = segments[0].t0 if segments else 0.0
    grid = np.arange(np.ceil(begin / dt), np.ceil(total / dt)) * dt
    rows = []  # (t, x, u, F)
    for seg in segments:
        u = np.asarray(seg.u, float)
        feedback = model if seg.passive is None else models[seg.passive]
        if not sampled:

            def rhs(t, y, u=u, feedback=feedback):
                F, _ = feedback.feedback(y[:n], y[n:], u)
                return np.concatenate([y[n:], plant.accelerations(y[:n], y[n:], F)])

            sol = _integrate(rhs, seg.t0, seg.t1, x)
            inside = grid[(grid >= seg.t0) & (grid < seg.t1)]
            if inside.size:  # F at the samples in one batched solve, as `simulate` does
                Y = sol.sol(inside).T
                F = feedback.forces(Y[:, :n], Y[:, n:], np.broadcast_to(u, (len(Y), len(u))))
                rows += list(zip(inside, Y, [u] * len(Y), F))
            x = sol.y[:, -1]
            continue
        instants = np.concatenate([[seg.t0], grid[(grid > seg.t0) & (grid < seg.t1)], [seg.t1]])
        for t0, t1 in zip(instants[:-1], instants[1:]):
            measured = measure(x, noise, rng)
            F, _ = feedback.feedback(measured[:n], measured[n:], u)
            rows.append((t0, x, u, F))
            x = _held(plant, F, x, t1 - t0)
    last_u = np.asarray(segments[-1].u, float) if segments else np.zeros(model.m)
    last = model if not segments or segments[-1].passive is None else models[segments[-1].passive]
    rows.append((total, x, last_u, last.feedback(x[:n], x[n:], last_u)[0]))
    return rows


def measure(x, noise: float, rng):
    """The state (q, q') as the controller measures it: plus Gaussian noise of std ``noise``."""
    return x + rng.normal(0.0, noise, len(x)) if noise > 0 else x


def joined(model: NumericModel, pieces) -> Trajectory:
    """One Trajectory of lists of (t, x, u, F) rows run one after the other: each piece's last row
    is the next one's first state, so it is dropped but for the last piece."""
    rows = [row for piece in pieces[:-1] for row in piece[:-1]] + list(pieces[-1])
    n = model.n
    t = np.array([r[0] for r in rows])
    X = np.array([r[1] for r in rows])
    U = np.array([r[2] for r in rows])
    F = np.array([r[3] for r in rows])
    dets = np.abs(model.det(X[:, :n].T))
    arrays = [a.copy() for a in (t, X[:, :n], X[:, n:], U, F, X[-1, :n], X[-1, n:])]
    for a in arrays:
        a.setflags(write=False)
    return Trajectory(*arrays, max_force=float(np.linalg.norm(F, axis=1).max()), min_det=float(np.min(dets)))


def _held(plant, F, x, duration):
    """The plant's state after ``duration`` with F held (RK4, steps of at most HOLD_STEP)."""
    steps = max(1, int(np.ceil(duration / HOLD_STEP)))
    n, h = len(x) // 2, duration / steps

    def f(y):
        return np.concatenate([y[n:], plant.accelerations(y[:n], y[n:], F)])

    for _ in range(steps):
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    if not np.all(np.isfinite(x)):
        raise ComputationError("the simulation of the plant met a singular configuration (B or (7))")
    return x


def _integrate(rhs, t0, t1, x):
    sol = solve_ivp(rhs, (t0, t1), x, method="DOP853", rtol=VERIFY_RTOL, atol=VERIFY_ATOL, dense_output=True)
    if not sol.success:
        raise ComputationError(f"the simulation of the plant failed at t = {sol.t[-1]:.6g} s: {sol.message}")
    return sol


def _force(model, x, u):
    n = model.n
    return float(np.linalg.norm(model.feedback(x[:n], x[n:], u)[0]))
