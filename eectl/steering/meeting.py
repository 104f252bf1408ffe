"""Phase 2 in the general form (8)-(9): a cycle, a coast, a cycle, met in the middle.

With drift that depends on q_b', a coast (u = 0, q_a at rest) changes q_b' as well as q_b (the 3R
with q_b = q1: q1'' = a(q_a) q1'^2), and what a cycle does depends on the q_b' it starts with.  A
move from rest to rest then needs cycles of opposite effect where most cycles from rest change
q_b' one way.  The plan here: a first cycle A (or none), a coast of free length tau, a last
cycle B that ends at (q_b^d, 0).

Forward from the state after phase 1, every A of a grid ends somewhere in the (q_b, q_b') plane
and coasts along an orbit of that plane.  Backward from the goal, the cycles B of a grid line
(U1 and skew fixed, U2 varying) start on a curve of that plane.  Where an orbit crosses a curve,
the crossing gives (tau, U2), which Newton's method on the accurate integration of (9) then
refines.  The search integrates all the cycles and coasts of a grid at once, by the classical
Runge-Kutta rule with fixed steps (one numpy evaluation of f~ and G~ for every variant at each
stage); only the refinement integrates one motion accurately (`cycle.propagate`).  Where no
crossing refines, `coasts.met` tries shorter cycles (SHORTER).
"""

from __future__ import annotations

import numpy as np

from eectl.steering.constants import (
    BRAKE_POINTS,
    COARSE,
    COAST_HORIZON,
    COAST_STEPS,
    CYCLE_STEPS,
    FAR,
    LEVELS,
    NEWTON_STEPS,
    REFINE_EVALUATIONS,
    REFINED,
    SHARP_POINTS,
    SHARPEN,
    SKEWS,
    SPEED_CAP,
)
from eectl.steering.cycle import IntegrationError, State, amplitudes, coasting, cycle_pieces, propagate
from eectl.steering.model import NumericModel


def meet(model: NumericModel, state: State, p_goal: float, delta: float, U_max, tol: float, clearance: float):
    """(A or None, tau, B): from ``state`` (q_a at rest) to q_b = p_goal at rest, each cycle a
    U = (U1, U2[, skew]) for `cycle_pieces` with |U_i| <= U_max_i, clear of the singular set of (5)
    by ``clearance``; None when no crossing of the search refines to within ``tol``, `NoCrossing`
    when the search finds none."""
    b = model.passive[0]
    U_max = np.asarray(U_max, dtype=float)
    goal = _at_goal(model, state, p_goal)
    levels = [0.0, *_signed(LEVELS)]
    firsts = [(x * U_max[0], y * U_max[1], skew) for skew in SKEWS for x in levels for y in levels if x or y]
    lines = [(x * U_max[0], skew) for skew in SKEWS for x in levels]
    U2s = np.linspace(-1.0, 1.0, BRAKE_POINTS) * U_max[1]
    brakes = [(U1, x, skew) for U1, skew in lines for x in U2s]
    with np.errstate(all="ignore"):
        ends = _cycle_ends(model, [state] * len(firsts) + [goal] * len(brakes), firsts + brakes, len(firsts), delta)
        ends[ends[:, 2] <= clearance] = np.nan
        firsts = [None, *firsts]  # the coast from the state itself, then after each first cycle
        orbits = _orbits(model, state, ends[: len(firsts) - 1], clearance)
        speed = SPEED_CAP * np.nanmax(np.abs(orbits[:, 0, 1]), initial=abs(state.dq[b]))
        orbits[~(np.abs(orbits[..., 1]) <= speed)] = np.nan  # blown up, or too fast for a last cycle
        curves = ends[len(firsts) - 1 :, :2].reshape(len(lines), len(U2s), 2)
        curves[~(np.abs(curves[..., 1]) <= speed)] = np.nan
        crossings = [(i, tau, j, U2s[l], U2s[l + 1]) for i, tau, j, l, _ in _crossings(orbits, curves)]
        if not crossings:
            raise NoCrossing
        crossings.sort(key=lambda c: (c[0] > 0) + c[1] / (4 * delta))  # the shortest maneuvers first
        crossings = _sharpened(model, goal, delta, orbits, lines, crossings[:REFINED], clearance, speed)
    starts = {}
    for i, tau, j, U2 in crossings:
        if i not in starts:
            try:
                starts[i] = state if i == 0 else propagate(model, state, cycle_pieces(delta, amplitudes(*firsts[i])))
            except IntegrationError:
                starts[i] = None
        tau += (0.0 if i == 0 else _rest(delta, firsts[i])) + _rest(delta, lines[j])  # the cycles' padding
        found = starts[i] and _refine(model, starts[i], goal, delta, U_max, lines[j], tau, U2, tol)
        if found:
            return (None if i == 0 else amplitudes(*firsts[i])), found[0], found[1]
    return None


