"""Controllability, Sect. 4, and Brockett's condition, Prop. 4.

For one degree of redundancy (n - m = 1) the sufficient condition (26) of
Prop. 3 is tested with the functions psi_jk of (27), in the simplified form
(28) for a triangular model and (29) for a Caplygin one, over a grid of
configurations (every configuration with zero velocity is an equilibrium).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import sympy

from eectl.analysis.accessibility import reduced_qbdd
from eectl.analysis.linearization import Linearization
from eectl.analysis.verdicts import search_points
from eectl.defaults import GRID_BUDGET
from eectl.model.memo import per_object
from eectl.model.numeric import GridFunction, lambdify
from eectl.model.trigform import Fraction, Quotient, is_zero, normalized

#: Largest number of grid points evaluated at once (bounded memory).
CHUNK = 1 << 20


# ----------------------------------------------------------------------------
# psi_jk, eq. (27), and its simplified forms (28)-(29)


def psi_matrix(lin: Linearization, form: str) -> sympy.ImmutableMatrix:
    """The symmetric m x m matrix [psi_jk(q)] of (27), for n - m = 1.

    For a triangular model psi_jk = dg_k/dq_aj + dg_j/dq_ak - d2f/(dqd_aj dqd_ak), as in (28);
    for a Caplygin model the last term vanishes, as in (29).
    """
    if lin.dynamics.n - lin.dynamics.m != 1:
        raise ValueError("psi_jk of (27) is defined for one degree of redundancy")
    in_ring = psi_quotients(lin, form)
    if in_ring is not None:
        m = lin.dynamics.m
        return sympy.ImmutableMatrix(m, m, lambda j, k: in_ring[min(j, k), max(j, k)][0].expr)
    q_a, (q_b,), dq = lin.q_a, lin.q_b, lin.dynamics.dq
    g = list(lin.G_tilde.row(0))
    f = lin.f_tilde[0]
    m = len(q_a)
    order = list(lin.active) + list(lin.passive)
    dq_ab = [dq[i] for i in order]
    psi = sympy.zeros(m, m)
    for j in range(m):
        for k in range(j, m):
            value = g[k].diff(q_a[j]) + g[j].diff(q_a[k])
            if form == "general":
                # full (27): q_b-derivatives and the Hessian of f~ along g^_j, g^_k
                value += g[k].diff(q_b) * g[j] + g[j].diff(q_b) * g[k]
                gj = [int(i == j) for i in range(m)] + [g[j]]
                gk = [int(i == k) for i in range(m)] + [g[k]]
                value -= sum(f.diff(dq_ab[r], dq_ab[s]) * gj[r] * gk[s] for r in range(m + 1) for s in range(m + 1))
            elif form == "triangular":
                value -= f.diff(lin.dq_a[j], lin.dq_a[k])
            psi[j, k] = psi[k, j] = normalized(value)
    return sympy.ImmutableMatrix(psi)


def psi_quotients(lin: Linearization, form: str) -> dict | None:
    """psi~_jk of (27) formed in the Fourier ring from the quotients f~ and G~ (derivatives and
    products there are exact and cheap): {(j, k): [component c as a `Quotient`]}, j <= k, each
    over the lowest power of det (5); (28) and (29) for a triangular and a Caplygin model with
    n - m = 1.  None when the entries are not quotients of one FLINT ring, or hold symbolic
    parameters (`Linearization.in_coordinates`): the sympy paths then.
    """
    return psi_in_ring(lin, form) if lin.in_coordinates else None


@per_object(maxsize=16)
def psi_in_ring(lin: Linearization, form: str) -> dict | None:
    """`psi_quotients` with symbolic parameters too (their zero tests: the parameter conditions);
    None when the entries are not quotients of one FLINT ring."""
    dyn = lin.dynamics
    m, r = dyn.m, dyn.n - dyn.m
    fractions = Fraction.over_one_denominator([*lin.f_entries, *(x for row in lin.G_entries for x in row)])
    if fractions is None:
        return None
    f, G = fractions[:r], [fractions[r + c * m : r + (c + 1) * m] for c in range(r)]
    one = f[0].constant(1)
    g_hat = [[one if i == j else None for i in range(m)] + [G[l][j] for l in range(r)] for j in range(m)]
    dq_ab = [dyn.dq[i] for i in list(lin.active) + list(lin.passive)]
    out = {}
    for j in range(m):
        for k in range(j, m):
            column = []
            for c in range(r):
                value = G[c][k].diff(lin.q_a[j]) + G[c][j].diff(lin.q_a[k])
                if form == "triangular" and r == 1:  # (28)
                    value -= f[c].diff(lin.dq_a[j]).diff(lin.dq_a[k])
                elif form != "caplygin" or r > 1:  # the full (27)
                    for l, q in enumerate(lin.q_b):
                        value += G[c][k].diff(q) * G[l][j] + G[c][j].diff(q) * G[l][k]
                    for a, va in enumerate(dq_ab):
                        if g_hat[k][a] is None:
                            continue
                        first = f[c].diff(va)
                        for b, vb in enumerate(dq_ab):
                            if g_hat[j][b] is not None:
                                value -= first.diff(vb) * g_hat[k][a] * g_hat[j][b]
                column.append(value.quotient())
            out[j, k] = column
    return out


def psi_vectors(lin: Linearization) -> dict:
    """psi~_jk of (27) for any n - m = r: {(j, k): r x 1 matrix}, j <= k (0-based), by the full
    formula with the Jacobian products (dg~_k/dq_b) g~_j and the Hessian of each component of f~.

    At an equilibrium, [g_j, [f, g_k]] = (0_n; 0_m; psi~_jk), as in the proof of Prop. 3
    (tests/test_verdicts.py checks it against the Lie brackets).
    """
    in_ring = psi_quotients(lin, "general")
    if in_ring is not None:
        return {jk: sympy.ImmutableMatrix([x.expr for x in column]) for jk, column in in_ring.items()}
    dyn = lin.dynamics
    q_a, q_b, G, f = lin.q_a, lin.q_b, lin.G_tilde, lin.f_tilde
    m, r = dyn.m, dyn.n - dyn.m
    dq_ab = [dyn.dq[i] for i in list(lin.active) + list(lin.passive)]
    g_hat = [[int(i == j) for i in range(m)] + list(G.col(j)) for j in range(m)]
    out = {}
    for j in range(m):
        for k in range(j, m):
            column = []
            for c in range(r):
                value = G[c, k].diff(q_a[j]) + G[c, j].diff(q_a[k])
                value += sum(G[c, k].diff(q_b[l]) * G[l, j] + G[c, j].diff(q_b[l]) * G[l, k] for l in range(r))
                value -= sum(
                    f[c].diff(dq_ab[a], dq_ab[b]) * g_hat[k][a] * g_hat[j][b]
                    for a in range(dyn.n)
                    for b in range(dyn.n)
                )
                column.append(normalized(value))
            out[j, k] = sympy.ImmutableMatrix(column)
    return out


def psi_general(lin: Linearization) -> sympy.ImmutableMatrix:
    """psi_jk by the full formula (27), whatever the form."""
    return psi_matrix(lin, "general")


def condition_label(form: str) -> str:
    return {"caplygin": "(29)", "triangular": "(28)"}.get(form, "(26)")


# ----------------------------------------------------------------------------
# Lie brackets of the state-space model (23)-(25)


def state_space(lin: Linearization):
    """x, f(x) and the g_i(x) of (23)-(25), x = (q_a, q_b, dq_a, dq_b)."""
    n, m = lin.dynamics.n, lin.dynamics.m
    x = sympy.Matrix(list(lin.q_a) + list(lin.q_b) + list(lin.dq_a) + list(lin.dq_b))
    f = sympy.Matrix(list(lin.dq_a) + list(lin.dq_b) + [0] * m + list(lin.f_tilde))
    gs = []
    for i in range(m):
        lower = [int(r == i) for r in range(m)] + list(lin.G_tilde.col(i))
        gs.append(sympy.Matrix([0] * n + lower))
    return x, f, gs


def lie_bracket(v1: sympy.Matrix, v2: sympy.Matrix, x: sympy.Matrix) -> sympy.Matrix:
    """[v1, v2] = dv2/dx v1 - dv1/dx v2, as defined in Sect. 4."""
    return _derivative_along(v2, v1, x) - _derivative_along(v1, v2, x)


def _derivative_along(v, w, x):
    """(dv/dx) w, skipping the columns where w is zero or v does not depend on x_i."""
    free = v.free_symbols
    out = sympy.zeros(*v.shape)
    for xi, wi in zip(x, w):
        if wi != 0 and xi in free:
            out += v.diff(xi) * wi
    return out


# ----------------------------------------------------------------------------
# Condition (26) over a configuration grid


@dataclass(frozen=True)
class GridResult:
    """Condition (26) for the pair (j, k) over a configuration grid."""

    j: int  # 1-based, as in the paper
    k: int
    fraction_holds: float  # of all grid points
    fraction_singular: float  # where (5) fails or a psi is not finite
    points: int
    coordinates: tuple[str, ...]
    points_per_coordinate: int


def points_per_coordinate(n_points: int, dimension: int) -> int:
    """``n_points``, or fewer where a grid of that many per coordinate would exceed GRID_BUDGET points."""
    most = max(2, int(round(GRID_BUDGET ** (1 / dimension)))) if dimension else n_points
    while most > 2 and most**dimension > GRID_BUDGET:
        most -= 1
    return min(n_points, most)


def grid_axes(lin: Linearization, exprs, n_points: int, ranges):
    """The coordinates the expressions depend on, with n_points values each in their ranges
    (`points_per_coordinate`: fewer over many coordinates).

    The grid is evaluated in chunks of at most CHUNK points (bounded memory).
    """
    free = set().union(*(sympy.sympify(e).free_symbols for e in exprs))
    coords = [(i, q) for i, q in enumerate(lin.dynamics.q) if q in free]
    n_points = points_per_coordinate(n_points, len(coords))
    axes = [np.linspace(*ranges[i], n_points) for i, _ in coords]
    return [q for _, q in coords], axes


class _PsiGrid:
    """psi_jk (j <= k) and the determinant of (5) over a configuration grid, chunk by chunk.

    Each psi_jk = N/D and the determinant are evaluated in parts: a value
    below 1e-9 times its part's scale (see GridFunction) is zero.  The model
    is singular where det (5) or a denominator is zero.
    """

    def __init__(self, lin: Linearization, psi: sympy.Matrix, n_points: int, ranges):
        m = psi.shape[0]
        params = lin.dynamics.parameters
        det = lin.rank_det.xreplace(params)
        self.upper = [(j, k) for j in range(m) for k in range(j, m)]
        entries = {jk: psi[jk].xreplace(params) for jk in self.upper}
        self.identically_zero = {jk: is_zero(e) for jk, e in entries.items()}
        self.coords, self.axes = grid_axes(lin, [det] + list(entries.values()), n_points, ranges)
        coord_ranges = tuple(tuple(ranges[lin.dynamics.q.index(c)]) for c in self.coords)
        self.det = _grid_function(det, tuple(self.coords), coord_ranges)
        self.funcs = {jk: _grid_function(e, tuple(self.coords), coord_ranges) for jk, e in entries.items()}
        # the psi_jk often share their denominator: each distinct one is evaluated once; an entry
        # that is identically zero has none (its expression, 0, is every partition's: its ring
        # form may be another partition's, over that one's det (5))
        nonzero = [f for jk, f in self.funcs.items() if not self.identically_zero[jk]]
        self._denominators = list({f.den: f for f in [self.det, *nonzero]}.values())
        self.total = int(np.prod([len(a) for a in self.axes])) if self.axes else 1
        self.m = m

    def chunks(self, values=False, done=lambda fraction: None):
        """Yield (chunk axes, singular mask, {jk: psi_jk == 0 mask}, {jk: psi_jk values} or None);
        ``done(fraction)`` after each chunk, with the fraction of the grid's points gone through."""
        evaluated = 0
        for chunk in _grid_chunks(self.axes):
            dn = self.det.numerator(chunk)
            # singular where det (5) itself is zero (relative to its scale), not where a power of it
            # in a denominator of psi is small: det^3 at 1e-3 of its scale is regular
            bad = ~np.isfinite(dn) | (np.abs(dn) <= 1e-9 * self.det.scale_num)
            dens = {}
            for f in self._denominators:  # powers of det (5) times factors that cancel: a zero
                # off det's is removable, not singular
                dens[f.den] = d = f.denominator(chunk)
                bad |= ~np.isfinite(d)
            zero, vals = {}, {} if values else None
            for jk, f in self.funcs.items():
                if self.identically_zero[jk]:
                    zero[jk] = True
                    n = np.zeros(bad.shape)
                else:
                    n = f.numerator(chunk)
                    bad |= ~np.isfinite(n)
                    zero[jk] = np.abs(n) <= 1e-9 * f.scale_num
                if values:
                    with np.errstate(all="ignore"):
                        vals[jk] = np.broadcast_to(n if self.identically_zero[jk] else n / dens[f.den], bad.shape)
            yield chunk, bad, zero, vals
            evaluated += math.prod(len(axis) for axis in chunk)
            done(evaluated / self.total)

    def result(self, j, k, holds, singular):
        fraction_holds, fraction_singular = holds / self.total, singular / self.total
        return GridResult(
            j,
            k,
            fraction_holds,
            fraction_singular,
            self.total,
            tuple(str(c) for c in self.coords),
            len(self.axes[0]) if self.axes else 1,
        )


