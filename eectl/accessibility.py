"""The accessibility rank condition at rest, numerically from the model (4), for any n - m.

At an equilibrium x^e = (q^e, 0) the proof of Prop. 3 gives g_i = (0_n; g^_i),
[f, g_i] = (-g^_i; 0_n), [g_j, [f, g_k]] = (0_n; 0_m; psi~_jk) and
[f, [g_j, [f, g_k]]] = (-(0_m; psi~_jk); 0_n), with psi~_jk in R^(n - m) of (27)
(README, "n - m = r > 1"; tests/test_verdicts.py checks these against the symbolic
brackets), and f(x^e) = 0.  The rank of f, g_i and these brackets is therefore
2m + 2 rank[psi~_jk, j <= k], which needs no symbolic Lie bracket: g~, the velocity
Hessian of f~ and the derivatives of g~ come from solving (4) at each configuration
(batched), the derivatives by central differences (step 1e-5, error about 1e-10).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eectl.linearization import Linearization
from eectl.memo import per_object
from eectl.numeric import full_model
from eectl.trigform import is_zero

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
def _model(dyn):
    """q, dq -> B, h = c + e, J^T as arrays (n, n, P), (n, P), (n, m, P)."""
    return full_model(dyn, transposed=True)


def reduced_qbdd(lin: Linearization, q: np.ndarray, dq: np.ndarray, u: np.ndarray) -> np.ndarray:
    """q_b'' of (4) with q_a'' = u at the points (columns) of q, dq, u: shapes (n, P), (n, P), (m, P)."""
    return solve_qbdd(lambda q, dq: _model(lin.dynamics)(*q, *dq), lin.active, lin.passive, q, dq, u)


def psi_numeric(lin: Linearization, q: np.ndarray) -> np.ndarray:
    """psi~_jk(q), j <= k, at rest: shape (r, m (m + 1) / 2, P), by solves of (4)."""
    solve = lambda q, dq, u: reduced_qbdd(lin, q, dq, u)  # noqa: E731
    return psi_from_solves(solve, lin.dynamics.n, lin.dynamics.m, lin.active, lin.passive, q)


def solve_qbdd(model, active, passive, q, dq, u) -> np.ndarray:
    """q_b'' of (4) with q_a'' = u, from ``model(q, dq) -> (B, h, J^T)`` batched over the columns:
    (r, P), or (r, P, K) for K inputs u of shape (m, P, K) at once (one model evaluation)."""
    B, h, JT = model(q, dq)
    a, b = list(active), list(passive)
    M = np.concatenate([JT, -B[:, b]], axis=1)  # [J^T | -B_b] [F; q_b''] = B_a u + h
    several = u.ndim == 3
    u = u if several else u[..., None]
    rhs = np.einsum("ijp,jpk->ipk", B[:, a], u) + h[:, 0][..., None]
    M, rhs = np.moveaxis(M, -1, 0), np.moveaxis(rhs, 1, 0)  # (P, n, n), (P, n, K)
    with np.errstate(all="ignore"):
        try:
            x = np.linalg.solve(M, rhs)
        except np.linalg.LinAlgError:  # an exactly singular point: NaN there, the others solved
            exact = np.abs(np.linalg.det(M)) > 0
            x = np.full(rhs.shape, np.nan)
            x[exact] = np.linalg.solve(M[exact], rhs[exact])
    x = np.moveaxis(x[:, JT.shape[1] :], 0, 1)  # (r, P, K)
    return x if several else x[..., 0]


def psi_from_solves(solve, n: int, m: int, active, passive, q: np.ndarray) -> np.ndarray:
    """psi~_jk(q) of (27) from ``solve(q, dq, u) -> q_b''`` of (4) (batched over the columns)."""
    P = q.shape[1]
    zero_u, zero_dq = np.zeros((m, P)), np.zeros((n, P))
    order = list(active) + list(passive)

    inputs = np.concatenate([np.zeros((m, P, 1)), np.eye(m)[:, None, :].repeat(P, 1)], axis=2)  # u = 0, e_1..e_m

    def g_tilde(qq):  # (r, m, P): the columns of G~, with f~(q, 0) removed (one solve, m + 1 right-hand sides)
        x = solve(qq, zero_dq, inputs)
        return np.moveaxis(x[..., 1:] - x[..., :1], 2, 1)

    G = g_tilde(q)
    dG = []  # dG[i]: dG~/dq_i, (r, m, P)
    for i in range(n):
        step = np.zeros((n, 1))
        step[i] = STEP
        dG.append((g_tilde(q + step) - g_tilde(q - step)) / (2 * STEP))
    # velocity Hessian of f~ (quadratic in q'), in (a, b) order: H[c, s, t] = d2 f~_c / dq'_s dq'_t / 2
    f0 = solve(q, zero_dq, zero_u)
    single = [solve(q, np.eye(n)[:, [s]].repeat(P, 1), zero_u) - f0 for s in order]
    H = np.empty((f0.shape[0], n, n, P))
    for s in range(n):
        H[:, s, s] = single[s]
        for t in range(s + 1, n):
            both = np.eye(n)[:, [order[s]]] + np.eye(n)[:, [order[t]]]
            H[:, s, t] = H[:, t, s] = (solve(q, both.repeat(P, 1), zero_u) - f0 - single[s] - single[t]) / 2
    g_hat = np.concatenate([np.eye(m)[:, :, None].repeat(P, 2), G], axis=0)  # (n, m, P): columns g^_i
    a, b = list(active), list(passive)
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
    B, _, JT = _model(dyn)(*q, *np.zeros_like(q))
    det = np.linalg.det(np.moveaxis(np.concatenate([JT, B[:, list(lin.passive)]], axis=1), -1, 0))  # +-det (5)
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