class NoCrossing(Exception):
    """No orbit of the search crosses a curve: no cycle, coast and cycle of this length meets the
    goal's stopping set."""


def again(model, state, p_goal, delta, U_max, last, tau, tol):
    """(tau, B): the coast from ``state`` and its last cycle, of the shape of ``last``, solved again
    from the coast's old length ``tau`` and ``last`` (`_refine`); None if that fails."""
    goal, line = _at_goal(model, state, p_goal), (last[0], last[2] if len(last) > 2 else 1.0)
    return _refine(model, state, goal, delta, np.asarray(U_max, dtype=float), line, tau, last[1], tol)


def _at_goal(model, state, p_goal):
    """The goal at rest: q_a as in ``state``, q_b = p_goal."""
    return State(np.where(np.arange(model.n) == model.passive[0], p_goal, state.q.astype(float)), np.zeros(model.n))


def _signed(levels):
    return [s * x for x in levels for s in (1.0, -1.0)]


def _rest(delta, U):
    """How much shorter than a rectangle the cycle (..., skew) is: (1 - skew) delta."""
    return (1.0 - U[-1]) * delta


def _cycle_ends(model, starts, cycles, forward, delta):
    """(V, 3): (q_b, q_b', margin) after each cycle (U1, U2, skew) from its start state, the first
    ``forward`` of them forward in time, the others backward (from where they end to where they
    start), all in one `_flow`.  Every cycle runs on the grid of pieces of delta / 2 (SKEWS are
    multiples of 1/2); a skewed one, shorter, is padded with a rest of u = 0: after it forward,
    before it backward (so that the padding is part of the coast between the cycles)."""
    b, slots = model.passive[0], 8
    u = np.zeros((len(cycles), slots, model.m))
    for v, U in enumerate(cycles):
        for t0, t1, ui in cycle_pieces(delta, amplitudes(*U)):
            k0, k1 = round(2 * t0 / delta), round(2 * t1 / delta)
            if abs(k0 - 2 * t0 / delta) > 1e-9 or abs(k1 - 2 * t1 / delta) > 1e-9:
                raise ValueError(f"cycle {U} is not on the grid of delta / 2")
            u[v, k0:k1] = ui
        if v >= forward:  # backward: the cycle's last piece first, the padding last
            own = slots - round(2 * _rest(delta, U) / delta)
            u[v, :own] = u[v, :own][::-1].copy()
    q = np.stack([x.q.astype(float) for x in starts], axis=1)
    dq = np.stack([x.dq.astype(float) for x in starts], axis=1)
    direction = np.where(np.arange(len(cycles)) < forward, 1.0, -1.0)
    pieces = [(delta / 2, u[:, k].T) for k in range(slots)]
    q, dq, margin = _flow(model, q, dq, pieces, CYCLE_STEPS, direction)
    return np.stack([q[b], dq[b], margin], axis=1)