@functools.lru_cache(maxsize=64)
def _grid_function(expr, coords, ranges) -> GridFunction:
    """One GridFunction per expression, coordinates and ranges (the sweeps, the maps and the
    verdict search of one partition evaluate the same psi; an expression two partitions share
    keeps the ring form of the first, equal as a function, its denominator perhaps not)."""
    return GridFunction(expr, list(coords), [list(r) for r in ranges])


def sweep_condition26(
    lin: Linearization, psi: sympy.Matrix, n_points: int, ranges, done=lambda fraction: None
) -> list[GridResult]:
    """Fractions of the grid where (26) holds, for every ordered pair j != k (``done``: as in `_PsiGrid.chunks`).

    psi_jj = 0 where it is identically zero or where its numerator is zero.
    """
    grid = _PsiGrid(lin, psi, n_points, ranges)
    m = grid.m
    pairs = [(j, k) for j in range(m) for k in range(m) if j != k]
    holds = dict.fromkeys(pairs, 0)
    singular = 0
    for _, bad, zero, _ in grid.chunks(done=done):
        singular += int(bad.sum())
        for j, k in pairs:
            ok = zero[(j, j)] & ~zero[(min(j, k), max(j, k))] & ~bad
            holds[(j, k)] += int(np.sum(ok))
    return [grid.result(j + 1, k + 1, holds[(j, k)], singular) for j, k in pairs]


