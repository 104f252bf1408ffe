"""The accessibility rank condition at rest, numerically from the model (4), for any n - m.

At an equilibrium x^e = (q^e, 0) the proof of Prop. 3 gives g_i = (0_n; g^_i),
[f, g_i] = (-g^_i; 0_n), [g_j, [f, g_k]] = (0_n; 0_m; psi~_jk) and
[f, [g_j, [f, g_k]]] = (-(0_m; psi~_jk); 0_n), with psi~_jk in R^(n - m) of (27)
(README, "n - m = r > 1"; tests/test_verdicts.py checks these against the symbolic
brackets), and f(x^e) = 0.  The rank of f, g_i and these brackets is therefore
2m + 2 rank[psi~_jk, j <= k], which needs no symbolic Lie bracket: g~, the velocity
Hessian of f~ and the derivatives of g~ come from solving (4) at each configuration
(batched), the derivatives from the derivative of (4) with the model's derivatives by central
differences (step 1e-5, error about 1e-10; `psi_from_solves`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eectl.analysis.linearization import Linearization
from eectl.model.memo import per_object
from eectl.model.numeric import file_model
from eectl.model.trigform import is_zero

#: Points of the fixed grid (about this many in all, not --grid).
ACCESSIBILITY_POINTS = 4096
#: Central-difference step for the derivatives of g~ (rad or m).
STEP = 1e-5
#: A singular value of [psi~_jk] counts towards the rank above this fraction of the size of the
#: terms that make psi~ up (their cancellation leaves about 1e-10 of it where psi~ is zero).
RANK_TOLERANCE = 1e-7
#: ... of at least this fraction of the median size over the points ranked together.
SIZE_FLOOR = 1e-3
#: Equilibria at which the rank is taken under gravity, at most.
EQUILIBRIA = 12


@dataclass(frozen=True)
class AccessibilityResult:
    """The rank condition at the regular rest configurations (q, 0) of a fixed grid, or at the
    equilibria found where gravity makes f~(q, 0) != 0; ``reason`` says how, where it is not the grid."""

    generic_rank: int  # the largest rank found: the rank off a proper analytic subset
    state_dimension: int
    fraction_full: float  # of the regular grid points (or of the equilibria found)
    points: int  # regular grid points (or equilibria found)
    verdict: str
    reason: str | None = None


@per_object(maxsize=32)
def model_of(dyn):
    """(q, dq) -> B, h = c + e, J^T as arrays (n, n, P), (n, 1, P), (n, m, P), each evaluation
    remembered: every partition of a robot evaluates the model at the same rest points, shifted
    points and velocity directions (`psi_from_solves`), and only the solves differ."""
    return _Remembered(file_model(dyn))


class _Remembered:
    """A compiled model with its last evaluations kept by the bytes of (q, dq), oldest out first
    beyond BUDGET bytes of values (n = 6 on the accessibility grid: about 2 MB an evaluation)."""

    BUDGET = 256 * 2**20

    def __init__(self, compiled):
        self.compiled, self.values, self.size = compiled, {}, 0

    def ready(self) -> None:
        """Compile the model now (before a fork: the workers inherit it)."""
        self.compiled.ready()

    def __call__(self, q, dq):
        key = (q.shape, q.tobytes(), dq.tobytes())
        if key in self.values:
            return self.values[key]
        value = self.compiled(*q, *dq)
        size = sum(x.nbytes for x in value)
        while self.values and self.size + size > self.BUDGET:
            self.size -= sum(x.nbytes for x in self.values.pop(next(iter(self.values))))
        if size <= self.BUDGET:
            self.values[key], self.size = value, self.size + size
        return value


def reduced_qbdd(lin: Linearization, q: np.ndarray, dq: np.ndarray, u: np.ndarray) -> np.ndarray:
    """q_b'' of (4) with q_a'' = u at the points (columns) of q, dq, u: shapes (n, P), (n, P), (m, P)."""
    return solve_qbdd(model_of(lin.dynamics), lin.active, lin.passive, q, dq, u)


def psi_numeric(lin: Linearization, q: np.ndarray, with_size=False) -> np.ndarray:
    """psi~_jk(q), j <= k, at rest: shape (r, m (m + 1) / 2, P), by solves of (4) (`psi_from_solves`)."""
    dyn = lin.dynamics
    return psi_from_solves(model_of(dyn), dyn.n, dyn.m, lin.active, lin.passive, q, with_size)


def solve_qbdd(model, active, passive, q, dq, u) -> np.ndarray:
    """q_b'' of (4) with q_a'' = u, from ``model(q, dq) -> (B, h, J^T)`` batched over the columns:
    (r, P), or (r, P, K) for K inputs u of shape (m, P, K) at once (one model evaluation)."""
    B, h, JT = model(q, dq)
    several = u.ndim == 3
    u = u if several else u[..., None]
    rhs = np.einsum("ijp,jpk->pik", B[:, list(active)], u) + np.moveaxis(h, -1, 0)
    x = np.moveaxis(_solve(_matrix(B, JT, passive), rhs)[:, JT.shape[1] :], 0, 1)
    return x if several else x[..., 0]


def _matrix(B, JT, passive) -> np.ndarray:
    """The matrix [J^T | -B_b] of (4) (and of (5)) at each point, (P, n, n): [J^T | -B_b] [F; q_b''] = B_a u + h."""
    return np.moveaxis(np.concatenate([JT, -B[:, list(passive)]], axis=1), -1, 0)


def _solve(M, rhs) -> np.ndarray:
    """x = (F, q_b'') of M x = rhs, (P, n, K), every right-hand side of a point with one
    factorization (NaN at an exactly singular point)."""
    with np.errstate(all="ignore"):
        try:
            return np.linalg.solve(M, rhs)
        except np.linalg.LinAlgError:  # an exactly singular point: NaN there, the others solved
            exact = np.abs(np.linalg.det(M)) > 0
            x = np.full(rhs.shape, np.nan)
            x[exact] = np.linalg.solve(M[exact], rhs[exact])
            return x


def psi_from_solves(model, n: int, m: int, active, passive, q: np.ndarray, with_size=False) -> np.ndarray:
    """psi~_jk(q) of (27) from solves of (4) with ``model(q, dq) -> (B, h, J^T)`` (batched over
    the columns), two solves per point with one matrix M = [J^T | -B_b]; ``with_size``: also the
    sum of the magnitudes of the terms that make up each value, against which a value is zero (the
    terms of a psi~ that vanishes identically cancel to rounding, about 1e-10 of their size):

    - x = (F, q_b'') for u = 0 and u = e_1..e_m at rest (f~(q, 0) and G~), and for u = 0 at unit
      velocity directions (the velocity Hessian of f~, which is quadratic in q');
    - dx/dq_i = M^-1 (d rhs/dq_i - dM/dq_i x) for the rest columns, with dM/dq_i and d rhs/dq_i
      by central differences of the model (step STEP, error about 1e-10).
    """
    P = q.shape[1]
    a, b = list(active), list(passive)
    order = a + b
    zero = np.zeros((n, P))

    def at_rest(qq):  # M and the right-hand sides of u = 0, e_1..e_m at rest: (P, n, n), (P, n, m + 1)
        B, h, JT = model(qq, zero)
        return _matrix(B, JT, passive), np.moveaxis(np.concatenate([h, h + B[:, a]], axis=1), -1, 0)

    # velocity directions, in (a, b) order: e_s, then e_s + e_t (s < t)
    directions = [[s] for s in order] + [[s, t] for i, s in enumerate(order) for t in order[i + 1 :]]
    moving = []
    for d in directions:
        dq = zero.copy()
        dq[d] = 1.0
        moving.append(model(q, dq)[1])  # h(q, d), (n, 1, P)
    M, rest = at_rest(q)
    x = _solve(M, np.concatenate([rest, np.moveaxis(np.concatenate(moving, axis=1), -1, 0)], axis=2))
    derivatives = []
    for i in range(n):
        step = np.zeros((n, 1))
        step[i] = STEP
        (M_plus, rest_plus), (M_minus, rest_minus) = at_rest(q + step), at_rest(q - step)
        derivatives.append((rest_plus - rest_minus - (M_plus - M_minus) @ x[..., : m + 1]) / (2 * STEP))
    dx = _solve(M, np.concatenate(derivatives, axis=2))  # (P, n, n (m + 1))
    qbdd = np.moveaxis(x[:, m:], 0, 1)  # (r, P, K)
    f0, G = qbdd[..., 0], np.moveaxis(qbdd[..., 1 : m + 1] - qbdd[..., :1], 2, 1)  # (r, P), (r, m, P)
    moved = qbdd[..., m + 1 :] - f0[..., None]  # f~(q, d) - f~(q, 0), (r, P, directions)
    dG = []  # dG[i]: dG~/dq_i, (r, m, P)
    for i in range(n):
        part = np.moveaxis(dx[:, m:, i * (m + 1) : (i + 1) * (m + 1)], 0, 1)  # (r, P, m + 1)
        dG.append(np.moveaxis(part[..., 1:] - part[..., :1], 2, 1))
    # velocity Hessian of f~ (quadratic in q'), in (a, b) order: H[c, s, t] = d2 f~_c / dq'_s dq'_t / 2
    H = np.empty((f0.shape[0], n, n, P))
    pair = n
    for s in range(n):
        H[:, s, s] = moved[..., s]
        for t in range(s + 1, n):
            H[:, s, t] = H[:, t, s] = (moved[..., pair] - moved[..., s] - moved[..., t]) / 2
            pair += 1
    g_hat = np.concatenate([np.eye(m)[:, :, None].repeat(P, 2), G], axis=0)  # (n, m, P): columns g^_i
    out, sizes = [], []
    for j in range(m):
        for k in range(j, m):
            terms = [dG[a[j]][:, k], dG[a[k]][:, j]]
            terms += [dG[b[l]][:, k] * G[l, j] + dG[b[l]][:, j] * G[l, k] for l in range(len(b))]
            terms.append(-2 * np.einsum("cstp,sp,tp->cp", H, g_hat[:, k], g_hat[:, j]))
            out.append(sum(terms))
            sizes.append(sum(np.abs(x) for x in terms))
    psi = np.stack(out, 1)
    return (psi, np.stack(sizes, 1)) if with_size else psi


def ranks_at_rest(lin: Linearization, q: np.ndarray) -> np.ndarray:
    """2m + 2 rank[psi~_jk(q)] at the configurations (columns) of q: the rank of f, g_i and the
    brackets of Prop. 3's basis at an equilibrium; -1 where a value is not finite."""
    psi, size = (np.moveaxis(x, -1, 0) for x in psi_numeric(lin, q, with_size=True))  # (P, r, pairs)
    finite = np.isfinite(psi).all(axis=(1, 2)) & np.isfinite(size).all(axis=(1, 2))
    s = np.linalg.svd(np.where(finite[:, None, None], psi, 0.0), compute_uv=False)
    scale = np.where(finite, size.max(axis=(1, 2), initial=0.0), 0.0)  # the terms' size: what rounding leaves
    if finite.any():  # ... with a floor where the terms themselves nearly vanish (the differences' error does not)
        scale = np.maximum(scale, SIZE_FLOOR * np.median(scale[finite]))
    rank = (s > RANK_TOLERANCE * np.maximum(1e-300, scale[:, None])).sum(axis=1)
    return np.where(finite, 2 * lin.dynamics.m + 2 * rank, -1)


def accessibility_rank(lin: Linearization, points: np.ndarray) -> list[int]:
    """`ranks_at_rest` at configurations given as rows (p, n)."""
    return [int(r) for r in ranks_at_rest(lin, np.atleast_2d(points).T.astype(float))]


def conserved_momentum(dyn) -> str | None:
    """Why the robot is not accessible, exactly, where its structure says so: a coordinate q_i that
    neither B, U nor the input map depend on, and that no input pushes (J's column i is zero), keeps
    its momentum (B q')_i = dL/dq_i' (Lagrange's equation i reads d/dt dL/dq_i' = 0); the states
    reached from rest stay on (B q')_i = 0, a hypersurface.  None where no coordinate is such."""
    for i, qi in enumerate(dyn.q):
        depends = any(qi in M.free_symbols for M in (dyn.B, dyn.e, dyn.J))
        if not depends and all(x == 0 for x in dyn.J[:, i]):
            return (
                f"exact: the momentum (B q')_{i + 1} about {qi} is conserved (neither the Lagrangian nor the input map "
                f"depends on {qi}, and no input pushes it), so every motion from rest keeps (B q')_{i + 1} = 0"
            )
    return None


def equilibria_found(lin: Linearization, ranges, fractions=(0.31, 0.57, 0.83), steps=30) -> np.ndarray:
    """Regular equilibria (q, 0), f~(q, 0) = 0, inside the ranges: columns (n, K), the first
    EQUILIBRIA distinct ones found.  q_a runs over ``fractions`` of its ranges (at most 27 points),
    q_b starts at those fractions of its ranges and follows Newton's method (all starts at once,
    the Jacobian by central differences); a solution is kept where |f~| <= 1e-10 of the model's
    gravity scale (at least 1) and (5) holds."""
    dyn, a, b = lin.dynamics, list(lin.active), list(lin.passive)
    model = model_of(dyn)
    lo, hi = np.array(ranges, dtype=float).T
    grid = np.array(np.meshgrid(*[fractions] * len(a))).reshape(len(a), -1)[:, :27]
    q = np.repeat(lo[:, None] + 0.5 * (hi - lo)[:, None], grid.shape[1] * len(fractions), axis=1)
    q[a] = np.repeat(lo[a, None] + grid * (hi - lo)[a, None], len(fractions), axis=1)
    q[b] = np.tile(lo[b, None] + np.array(fractions) * (hi - lo)[b, None], grid.shape[1])

    def f0(q):  # (r, K)
        return solve_qbdd(model, a, b, q, np.zeros_like(q), np.zeros((dyn.m, q.shape[1])))

    scale = max(1.0, float(np.abs(model(((lo + hi) / 2)[:, None], np.zeros((dyn.n, 1)))[1]).max()))
    with np.errstate(all="ignore"):
        for _ in range(steps):
            value = f0(q)
            jacobian = np.empty((q.shape[1], len(b), len(b)))
            for column, i in enumerate(b):
                shifted = [q.copy(), q.copy()]
                shifted[0][i] += STEP
                shifted[1][i] -= STEP
                jacobian[:, :, column] = ((f0(shifted[0]) - f0(shifted[1])) / (2 * STEP)).T
            finite = np.isfinite(jacobian).all(axis=(1, 2)) & (np.abs(np.linalg.det(jacobian)) > 1e-300)
            delta = np.zeros((len(b), q.shape[1]))
            delta[:, finite] = np.linalg.solve(jacobian[finite], value.T[finite][..., None])[..., 0].T
            q[b] -= np.clip(delta, -1.0, 1.0)
        value = f0(q)
    keep = (np.isfinite(value) & (np.abs(value) <= 1e-10 * scale)).all(axis=0)
    keep &= ((q >= lo[:, None]) & (q <= hi[:, None])).all(axis=0)
    found = []
    for point in q[:, keep].T:
        if _regular(model, b, point) and not any(np.allclose(point, p, atol=1e-6) for p in found):
            found.append(point)
    return np.array(found[:EQUILIBRIA]).T.reshape(dyn.n, -1)


def _regular(model, passive, q) -> bool:
    B, _, JT = model(q[:, None], np.zeros((len(q), 1)))
    M = _matrix(B, JT, passive)[0]
    return abs(np.linalg.det(M)) > 1e-9 * np.prod(np.linalg.norm(M, axis=0))


def ranks_at_equilibria(lin: Linearization, q: np.ndarray) -> np.ndarray:
    """The rank at equilibria (columns of q) of g_i, Prop. 3's brackets and the linearization's
    ad_f^k g_i = (-A)^k g_i (k < 2n; exact at an equilibrium, where f = 0): A the Jacobian of
    (q', u = 0 dynamics) at (q, 0), by central differences of (4), every point at once."""
    dyn, a, b = lin.dynamics, list(lin.active), list(lin.passive)
    n, m, model, P = dyn.n, dyn.m, model_of(dyn), q.shape[1]
    zero = np.zeros((n, P))

    def f0(q):  # f~(q, 0): (r, P)
        return solve_qbdd(model, a, b, q, zero, np.zeros((m, P)))

    u = np.eye(m)[:, None, :].repeat(P, axis=1)  # (m, P, m): u = e_1..e_m at every point
    G = solve_qbdd(model, a, b, q, zero, u) - f0(q)[..., None]  # (r, P, m)
    A = np.zeros((P, 2 * n, 2 * n))
    A[:, :n, n:] = np.eye(n)
    for column, i in enumerate(a + b):
        step = np.zeros((n, 1))
        step[i] = STEP
        A[:, n + m :, column] = ((f0(q + step) - f0(q - step)) / (2 * STEP)).T
    g = np.concatenate([np.zeros((P, n, m)), np.eye(m)[None].repeat(P, 0), np.moveaxis(G, 1, 0)], axis=1)
    columns = [g]  # (P, 2n, m), state (q_a, q_b, q_a', q_b')
    for _ in range(2 * n - 1):
        columns.append(-A @ columns[-1])
    psi, size = (np.moveaxis(x, -1, 0) for x in psi_numeric(lin, q, with_size=True))  # (P, r, pairs)
    psi = np.where(np.abs(psi).max(axis=1, keepdims=True) > RANK_TOLERANCE * size.max(axis=1, keepdims=True), psi, 0)
    V = np.concatenate([np.zeros((P, n + m, psi.shape[2])), psi], axis=1)
    K = np.concatenate([*columns, V, -A @ V], axis=2)
    norms = np.linalg.norm(K, axis=1, keepdims=True)
    K = np.where(norms > 0, K / np.where(norms > 0, norms, 1.0), 0.0)
    finite = np.isfinite(K).all(axis=(1, 2))
    s = np.linalg.svd(np.where(finite[:, None, None], K, 0.0), compute_uv=False)
    rank = (s > RANK_TOLERANCE * s.max(axis=1, keepdims=True)).sum(axis=1) * (s.max(axis=1) > 0)
    return np.where(finite, rank, -1).astype(int)


def accessibility_over_grid(lin: Linearization, ranges) -> AccessibilityResult:
    """The rank at every regular rest point (q, 0) of a fixed grid of about ACCESSIBILITY_POINTS
    points over the coordinates the model depends on.

    The rank drops either on a proper analytic subset (a thin set) or everywhere.  A generic rank
    below 2n decides nothing by itself (higher brackets are not computed), except for a linear
    system (f~ = 0, G~ constant): there every higher bracket vanishes, the rank is Kalman's, and
    the system is not accessible, hence, being analytic, not STLC.  Where f~(q, 0) != 0 (gravity)
    the grid's rest points are not equilibria; the rank is that of the structure at equilibria."""
    dyn = lin.dynamics
    g_entries = [x for row in lin.G_entries for x in row]
    free = set().union(lin.rank_det.free_symbols, *(e.free_symbols for e in (*lin.f_entries, *g_entries)))
    index = [i for i, q in enumerate(dyn.q) if q in free]
    per_axis = max(3, int(ACCESSIBILITY_POINTS ** (1 / len(index)))) if index else 1
    axes = [np.linspace(*ranges[i], per_axis) for i in index]
    q = np.array([[(lo + hi) / 2] for lo, hi in ranges]).repeat(per_axis ** len(index), 1)
    for i, values in zip(index, np.meshgrid(*axes, indexing="ij")):
        q[i] = values.ravel()
    B, _, JT = model_of(dyn)(q, np.zeros_like(q))
    det = np.linalg.det(_matrix(B, JT, lin.passive))  # +-det (5)
    scale = float(np.abs(det[np.isfinite(det)]).max(initial=0.0)) or 1.0
    regular = np.isfinite(det) & (np.abs(det) > 1e-9 * scale)
    ranks = ranks_at_rest(lin, q[:, regular]) if regular.any() else np.array([], int)
    best, full = int(ranks.max(initial=-1)), int((ranks == 2 * dyn.n).sum())
    if why := conserved_momentum(dyn):
        return AccessibilityResult(
            best, 2 * dyn.n, full / ranks.size if ranks.size else 0.0, int(ranks.size), "not accessible", why
        )
    if not all(is_zero(x) for x in lin.f_at_rest):
        return _at_equilibria(lin, ranges, best, full, ranks.size)
    if best == 2 * dyn.n:
        verdict = "accessible" if full == ranks.size else "accessible off a thin set"
    elif all(is_zero(x) for x in lin.f_entries) and not set().union(*(x.free_symbols for x in g_entries)) & set(dyn.q):
        verdict = "not accessible"  # linear: the brackets computed are all there are
    else:
        verdict = "undecided"
    return AccessibilityResult(best, 2 * dyn.n, full / ranks.size if ranks.size else 0.0, int(ranks.size), verdict)


def _at_equilibria(lin: Linearization, ranges, best, full, points) -> AccessibilityResult:
    """Under gravity the grid's rest points are not equilibria: the rank at the equilibria found,
    with the linearization's brackets (`ranks_at_equilibria`); the grid's where none is found."""
    q = equilibria_found(lin, ranges)
    n = lin.dynamics.n
    if not q.shape[1]:
        reason = "no equilibrium found in the ranges: the rank is that of Prop. 3's basis at the grid's rest points"
        return AccessibilityResult(best, 2 * n, full / points if points else 0.0, points, "undecided", reason)
    ranks = ranks_at_equilibria(lin, q)
    full = int((ranks == 2 * n).sum())
    verdict = "undecided" if not full else "accessible" if full == ranks.size else "accessible off a thin set"
    reason = (
        f"at the {ranks.size} equilibria found (f~(q, 0) = 0 solved for q_b): the rank of g_i, the brackets of "
        "Prop. 3's basis and the linearization's ad_f^k g_i = (-A)^k g_i"
    )
    return AccessibilityResult(int(ranks.max()), 2 * n, full / ranks.size, int(ranks.size), verdict, reason)