def _orbits(model, state, ends, clearance):
    """The (q_b, q_b') of the coasts (u = 0) from ``state`` itself and from each of ``ends`` (q_b,
    q_b' at the end of a first cycle, q_a back at rest), at every Runge-Kutta step of
    COAST_STEPS a second up to COAST_HORIZON: (1 + E, K, 2), NaN from where it meets the singular
    set of (5) or stops being finite."""
    b = model.passive[0]
    q = np.repeat(state.q.astype(float)[:, None], 1 + len(ends), axis=1)
    dq = np.repeat(state.dq.astype(float)[:, None], 1 + len(ends), axis=1)
    q[b, 1:], dq[b, 1:] = ends[:, 0], ends[:, 1]
    ok = np.isfinite(q[b]) & np.isfinite(dq[b])
    samples = int(COAST_HORIZON * COAST_STEPS)
    watch = model.det_depends_on_passive  # else det (5) stays as it is while q_a rests
    if not watch:
        ok &= np.abs(model.det(q[:, :1]))[0] > clearance
    orbit = np.full((q.shape[1], samples + 1, 2), np.nan)
    orbit[ok, 0] = np.stack([q[b], dq[b]], axis=1)[ok]
    for k in range(1, samples + 1):
        q, dq, margin = _flow(model, q, dq, [(1 / COAST_STEPS, np.zeros((model.m, 1)))], COAST_STEPS, watch=watch)
        ok &= margin > clearance
        orbit[ok, k] = np.stack([q[b], dq[b]], axis=1)[ok]
    return orbit


def _sharpened(model, goal, delta, orbits, lines, crossings, clearance, speed):
    """[(first, tau, line, U2)]: the crossings (first, tau, line, U2 below, U2 above) found again
    SHARPEN times on SHARP_POINTS cycles between their U2 below and above (a curve's samples can
    lie far apart, where the cycles spin q_b); those whose orbit no longer crosses are dropped."""
    for _ in range(SHARPEN):
        subs = [np.linspace(lo, hi, SHARP_POINTS) for *_, lo, hi in crossings]
        cycles = [(lines[j][0], x, lines[j][1]) for (_, _, j, _, _), sub in zip(crossings, subs) for x in sub]
        ends = _cycle_ends(model, [goal] * len(cycles), cycles, 0, delta) if cycles else np.zeros((0, 3))
        ends[(ends[:, 2] <= clearance) | ~(np.abs(ends[:, 1]) <= speed)] = np.nan
        again = []
        for (i, tau, j, _, _), sub, curve in zip(crossings, subs, ends[:, :2].reshape(-1, SHARP_POINTS, 2)):
            hits = _hits(orbits[i][None], curve[None])
            if hits:
                _, k, _, l, t, u = min(hits, key=lambda h: abs((h[1] + h[4]) / COAST_STEPS - tau))
                again.append((i, (k + t) / COAST_STEPS, j, sub[l], sub[l + 1], sub[l] + u * (sub[l + 1] - sub[l])))
        crossings = [c[:5] for c in again]
    return [(i, tau, j, U2) for i, tau, j, _, _, U2 in again] if crossings else []


def _crossings(orbits, curves):
    """[(first, tau, line, segment, u)]: where an orbit crosses a curve's segment, a fraction u
    along it; tau is the coast's length there (s).  The orbits' samples (one per Runge-Kutta
    step) are taken COARSE at a time first, then the crossing is found again on the steps of the
    coarse segment that crossed."""
    out = []
    for first, k, line, l, t, u in _hits(orbits[:, ::COARSE], curves):
        fine = _hits(orbits[first, COARSE * k : COARSE * (k + 1) + 1][None], curves[line, l : l + 2][None])
        tau = (COARSE * k + (fine[0][1] + fine[0][4] if fine else COARSE * t)) / COAST_STEPS
        out.append((first, tau, line, l, fine[0][5] if fine else u))
    return out