def sweep_nonzero(
    lin: Linearization, expr: sympy.Expr, j: int, k: int, n_points: int, ranges, done=lambda fraction: None
) -> GridResult:
    """Fractions of the grid where ``expr`` (a minor of the psi~_jk for n - m > 1) is nonzero and
    where the model is singular, with the tolerances of `_PsiGrid` (``done``: as in `_PsiGrid.chunks`)."""
    grid = _PsiGrid(lin, sympy.Matrix([[expr]]), n_points, ranges)
    holds = singular = 0
    for _, bad, zero, _ in grid.chunks(done=done):
        singular += int(bad.sum())
        holds += int((np.logical_not(zero[(0, 0)]) & ~bad).sum())
    return grid.result(j, k, holds, singular)


@dataclass(frozen=True)
class GridMaps:
    """Condition (26) and det Psi point by point over a configuration grid (for plotting).

    Attributes
    ----------
    coordinates : tuple of str, length d
        The coordinates the grid spans (those det (5) and psi depend on).
    axes : tuple of ndarray, each (N,)
    singular : ndarray of bool, shape (N,) * d
        Where (5) fails or a psi_jk is undefined.
    holds : dict
        ``(j, k)`` (1-based, j != k) -> bool array: where (26) holds for that pair.
    det_psi : ndarray or None
        det Psi for m = 2 (NaN where singular), else None.
    psi : dict
        ``(j, k)`` (1-based, j <= k) -> psi_jk (NaN where singular): its zero set is the
        exceptional set of (26) with that pair.
    """

    coordinates: tuple[str, ...]
    axes: tuple[np.ndarray, ...]
    singular: np.ndarray
    holds: dict
    det_psi: np.ndarray | None
    psi: dict


