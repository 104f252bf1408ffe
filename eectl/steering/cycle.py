"""Phase 2, Sect. 6: rectangular cycles in the q_a plane and their effect on q_b.

A cycle of duration 4 delta runs the eight bang-bang pieces of Sect. 6: along
AB and CD only u1 acts, along BC and DA only u2.  On every piece u is
constant, so q_a(t) is a known quadratic; the reduced model (9) then gives
q_b.  In the Caplygin form q_b'' = G~(q_a(t)) u, and the changes of q_b and
q_b' over a piece of length h are the quadratures

    dq_b(h) - dq_b(0) = int_0^h G~(q_a(s)) u ds,
    q_b(h) - q_b(0) - h dq_b(0) = int_0^h (h - s) G~(q_a(s)) u ds,

computed with Gauss-Legendre rules (exact along AB and CD, where G~ is
constant for the PPR: eq. (35)); with drift the reduced model is integrated.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from eectl.steering.constants import (
    BLOW_UP,
    CYCLE_ATOL,
    CYCLE_PIECES,
    CYCLE_RTOL,
    CYCLE_SINGULAR_STOP,
    LEAST_SIZE,
    MAX_EVALUATIONS,
)
from eectl.steering.model import NumericModel

_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(24)


class IntegrationError(ArithmeticError):
    """The reduced model could not be integrated over a piece (e.g. it met a singularity)."""


@dataclass(frozen=True)
class State:
    """(q, q') of the robot, coordinates in the robot's order."""

    q: np.ndarray
    dq: np.ndarray


def amplitudes(U1: float, U2: float, skew: float = 1.0) -> tuple:
    """The U that `cycle_pieces` takes: (U1, U2) for a rectangle, (U1, U2, skew) for a skewed cycle."""
    return (U1, U2) if skew == 1.0 else (U1, U2, skew)


def cycle_pieces(delta: float, U) -> list[tuple[float, float, tuple[float, float]]]:
    """(t0, t1, u) of one cycle with amplitudes U = (U1, U2), from t = 0.

    ``U = (U1, U2, skew)`` with skew in (0, 1) is a skewed cycle: u2's four pieces start
    skew * delta after u1's instead of delta, so that q_a1 and q_a2 move together for a while
    and the loop in the q_a plane cuts two corners of the rectangle.  In the triangular and
    Caplygin forms a rectangle's q_b' change often has one sign only at a given q_a (for the
    PPR with q_b = q2 it is 2/9 int sin q3 / cos^2 q3 q3'^2 dt); the joint motion adds the
    bracket term - int dg1/dq3 q1' q3' dt, whose sign follows U1 U2, so that both signs
    are available.  Its duration is (3 + skew) delta.
    """
    skew = U[2] if len(U) > 2 else 1.0
    if skew == 1.0:
        return [(a * delta, b * delta, (s1 * U[0], s2 * U[1])) for a, b, (s1, s2) in CYCLE_PIECES]
    profile = ((0.0, 0.5, 1), (0.5, 1.0, -1), (2.0, 2.5, -1), (2.5, 3.0, 1))  # out, and back, in delta
    first = [(a, b, sign) for a, b, sign in profile]
    second = [(a + skew, b + skew, sign) for a, b, sign in profile]
    cuts = sorted({x for a, b, _ in first + second for x in (a, b)} | {0.0})

    def level(pieces, t):
        return next((sign for a, b, sign in pieces if a <= t < b), 0)

    out = []
    for t0, t1 in zip(cuts, cuts[1:]):
        mid = 0.5 * (t0 + t1)
        out.append((t0 * delta, t1 * delta, (level(first, mid) * U[0], level(second, mid) * U[1])))
    return out


def cycle_duration(delta: float, U) -> float:
    """The length of the cycle `cycle_pieces` gives: 4 delta for a rectangle."""
    return (3.0 + (U[2] if len(U) > 2 else 1.0)) * delta


def qa_samples(q_a, dq_a, pieces, per_piece: int = 17) -> np.ndarray:
    """q_a along consecutive pieces (t0, t1, u) of constant u from (q_a, q_a'), each a known
    quadratic: the start, then ``per_piece`` points of every piece, its ends included; (k, m)."""
    return qa_samples_many(q_a, dq_a, [pieces], per_piece)[0]


def qa_samples_many(q_a, dq_a, variants, per_piece: int = 17) -> np.ndarray:
    """`qa_samples` of several input histories with the same piece times, at once; (V, k, m)."""
    q_a = np.tile(np.asarray(q_a, dtype=float), (len(variants), 1))
    dq_a = np.tile(np.asarray(dq_a, dtype=float), (len(variants), 1))
    samples, s = [q_a[:, None, :]], np.linspace(0.0, 1.0, per_piece)[None, :, None]
    for p, (t0, t1, _) in enumerate(variants[0]):
        u, h = np.array([pieces[p][2] for pieces in variants], dtype=float), t1 - t0
        t = s * h
        samples.append(q_a[:, None, :] + dq_a[:, None, :] * t + 0.5 * u[:, None, :] * t**2)
        q_a, dq_a = q_a + dq_a * h + 0.5 * u * h * h, dq_a + u * h
    return np.concatenate(samples, axis=1)


def propagate(model: NumericModel, state: State, pieces, evaluations: int = MAX_EVALUATIONS) -> State:
    """The reduced model (8)-(9) over consecutive pieces (t0, t1, u) of constant u; where (9) is
    integrated, at most ``evaluations`` right-hand sides per piece."""
    if model.quadrature and pieces:
        (fast,) = propagate_many(model, state, [pieces])
        if fast is not None:
            return fast
    for t0, t1, u in pieces:
        state = _piece(model, state, t1 - t0, np.asarray(u, dtype=float), evaluations)
    return state


def propagate_many(model: NumericModel, state: State, variants) -> list[State | None]:
    """The end states of several input histories from one state, in one evaluation.

    ``variants`` are lists of pieces with the same times and different u
    (e.g. cycles with different U).  Triangular or Caplygin form only: f~ and
    G~ are evaluated at the Gauss nodes of every piece of every variant at
    once, each piece with the 24-point rule and with two 24-point half rules;
    None (use the adaptive rule) for a variant where they disagree (`_agree`).
    """
    a, b = list(model.active), list(model.passive)
    times = np.array([(t0, t1) for t0, t1, _ in variants[0]], dtype=float)
    h = times[:, 1] - times[:, 0]  # (P,)
    u = np.array([[piece[2] for piece in pieces] for pieces in variants], dtype=float)  # (V, P, m)
    # q_a, dq_a at the start of every piece: exact sums of the quadratic pieces
    dq_start = state.dq[a] + np.concatenate([np.zeros_like(u[:, :1]), np.cumsum(u * h[None, :, None], axis=1)], axis=1)
    step = dq_start[:, :-1] * h[None, :, None] + 0.5 * u * h[None, :, None] ** 2
    q_start = state.q[a] + np.concatenate([np.zeros_like(u[:, :1]), np.cumsum(step, axis=1)], axis=1)
    # nodes of the three rules on every piece: (P, 3, k) times from the piece's start
    lo = np.stack([np.zeros_like(h), np.zeros_like(h), h / 2], axis=1)
    hi = np.stack([h, h / 2, h], axis=1)
    s = 0.5 * (hi - lo)[..., None] * _NODES + 0.5 * (hi + lo)[..., None]
    w = 0.5 * (hi - lo)[..., None] * _WEIGHTS
    shape = s.shape  # (P, 3, k)
    S = s[None, :, :, :, None]  # (1, P, 3, k, 1)
    U = u[:, :, None, None, :]  # (V, P, 1, 1, m)
    q_a = q_start[:, :-1, None, None, :] + dq_start[:, :-1, None, None, :] * S + 0.5 * U * S**2
    dq_a = dq_start[:, :-1, None, None, :] + U * S
    count = q_a[..., 0].size
    q, dq = np.zeros((model.n, count)), np.zeros((model.n, count))
    q[a], dq[a] = q_a.reshape(-1, len(a)).T, dq_a.reshape(-1, len(a)).T  # f~, G~ do not depend on q_b, dq_b
    f, G = model.reduced(q, dq)
    f = np.broadcast_to(f, (len(b), count)).reshape((len(b), len(variants)) + shape)
    G = np.broadcast_to(G, G.shape[:2] + (count,)).reshape((len(b), len(a), len(variants)) + shape)
    acc = f + np.einsum("rmvpjk,vpm->rvpjk", G, u)  # q_b'' at every node
    dv = np.einsum("rvpjk,pjk->rvpj", acc, w)
    dp = np.einsum("rvpjk,pjk->rvpj", acc, w * (h[:, None, None] - s))
    size_v = np.einsum("rvpjk,pjk->rvpj", _size(acc), np.abs(w))[..., 0]
    size_p = np.einsum("rvpjk,pjk->rvpj", _size(acc), np.abs(w * (h[:, None, None] - s)))[..., 0]
    halves_v, halves_p = dv[..., 1] + dv[..., 2], dp[..., 1] + dp[..., 2]
    agree = _agree(dv[..., 0], halves_v, size_v) & _agree(dp[..., 0], halves_p, size_p)  # (r, V, P)
    agree = agree.all(axis=(0, 2))
    # q_b' before each piece, then q_b(end) = q_b(0) + sum_p (q_b'(before p) h_p + dp_p)
    dq_before = state.dq[b][:, None, None] + np.concatenate(
        [np.zeros_like(halves_v[..., :1]), np.cumsum(halves_v, axis=-1)[..., :-1]], axis=-1
    )
    q_b = state.q[b][:, None] + (dq_before * h + halves_p).sum(axis=-1)  # (r, V)
    dq_b = state.dq[b][:, None] + halves_v.sum(axis=-1)
    out = []
    for v in range(len(variants)):
        q_out, dq_out = state.q.astype(float).copy(), state.dq.astype(float).copy()
        q_out[a], dq_out[a], q_out[b], dq_out[b] = q_start[v, -1], dq_start[v, -1], q_b[:, v], dq_b[:, v]
        out.append(State(q_out, dq_out) if agree[v] else None)
    return out


def _agree(whole, halves, size):
    """Whether a Gauss rule and its two half rules agree: to 1e-14 of the sum of the terms' sizes
    (sum |w f|, `_size`), ten times the rounding error of the sums themselves.  A bound relative
    to the result instead fails on every integral that cancels, and halved the intervals to the
    depth limit for nothing."""
    return np.abs(whole - halves) <= 1e-14 * size


def _size(acc):
    """The size of each value of q_b'' for `_agree`: |acc|, at least LEAST_SIZE."""
    return np.maximum(np.abs(acc), LEAST_SIZE)


def _qa_along(model, state, u, s):
    """q_a and q_a' at times s (array) of a piece of constant u: quadratics."""
    a = list(model.active)
    q_a = state.q[a][:, None] + state.dq[a][:, None] * s + 0.5 * u[:, None] * s**2
    dq_a = state.dq[a][:, None] + u[:, None] * s
    return q_a, dq_a


def _piece(model, state, h, u, evaluations=MAX_EVALUATIONS):
    if h <= 0:
        return state
    a, b = list(model.active), list(model.passive)
    q_a1, dq_a1 = state.q[a] + state.dq[a] * h + 0.5 * u * h * h, state.dq[a] + u * h
    if model.quadrature:
        dv, dp = _quadratures(model, state, h, u)
        q_b1 = state.q[b] + state.dq[b] * h + dp
        dq_b1 = state.dq[b] + dv
    else:
        q_b1, dq_b1 = _integrate(model, state, h, u, evaluations)
    q, dq = state.q.copy(), state.dq.copy()
    q[a], dq[a], q[b], dq[b] = q_a1, dq_a1, q_b1, dq_b1
    return State(q, dq)


def _quadratures(model, state, h, u):
    """int_0^h G u ds and int_0^h (h - s) G u ds for a piece of length h."""
    return _adaptive(model, state, 0.0, h, h, u, 0)


def _adaptive(model, state, s0, s1, h, u, depth, whole=None):
    """Composite Gauss-Legendre on [s0, s1], halved until one rule and two half rules agree
    (``whole``: the rule on [s0, s1], known from the level above as one of its halves)."""
    mid = 0.5 * (s0 + s1)
    if whole is None:
        (whole,) = _gauss(model, state, [(s0, s1)], h, u)
    left, right = _gauss(model, state, [(s0, mid), (mid, s1)], h, u)  # both halves in one evaluation
    halves = (left[0] + right[0], left[1] + right[1])
    close = all(_agree(x, y, z).all() for x, y, z in zip(whole[:2], halves, whole[2]))
    if close or depth >= 10:
        return halves
    a = _adaptive(model, state, s0, mid, h, u, depth + 1, left)
    b = _adaptive(model, state, mid, s1, h, u, depth + 1, right)
    return a[0] + b[0], a[1] + b[1]


def _gauss(model, state, intervals, h, u):
    """Gauss-Legendre rules on the ``intervals`` [(s0, s1)] for the two integrands of the
    Caplygin quadratures, f~ and G~ evaluated at all their nodes at once: per interval
    (int G u ds, int (h - s) G u ds, (their sums of |terms|))."""
    lo, hi = np.array(intervals, dtype=float).T
    s = 0.5 * (hi - lo)[:, None] * _NODES + 0.5 * (hi + lo)[:, None]  # (k, nodes)
    w = 0.5 * (hi - lo)[:, None] * _WEIGHTS
    q_a, dq_a = _qa_along(model, state, u, s.ravel())
    q, dq = np.zeros((model.n, s.size)), np.zeros((model.n, s.size))
    q[list(model.active)], dq[list(model.active)] = q_a, dq_a  # f~, G~ do not depend on q_b, dq_b
    f, G = model.reduced(q, dq)
    acc = np.broadcast_to(f, (len(model.passive), s.size)) + np.einsum(
        "rmk,m->rk", np.broadcast_to(G, G.shape[:2] + (s.size,)), u
    )
    acc = acc.reshape(len(model.passive), *s.shape)
    out = []
    for a, wi, wp in zip(np.moveaxis(acc, 1, 0), w, w * (h - s)):
        out.append((a @ wi, a @ wp, (_size(a) @ np.abs(wi), _size(a) @ np.abs(wp))))
    return out


def coasting(model: NumericModel, state: State, horizon: float):
    """The state after a coast (u = 0) of any length in [0, horizon] from ``state`` (q_a at rest),
    as a function of the length: (9) integrated once, DOP853's dense output between its steps."""
    if model.quadrature or horizon <= 0:
        return lambda tau: propagate(model, state, [(0.0, tau, (0.0, 0.0))])
    b = list(model.passive)
    path, reached = _integrate(model, state, horizon, np.zeros(model.m), dense=True)

    def at(tau):
        if tau > reached:
            raise IntegrationError(f"the coast could not be integrated beyond {reached:.6g} s")
        y = path(max(tau, 0.0))
        q, dq = state.q.astype(float).copy(), state.dq.astype(float).copy()
        q[b], dq[b] = y[: len(b)], y[len(b) :]
        return State(q, dq)

    return at


def _integrate(model, state, h, u, limit=MAX_EVALUATIONS, dense=False):
    """q_b and q_b' after time h by integrating (9) along the known q_a(t) (the right-hand side
    in plain floats: DOP853 calls it thousands of times); with ``dense``, (q_b, q_b') as a
    function of the time instead, and the time up to which it holds (short of h where the solver
    failed: q_b' blew up)."""
    a, b = list(model.active), list(model.passive)
    r = len(b)
    q0, dq0, u_ = state.q.tolist(), state.dq.tolist(), [float(x) for x in u]
    along = [(i, q0[i], dq0[i], x) for i, x in zip(a, u_)]  # q_a(t) = q0 + dq0 t + u t^2 / 2
    evaluations = [0]

    def point(t, y):  # (q, dq) at time t, with (q_b, q_b') = y
        q, dq, y = list(q0), list(dq0), y.tolist()
        for i, q_i, dq_i, u_i in along:
            q[i], dq[i] = q_i + dq_i * t + 0.5 * u_i * t * t, dq_i + u_i * t
        for k, i in enumerate(b):
            q[i], dq[i] = y[k], y[r + k]
        return q, dq

    def rhs(t, y):
        q, dq = point(t, y)
        evaluations[0] += 1
        if evaluations[0] > limit:
            raise IntegrationError(f"(9) is stiff along the plan: {limit:,} steps' worth at t = {t:.6g} s")
        det, qdd_b = model.at(q, dq, u_)
        if not abs(det) > CYCLE_SINGULAR_STOP:
            raise IntegrationError(
                f"the motion meets the singular set of (5) at t = {t:.6g} s "
                f"(normalized |det| < {CYCLE_SINGULAR_STOP:g})"
            )
        return np.array([dq[i] for i in b] + qdd_b)

    y0 = np.concatenate([state.q[b], state.dq[b]])
    sol = solve_ivp(rhs, (0.0, h), y0, method="DOP853", rtol=CYCLE_RTOL, atol=CYCLE_ATOL, dense_output=dense)
    if dense and sol.t[-1] > 0 and np.all(np.isfinite(sol.y[:, -1])):
        return sol.sol, sol.t[-1] if sol.success else sol.t[-2]
    if not sol.success or not np.all(np.isfinite(sol.y[:, -1])):
        raise IntegrationError(_failure(model, sol, point))
    return sol.y[:r, -1], sol.y[r:, -1]


def _failure(model, sol, point) -> str:
    """Why DOP853 stopped: where |q_b'| had passed BLOW_UP on its last step, that it grows
    without bound there, and how near the singular set of (5); else the solver's own message."""
    r = len(model.passive)
    t, velocity = sol.t[-1], sol.y[r:, -1]
    if not np.all(np.abs(velocity) > BLOW_UP):
        return sol.message
    near = abs(model.det_at(point(t, sol.y[:, -1])[0]))
    return (
        f"q_b' grows without bound (q_b' = {', '.join(f'{v:.3g}' for v in velocity)} after {t:.6g} s of a piece, "
        f"where the normalized |det (5)| is {near:.3g})"
    )