def _hits(paths, curves):
    """[(path, segment, curve, segment, t, u)]: every crossing of a segment of ``paths`` (P, K, 2)
    with one of ``curves`` (C, L, 2), at fractions t and u along them (NaN samples break them)."""
    P0, P1 = paths[:, :-1].reshape(-1, 2), paths[:, 1:].reshape(-1, 2)
    Q0, Q1 = curves[:, :-1].reshape(-1, 2), curves[:, 1:].reshape(-1, 2)
    ip = np.flatnonzero(np.isfinite(P0).all(1) & np.isfinite(P1).all(1) & (np.abs(P1 - P0).sum(1) > 0))
    iq = np.flatnonzero(np.isfinite(Q0).all(1) & np.isfinite(Q1).all(1))
    out = []
    r, s = P1[ip] - P0[ip], Q1[iq] - Q0[iq]
    for chunk in range(0, len(ip) if len(iq) else 0, 2048):
        sl = slice(chunk, chunk + 2048)
        d = P0[ip[sl], None, :] - Q0[None, iq, :]
        den = r[sl, None, 0] * s[None, :, 1] - r[sl, None, 1] * s[None, :, 0]
        t = (s[None, :, 0] * d[..., 1] - s[None, :, 1] * d[..., 0]) / den
        u = (r[sl, None, 0] * d[..., 1] - r[sl, None, 1] * d[..., 0]) / den
        hit = (den != 0) & (t >= 0) & (t <= 1) & (u >= 0) & (u <= 1)
        for x, y in zip(*np.nonzero(hit)):
            path, k = divmod(int(ip[chunk + x]), paths.shape[1] - 1)
            curve, l = divmod(int(iq[y]), curves.shape[1] - 1)
            out.append((path, k, curve, l, float(t[x, y]), float(u[x, y])))
    return out


def _refine(model, start, goal, delta, U_max, line, tau, U2, tol):
    """(tau, B) by Newton's method on the accurate integration, from the search's crossing: the
    coast from ``start`` (integrated once, `coasting`) and the last cycle of ``line`` = (U1, skew).
    The Jacobian by forward differences, then Broyden's updates (one integration a step; the
    differences again where an updated one leads astray); each step is halved until it shrinks
    the residual, at most 4 times.  None if it does not, if from the third step on a step does not
    halve it, or after NEWTON_STEPS or REFINE_EVALUATIONS."""
    b = model.passive[0]
    horizon = 1.5 * tau + 4 * delta  # room for Newton's steps
    lo, hi = np.array([0.0, -U_max[1]]), np.array([horizon, U_max[1]])
    h = 1e-7 * np.array([max(1.0, tau), U_max[1]])
    try:
        coast = coasting(model, start, horizon)
        calls = iter(range(REFINE_EVALUATIONS))

        def residual(x):
            if next(calls, None) is None:
                raise _Spent
            end = propagate(model, coast(x[0]), cycle_pieces(delta, amplitudes(line[0], x[1], line[1])))
            return np.array([end.q[b] - goal.q[b], end.dq[b]])

        def jacobian(x, r):
            steps = np.where(x + h > hi, -h, h)
            return np.column_stack([(residual(x + np.eye(2)[i] * steps[i]) - r) / steps[i] for i in range(2)])

        x = np.clip([tau, U2], lo, hi)
        r = residual(x)
        if np.linalg.norm(r) > FAR:
            return None
        J, fresh = jacobian(x, r), True
        for k in range(NEWTON_STEPS + 1):
            if np.abs(r).max() <= tol:  # also after the last step
                return float(x[0]), amplitudes(line[0], float(x[1]), line[1])
            if k == NEWTON_STEPS:
                return None
            step = np.linalg.solve(J, -r)
            for _ in range(5):
                trial = np.clip(x + step, lo, hi)
                rt = residual(trial)
                if np.linalg.norm(rt) < np.linalg.norm(r):
                    break
                step = step / 2
            else:
                if fresh:
                    return None
                J, fresh = jacobian(x, r), True  # Broyden's update led astray: differences again
                continue
            if k >= 2 and np.linalg.norm(rt) > 0.5 * np.linalg.norm(r):
                return None  # not converging the way Newton's method does near a root
            dx = trial - x
            J, fresh = J + np.outer(rt - r - J @ dx, dx) / (dx @ dx), False  # Broyden's update
            x, r = trial, rt
    except (IntegrationError, np.linalg.LinAlgError, _Spent):
        return None


