"""Phase 1, Sect. 5: q_a to q_a^d with zero velocity under |u_i| <= gamma_i.

The paper's law (30), u_i = -gamma_i sign(e_i + 2 gamma_i v_i |v_i|) with
e_i = q_ai - q_ai^d, switches on the curve e = -2 gamma v|v|.  The
time-optimal switching curve of a double integrator under |u| <= gamma is
e = -v|v| / (2 gamma), the only curve along which a single arc of u = +-gamma
reaches the origin; the two agree only for gamma = 1/2.  For any other gamma
the printed law slides along its curve (chattering, needing |u| = 1/(4 gamma)
there), so eectl uses the time-optimal law, whose switching and arrival times
are known in closed form.
"""

from __future__ import annotations

import math

from eectl.steering.constants import SAME_TIME


def bang_bang(e: float, v: float, gamma: float) -> list[tuple[float, float]]:
    """Time-optimal pieces (duration, u) taking (e, v) to (0, 0) under |u| <= gamma.

    Above the switching curve (e + v|v|/(2 gamma) > 0) u = -gamma first, then
    +gamma; below it the mirror image; on it a single arc.
    """
    if gamma <= 0:
        raise ValueError("gamma must be positive")
    sigma = e + v * abs(v) / (2 * gamma)
    if abs(e) < 1e-15 and abs(v) < 1e-15:
        return []
    if abs(sigma) <= 1e-15 * max(1.0, abs(e)):
        return [(abs(v) / gamma, -math.copysign(gamma, v))]
    s = 1.0 if sigma > 0 else -1.0
    # arc 1 with u = -s gamma until the velocity v_s with v_s^2 = s gamma e + v^2 / 2
    v_s = -s * math.sqrt(s * gamma * e + v * v / 2)
    t1 = (v - v_s) / (s * gamma)
    t2 = abs(v_s) / gamma
    return [(t1, -s * gamma), (t2, s * gamma)]


def phase1_pieces(q_a0, dq_a0, q_ad, gammas) -> list[tuple[float, float, tuple[float, ...]]]:
    """The phase-1 input history as pieces (t0, t1, u), all coordinates moving at once."""
    per_coordinate = [bang_bang(x - xd, v, g) for x, v, xd, g in zip(q_a0, dq_a0, q_ad, gammas)]
    times = {0.0}
    for pieces in per_coordinate:
        t = 0.0
        for duration, _ in pieces:
            t += duration
            times.add(t)
    merged = [0.0]
    for t in sorted(times)[1:]:  # times apart by rounding alone are one (the later)
        if t - merged[-1] > SAME_TIME * max(1.0, t):
            merged.append(t)
        elif len(merged) > 1:  # the start stays at 0
            merged[-1] = t
    out = []
    for t0, t1 in zip(merged, merged[1:]):
        mid = (t0 + t1) / 2
        out.append((t0, t1, tuple(_value_at(pieces, mid) for pieces in per_coordinate)))
    return out


def _value_at(pieces, t):
    start = 0.0
    for duration, u in pieces:
        if start <= t < start + duration:
            return u
        start += duration
    return 0.0


def straight_gains(q_a0, q_ad, gammas) -> list[float]:
    """Bounds under which, from rest, every coordinate of q_a arrives at once: q_a then moves on
    the segment to q_a^d (each gamma_i in proportion to its distance, the slowest at its bound)."""
    distances = [abs(xd - x) for x, xd in zip(q_a0, q_ad)]
    rate = min((g / d for g, d in zip(gammas, distances) if d > 0), default=None)
    return list(gammas) if rate is None else [d * rate if d > 0 else g for g, d in zip(gammas, distances)]
