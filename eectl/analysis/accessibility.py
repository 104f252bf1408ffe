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


@dataclass(frozen=True)
class AccessibilityResult:
    """The rank condition at the regular rest configurations (q, 0) of a fixed grid."""

    generic_rank: int  # the largest rank found: the rank off a proper analytic subset
    state_dimension: int
    fraction_full: float  # of the regular grid points
    points: int  # regular grid points
    verdict: str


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


def psi_numeric(lin: Linearization, q: np.ndarray) -> np.ndarray:
    """psi~_jk(q), j <= k, at rest: shape (r, m (m + 1) / 2, P), by solves of (4)."""
    return psi_from_solves(model_of(lin.dynamics), lin.dynamics.n, lin.dynamics.m, lin.active, lin.passive, q)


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


def psi_from_solves(model, n: int, m: int, active, passive, q: np.ndarray) -> np.ndarray:
    """psi~_jk(q) of (27) from solves of (4) with ``model(q, dq) -> (B, h, J^T)`` (batched over
    the columns), two solves per point with one matrix M = [J^T | -B_b]:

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
    out = []
    for j in range(m):
        for k in range(j, m):
            value = dG[a[j]][:, k] + dG[a[k]][:, j]
            value += sum(dG[b[l]][:, k] * G[l, j] + dG[b[l]][:, j] * G[l, k] for l in range(len(b)))
            value -= 2 * np.einsum("cstp,sp,tp->cp", H, g_hat[:, k], g_hat[:, j])
            out.append(value)
    return np.stack(out, 1)


def ranks_at_rest(lin: Linearization, q: np.ndarray) -> np.ndarray:
    """2m + 2 rank[psi~_jk(q)] at the configurations (columns) of q: the rank of f, g_i and the
    brackets of Prop. 3's basis at an equilibrium; -1 where a value is not finite."""
    psi = np.moveaxis(psi_numeric(lin, q), -1, 0)  # (P, r, pairs)
    finite = np.isfinite(psi).all(axis=(1, 2))
    s = np.linalg.svd(np.where(finite[:, None, None], psi, 0.0), compute_uv=False)
    rank = (s > 1e-7 * np.maximum(1e-300, s[:, :1])).sum(axis=1) * (s[:, 0] > 0)
    return np.where(finite, 2 * lin.dynamics.m + 2 * rank, -1)


def accessibility_rank(lin: Linearization, points: np.ndarray) -> list[int]:
    """`ranks_at_rest` at configurations given as rows (p, n)."""
    return [int(r) for r in ranks_at_rest(lin, np.atleast_2d(points).T.astype(float))]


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
    if best == 2 * dyn.n:
        verdict = "accessible" if full == ranks.size else "accessible off a thin set"
    elif all(is_zero(x) for x in lin.f_entries) and not set().union(*(x.free_symbols for x in g_entries)) & set(dyn.q):
        verdict = "not accessible"  # linear: the brackets computed are all there are
    else:
        verdict = "undecided"
    return AccessibilityResult(best, 2 * dyn.n, full / ranks.size if ranks.size else 0.0, int(ranks.size), verdict)