def grid_maps(lin: Linearization, psi: sympy.Matrix, n_points: int, ranges) -> GridMaps:
    """The masks behind `sweep_condition26` (and det Psi for m = 2), kept point by point."""
    grid = _PsiGrid(lin, psi, n_points, ranges)
    m = grid.m
    pairs = [(j, k) for j in range(m) for k in range(m) if j != k]
    bads, holds, dets, psis = [], {p: [] for p in pairs}, [], {jk: [] for jk in grid.upper}
    for _, bad, zero, vals in grid.chunks(values=True):
        bads.append(bad)
        for jk in grid.upper:
            psis[jk].append(np.where(bad, np.nan, vals[jk]))
        for j, k in pairs:
            holds[(j, k)].append(zero[(j, j)] & ~zero[(min(j, k), max(j, k))] & ~bad)
        if m == 2:
            with np.errstate(all="ignore"):
                det = vals[(0, 0)] * vals[(1, 1)] - vals[(0, 1)] ** 2
            dets.append(np.where(bad, np.nan, det))

    def joined(parts):  # chunks split the first axis; a grid without axes is one point
        return np.concatenate([np.broadcast_to(x, b.shape) for x, b in zip(parts, bads)]) if grid.axes else parts[0]

    return GridMaps(
        coordinates=tuple(str(c) for c in grid.coords),
        axes=tuple(grid.axes),
        singular=joined(bads),
        holds={(j + 1, k + 1): joined(v) for (j, k), v in holds.items()},
        det_psi=joined(dets) if m == 2 else None,
        psi={(j + 1, k + 1): joined(v) for (j, k), v in psis.items()},
    )