class _Spent(Exception):
    """A refinement took its REFINE_EVALUATIONS integrations."""


def flow_many(model, state, variants, per_second=CYCLE_STEPS, backward=False):
    """(q, q', margin) at the end of each input history of ``variants`` (lists of pieces (t0, t1, u);
    [] for none) from ``state``, (n, V), (n, V), (V,): `_flow` over the variants that share their
    piece times at once (from the end back to the start with ``backward``).  A variant the drift
    blows up ends with non-finite values (and margin 0), silently: its caller drops it."""
    q = np.repeat(state.q.astype(float)[:, None], len(variants), axis=1)
    dq = np.repeat(state.dq.astype(float)[:, None], len(variants), axis=1)
    margin = np.full(len(variants), np.inf)
    groups = {}
    for i, pieces in enumerate(variants):
        groups.setdefault(tuple((t0, t1) for t0, t1, _ in pieces), []).append(i)
    for times, index in groups.items():
        if times:
            u = np.array([[u for _, _, u in variants[i]] for i in index], dtype=float).T  # (m, P, V)
            pieces = [(t1 - t0, u[:, p]) for p, (t0, t1) in enumerate(times)]
            if backward:
                pieces = pieces[::-1]
            with np.errstate(all="ignore"):
                q[:, index], dq[:, index], margin[index] = _flow(
                    model, q[:, index], dq[:, index], pieces, per_second, -1.0 if backward else 1.0
                )
    return q, dq, margin


def _flow(model, q, dq, pieces, per_second, direction=1.0, watch=True):
    """(q, q', margin) after ``pieces`` [(h, u of shape (m, V) or (m, 1))] from q, q' of shape
    (n, V): (8)-(9) with q_a'' = u by the classical Runge-Kutta rule, ``per_second`` steps a
    second, forward in time, or backward where ``direction`` (a number, or one per column) is -1.
    margin (V,): the smallest normalized |det (5)| at the steps, 0 where det changes sign or the
    state is not finite; without ``watch``, det (5) is not evaluated (margin inf)."""
    a, b, r = list(model.active), list(model.passive), model.n - model.m
    sign = np.sign(model.det(q)) if watch else None
    margin = np.broadcast_to(np.abs(model.det(q)) if watch else np.inf, q.shape[1:])

    def accel(q, dq):
        f, G = model.reduced(q, dq)
        qdd = known.copy()
        qdd[b] = f.reshape(r, -1) + (G * u[None]).sum(axis=1)
        return qdd

    for h, u in pieces:
        known = np.zeros_like(q)
        known[a] = u  # q_a'' = u; the rows of q_b'' are filled in by accel
        steps = max(1, int(np.ceil(h * per_second - 1e-9)))
        dt = direction * h / steps
        for _ in range(steps):
            k1v, k1a = dq, accel(q, dq)
            k2v = dq + 0.5 * dt * k1a
            k2a = accel(q + 0.5 * dt * k1v, k2v)
            k3v = dq + 0.5 * dt * k2a
            k3a = accel(q + 0.5 * dt * k2v, k3v)
            k4v = dq + dt * k3a
            k4a = accel(q + dt * k3v, k4v)
            q = q + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
            dq = dq + dt / 6 * (k1a + 2 * k2a + 2 * k3a + k4a)
            if watch:
                now = model.det(q)
                margin = np.minimum(margin, np.where(np.sign(now) == sign, np.abs(now), 0.0))
    finite = np.isfinite(q).all(axis=0) & np.isfinite(dq).all(axis=0)
    return q, dq, np.where(finite, margin, 0.0)