# ----------------------------------------------------------------------------
# Beyond Prop. 3: condition (26) after a constant change of inputs u = T v


@dataclass(frozen=True)
class InputChangeResult:
    """Where Psi(q) of (27) is indefinite, so that (26) holds for v with u = T v.

    ``T`` is an example at ``sample_q``: invertible, with (T^T Psi T)_11 = 0
    and (T^T Psi T)_12 != 0, i.e. (26) with j = 1, k = 2 in the inputs v.
    """

    grid: GridResult  # j, k = 1, 2 refer to the new inputs v
    sample_q: tuple[float, ...] | None
    psi_at_sample: tuple[tuple[float, ...], ...] | None
    T: tuple[tuple[float, ...], ...] | None


def sweep_input_change(
    lin: Linearization, psi: sympy.Matrix, n_points: int, ranges, done=lambda fraction: None
) -> InputChangeResult:
    """Fraction of the grid where Psi is indefinite (both signs among its eigenvalues); ``done``: as in
    `_PsiGrid.chunks`."""
    grid = _PsiGrid(lin, psi, n_points, ranges)
    m = grid.m
    holds = singular = 0
    sample = None
    for chunk, bad, _, vals in grid.chunks(values=True, done=done):
        P, eig, indefinite = _indefinite(vals, bad, m)
        holds += int(indefinite.sum())
        singular += int(bad.sum())
        if sample is None and indefinite.any():
            flat = np.flatnonzero(indefinite)
            index = np.unravel_index(flat[len(flat) // 2], indefinite.shape)
            point = [axis[i] for axis, i in zip(chunk, index)]
            sample = (point, P[index])
    result = grid.result(1, 2, holds, singular)
    if sample is None:
        return InputChangeResult(result, None, None, None)
    point, Psi = sample
    T = input_change_matrix(Psi)
    q = _full_configuration(lin, grid.coords, point, ranges)
    return InputChangeResult(result, tuple(q), _rows(Psi), _rows(T))


def _indefinite(vals, bad, m):
    """Psi, its eigenvalues and where it is indefinite (both signs above 1e-9 of the scale).

    The eigenvalues are computed only where `_surely_indefinite` does not decide (NaN there):
    the decision is the same, and most points of a robot with joint inputs are decided so."""
    P = np.empty(bad.shape + (m, m))
    for (j, k), v in vals.items():
        P[..., j, k] = P[..., k, j] = v
    bad = bad | ~np.isfinite(P).all(axis=(-2, -1))  # a quotient that overflowed next to the singular set
    P[bad] = 0.0
    sure = _surely_indefinite(P)
    eig = np.full(bad.shape + (m,), np.nan)
    eig[~sure] = np.linalg.eigvalsh(P[~sure])
    scale = np.abs(eig).max(axis=-1)
    indefinite = sure | (eig[..., 0] < -1e-9 * scale) & (eig[..., -1] > 1e-9 * scale) & ~bad
    return P, eig, indefinite


#: `_surely_indefinite` decides where its eigenvalue bounds are beyond this fraction of the norm.
SURE_MARGIN = 1e-6


def _surely_indefinite(P) -> np.ndarray:
    """Where the symmetric matrices P (..., m, m) are indefinite by the test of `_indefinite`
    without their eigenvalues: by interlacing, the eigenvalues of every principal 2 x 2 block
    lie within [lambda_min, lambda_max] of P, so one below -SURE_MARGIN |P|_F and one above
    +SURE_MARGIN |P|_F (|P|_F >= |lambda| for each eigenvalue) put both extremes beyond 1e-9 of
    their scale with a margin far above the rounding of either computation."""
    low = high = np.zeros(P.shape[:-2])
    for j in range(P.shape[-1]):
        for k in range(j + 1, P.shape[-1]):
            a, b, c = P[..., j, j], P[..., j, k], P[..., k, k]
            mean, radius = (a + c) / 2, np.hypot((a - c) / 2, b)
            low, high = np.minimum(low, mean - radius), np.maximum(high, mean + radius)
    norm = np.sqrt((P * P).sum(axis=(-2, -1)))
    return (low < -SURE_MARGIN * norm) & (high > SURE_MARGIN * norm)


def search_psi(lin: Linearization, psi: sympy.Matrix, ranges):
    """(Psi indefinite somewhere, a configuration where it is robustly definite or None) on the
    fixed search grid of `verdicts.search_points` (not the user's --grid)."""
    params = lin.dynamics.parameters
    free = set().union(*(sympy.sympify(e).xreplace(params).free_symbols for e in [lin.rank_det, *psi]))
    grid = _PsiGrid(lin, psi, search_points(sum(1 for q in lin.dynamics.q if q in free)), ranges)
    indefinite_anywhere, witness = False, None
    for chunk, bad, _, vals in grid.chunks(values=True):
        _, eig, indefinite = _indefinite(vals, bad, grid.m)
        indefinite_anywhere |= bool(indefinite.any())
        if witness is None:
            point = _definite_point(eig, indefinite | bad, chunk)
            witness = None if point is None else tuple(_full_configuration(lin, grid.coords, point, ranges))
    return indefinite_anywhere, witness


def _definite_point(eig: np.ndarray, excluded: np.ndarray, axes) -> tuple | None:
    """A grid point where Psi is robustly definite (every eigenvalue of one sign, above 1e-6 of the
    largest), from the eigenvalues ``eig`` (..., m), outside the mask ``excluded``."""
    scale = np.abs(eig).max(axis=-1)
    robust = (eig > 1e-6 * scale[..., None]).all(axis=-1) | (eig < -1e-6 * scale[..., None]).all(axis=-1)
    robust &= ~excluded & (scale > 0)
    if not robust.any():
        return None
    index = np.unravel_index(np.flatnonzero(robust)[0], robust.shape)
    return tuple(float(axis[i]) for axis, i in zip(axes, index))


def input_change_matrix(Psi: np.ndarray) -> np.ndarray:
    """An invertible T with (T^T Psi T)_11 = 0 and (T^T Psi T)_12 != 0, for Psi indefinite.

    With eigenpairs (l+, e+), (l-, e-) of opposite signs, a = sqrt(-l-) e+ + sqrt(l+) e-
    gives a^T Psi a = 0 and Psi a != 0; the columns of T are a, Psi a (then
    a^T Psi (Psi a) = |Psi a|^2 != 0) and standard basis vectors completing a basis.
    """
    lam, V = np.linalg.eigh(Psi)
    if not (lam[0] < 0 < lam[-1]):
        raise ValueError("Psi is not indefinite")
    a = np.sqrt(-lam[0]) * V[:, -1] + np.sqrt(lam[-1]) * V[:, 0]
    a /= np.linalg.norm(a)
    b = Psi @ a
    b /= np.linalg.norm(b)
    columns = [a, b]
    for e in np.eye(len(a)):
        if len(columns) == len(a):
            break
        if np.linalg.matrix_rank(np.column_stack(columns + [e])) == len(columns) + 1:
            columns.append(e)
    return np.column_stack(columns)


def _full_configuration(lin, coords, point, ranges):
    """A configuration with the grid coordinates at ``point``, the others mid-range."""
    values = dict(zip(coords, point))
    return [float(values.get(q, (lo + hi) / 2)) for q, (lo, hi) in zip(lin.dynamics.q, ranges)]


def _rows(M):
    return tuple(tuple(float(x) for x in row) for row in np.asarray(M))


def _grid_chunks(axes):
    """The grid's axes in chunks of at most CHUNK points (the first axis split)."""
    if not axes:
        yield []
        return
    rest = int(np.prod([len(a) for a in axes[1:]])) if len(axes) > 1 else 1
    step = max(1, CHUNK // rest)
    for start in range(0, len(axes[0]), step):
        yield [axes[0][start : start + step]] + list(axes[1:])


# ----------------------------------------------------------------------------
# Brockett, Prop. 4 and Cors. 1-2


#: Random configurations at which the generic rank of a matrix function is sampled.
RANK_SAMPLES = 8


def _generic_jacobian_rank(f, dyn) -> int:
    """The generic rank of df/dq: the largest numerical rank (singular values above 1e-6 of the
    largest) of the Jacobian by central differences (step 1e-5, error about 1e-10) at RANK_SAMPLES
    pseudo-random configurations in [-pi, pi]^n.

    The rank of an analytic matrix function is its generic value off a proper analytic subset,
    so random points find it with probability 1; a rank drop found at every sample would need
    all of them within about 1e-6 of that subset.  (sympy's symbolic row reduction, used before,
    took minutes on the quotients of a 4-joint vertical chain.)  ``f`` is a matrix of expressions or a
    function of the configurations (columns, (n, P)) giving the values (rows, P).
    """
    if isinstance(f, sympy.MatrixBase):
        compiled = lambdify([f.xreplace(dyn.parameters)], dyn.q)
        evaluate = lambda q: np.asarray(compiled(*q)[0], dtype=float)[:, 0, :]  # noqa: E731
    else:
        evaluate = f
    rng = np.random.default_rng(20260601)
    n, h = dyn.n, 1e-5
    best = 0
    for q in rng.uniform(-np.pi, np.pi, (RANK_SAMPLES, dyn.n)):
        steps = np.concatenate([q + h * np.eye(n), q - h * np.eye(n)])  # (2n, n)
        values = evaluate(steps.T)  # (rows, 2n)
        A = (values[:, :n] - values[:, n:]) / (2 * h)
        if not np.isfinite(A).all():
            continue
        s = np.linalg.svd(A, compute_uv=False)
        if s.size and s.max() > 0:
            best = max(best, int(np.sum(s > 1e-6 * s.max())))
    return best


@dataclass(frozen=True)
class BrockettResult:
    necessary_condition_holds: bool
    verdict: str
    method: str  # how it was decided: exact (f~(q, 0) = 0 identically) or sampled (the generic rank)


def brockett(lin: Linearization, form: str, plane: str | None) -> BrockettResult:
    """Whether q -> f~(q, 0) is onto near the origin (Prop. 4)."""
    dq = lin.dynamics.dq
    f0 = [x.at_zero(dq) if isinstance(x, Quotient) else x.xreplace({d: 0 for d in dq}) for x in lin.f_entries]
    if all(is_zero(x) for x in f0):
        if form == "caplygin":
            why = "Cor. 2: the model is in Caplygin form, f~ = 0"
        elif plane == "horizontal" or all(is_zero(x) for x in lin.dynamics.e):
            why = "Cor. 1: e(q) = 0 (horizontal plane), so f~(q, 0) = 0 by (14)"
        else:
            why = "f~(q, 0) = 0 identically"
        return BrockettResult(
            False,
            f"fails: f~(q, 0) = 0 is not onto a neighbourhood of the origin ({why}); "
            "no smooth time-invariant feedback stabilizes an equilibrium (Prop. 4)",
            "exact: f~(q, 0) = 0 identically (normal form)",
        )
    m = lin.dynamics.m
    at_rest = lambda q: reduced_qbdd(lin, q, np.zeros_like(q), np.zeros((m, q.shape[1])))  # noqa: E731 -- f~(q, 0) by (4)
    generic_rank = _generic_jacobian_rank(at_rest, lin.dynamics)
    r = lin.dynamics.n - lin.dynamics.m
    sampled = (
        f"sampled: generic rank of df~(q, 0)/dq by SVD of central differences at {RANK_SAMPLES} "
        "pseudo-random configurations"
    )
    if generic_rank == r:
        return BrockettResult(
            True,
            "holds at equilibria (f~(q_e, 0) = 0) where df~(q, 0)/dq has full rank n - m: "
            "Prop. 4 does not rule out smooth stabilization there (it is only a necessary condition)",
            sampled,
        )
    return BrockettResult(
        False,
        f"fails: df~(q, 0)/dq has rank {generic_rank} < n - m = {r}, so f~(q, 0) is not onto near the origin (Prop. 4)",
        sampled,
    )
