"""Partial feedback linearization, Sect. 2, eqs. (4)-(10).

For a choice of passive coordinates q_b the model (3) is split as in (4).
Solving (4) with q_a'' = u for the unknowns (F, q_b'') is a linear system
whose matrix is exactly that of the rank condition (5):

    [J^T | B_{.b}] [F; -q_b''] = B_{.a} u + h

(rows in (a, b) order), so Cramer's rule gives at once the feedback (7) and the reduced model (9),
q_b'' = f~(q, q') + G~(q) u.  This is the equivalence the paper notes after
eq. (9); the tests check it against T(q) of (6) and the tilde matrices.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass, field
from itertools import combinations

import numpy as np
import sympy

from eectl.model.dynamics import Dynamics
from eectl.model.factoring import factor, worth_factoring
from eectl.model.memo import per_object
from eectl.model.numeric import lambdify
from eectl.model.trigform import Minors, Quotient, normalized, permutation_sign
from eectl.model.trigring import NotTrigonometricPolynomial


@dataclass(frozen=True)
class Linearization:
    """The partially linearized model (8)-(9) for one choice of q_b.

    Attributes
    ----------
    active, passive : tuple of int
        Indices of q_a (m of them) and q_b (n - m) in the robot's coordinates.
    rank_det : sympy.Expr
        Determinant of the matrix of (5), rows and columns ordered (a, b).
    F : ImmutableMatrix, (m, 1)
        The feedback (7) as a function of (q, q', u), unsimplified (a property built on first
        use from ``feedback``).
    f_entries, G_entries : tuple of (tuple of) trigform.Quotient or sympy.Expr
        The entries of f~(q, q') and G~(q) of (9), as quotients in the Fourier ring where the
        model allows it (decided there; ``f_tilde`` and ``G_tilde`` are their sympy matrices,
        built on first use).
    u : tuple of sympy.Symbol
        Auxiliary inputs u1..um of (8).
    """

    dynamics: Dynamics
    active: tuple[int, ...]
    passive: tuple[int, ...]
    rank_det: sympy.Expr
    f_entries: tuple
    G_entries: tuple
    u: tuple[sympy.Symbol, ...]
    feedback: Callable[[], sympy.ImmutableMatrix] = field(repr=False, compare=False)

    @functools.cached_property
    def F(self) -> sympy.ImmutableMatrix:
        """The feedback (7), built on first use (only the tests read it symbolically; steering
        solves (4) numerically)."""
        return self.feedback()

    @functools.cached_property
    def f_tilde(self) -> sympy.ImmutableMatrix:
        """Drift f~(q, q') of (9), (n - m, 1)."""
        return sympy.ImmutableMatrix([[_expr(x)] for x in self.f_entries])

    @functools.cached_property
    def G_tilde(self) -> sympy.ImmutableMatrix:
        """Input matrix G~(q) of (9), (n - m, m)."""
        return sympy.ImmutableMatrix([[_expr(x) for x in row] for row in self.G_entries])

    @functools.cached_property
    def in_coordinates(self) -> bool:
        """Whether f~ and G~ are ring quotients in the coordinates and velocities alone: then a
        form built in the ring from them (psi, f~(q, 0)) prints as sympy's normal form would.
        With symbolic parameters it does not: sympy cancels their common factors, the ring not."""
        allowed = {*self.dynamics.q, *self.dynamics.dq}
        entries = [*self.f_entries, *(x for row in self.G_entries for x in row)]
        return all(isinstance(x, Quotient) and x.free_symbols <= allowed for x in entries)

    @functools.cached_property
    def f_at_rest(self) -> tuple:
        """f~(q, 0), entry by entry: ring quotients where f~'s are (`in_coordinates`), else expressions."""
        if self.in_coordinates:
            return tuple(x.at_zero(self.dynamics.dq) for x in self.f_entries)
        return tuple(self.f_tilde.xreplace(dict.fromkeys(self.dynamics.dq, 0)))

    @property
    def q_a(self):
        return tuple(self.dynamics.q[i] for i in self.active)

    @property
    def q_b(self):
        return tuple(self.dynamics.q[i] for i in self.passive)

    @property
    def dq_a(self):
        return tuple(self.dynamics.dq[i] for i in self.active)

    @property
    def dq_b(self):
        return tuple(self.dynamics.dq[i] for i in self.passive)

    @property
    def passive_names(self):
        return tuple(str(s) for s in self.q_b)

    @property
    def active_names(self):
        return tuple(str(s) for s in self.q_a)

    @property
    def admissible(self) -> bool:
        """Whether (5) holds somewhere: its determinant is not identically zero."""
        return self.rank_det != 0

    def T(self) -> sympy.ImmutableMatrix:
        """The matrix T(q) of (6), in (a, b) ordering."""
        Baa, Bab, Bbb = self.blocks()
        m, r = Baa.shape[0], Bbb.shape[0]
        return sympy.ImmutableMatrix(
            sympy.BlockMatrix([[sympy.eye(m), -Bab * Bbb.inv()], [-Bab.T * Baa.inv(), sympy.eye(r)]]).as_explicit()
        )

    def blocks(self):
        """B_aa, B_ab, B_bb of (4)."""
        B = self.dynamics.B
        a, b = list(self.active), list(self.passive)
        return B.extract(a, a), B.extract(a, b), B.extract(b, b)


def _expr(x) -> sympy.Expr:
    return x.expr if isinstance(x, Quotient) else x


def input_symbols(m: int) -> tuple[sympy.Symbol, ...]:
    return tuple(sympy.Symbol(f"u{i + 1}", real=True) for i in range(m))


def linearize(dynamics: Dynamics, passive: tuple[int, ...]) -> Linearization:
    """Partial feedback linearization for the passive coordinates ``passive`` (once per process
    for one Dynamics object and one choice: analyze, steer and report share it).

    Parameters
    ----------
    dynamics : Dynamics
    passive : tuple of int
        Indices of the n - m passive coordinates q_b.
    """
    return _linearize(dynamics, tuple(passive))


@per_object(maxsize=256)
def _linearize(dynamics: Dynamics, passive: tuple[int, ...]) -> Linearization:
    n, m = dynamics.n, dynamics.m
    active = tuple(i for i in range(n) if i not in passive)
    u = input_symbols(m)
    # numerators[i]: F_i for i < m (x_i), q_b'' after (-x_i), as keys of `value` and `quotient`
    det, numerators, value, quotient = _cramer(dynamics, active, passive, u)
    qdd_b = numerators[m:]

    def feedback():
        parts = [{key: value(x) for key, x in num.items()} for num in numerators[:m]]
        return sympy.ImmutableMatrix([num[1] + sum(num[ui] * ui for ui in u) for num in parts]) / det

    return Linearization(
        dynamics=dynamics,
        active=active,
        passive=tuple(passive),
        rank_det=normalized(det),
        f_entries=tuple(quotient(num[1]) for num in qdd_b),
        G_entries=tuple(tuple(quotient(num[ui]) for ui in u) for num in qdd_b),
        u=u,
        feedback=feedback,
    )


def _cramer(dynamics, active, passive, u):
    """Cramer's rule for (4) with q_a'' = u: det (5); for each unknown x = (F, -q_b''), its
    numerator (of -x_i for q_b'') split into the part free of u and the coefficient of each u_j,
    each as a key; ``value(key)``, that numerator as an expression, and ``quotient(key)``, the
    normal form of numerator / det.

    The rows of (4) read [J^T | B_b] [F; -q_b''] = B_a u + h, so every numerator is a
    determinant of columns of G = [J^T | B | h] (`trigform.Minors`, shared by the partitions);
    a key is its columns and sign.  Rows are in (a, b) order as in (5); outside the Fourier ring,
    sympy's Berkowitz adjugate over expanded expressions, whose keys are the numerators.
    """
    n, m = dynamics.n, dynamics.m
    order = list(active) + list(passive)
    try:
        minors = minors_of(dynamics)
    except NotTrigonometricPolynomial:
        return _berkowitz_cramer(dynamics, active, passive, u)
    sign = permutation_sign(order)  # the rows of (5) in (a, b) order: det and numerators carry it
    h = m + n  # columns of G: J^T (0..m-1), B (m + j), h
    columns = list(range(m)) + [m + j for j in passive]
    det = minors.sympy(columns, sign)

    def numerator(i):
        s = -sign if i >= m else sign
        replaced = lambda column: (tuple(columns[:i] + [column] + columns[i + 1 :]), s)  # noqa: E731
        return {1: replaced(h), **{ui: replaced(m + j) for ui, j in zip(u, active)}}

    return (
        det,
        [numerator(i) for i in range(n)],
        lambda key: minors.sympy(*key),
        lambda key: minors.quotient(key, (columns, sign)),
    )


@per_object(maxsize=32)
def minors_of(dynamics):
    """The `Minors` of G = [J^T | B | c + e] for ``dynamics`` (built once per Dynamics object)."""
    return Minors(sympy.Matrix.hstack(dynamics.J.T, dynamics.B, dynamics.c + dynamics.e), expand_last=True)


def _berkowitz_cramer(dynamics, active, passive, u):
    n, m = dynamics.n, dynamics.m
    order = list(active) + list(passive)
    B, J = dynamics.B, dynamics.J
    matrix = sympy.Matrix.hstack(J.T, B[:, list(passive)]).extract(order, list(range(n)))
    rhs = (B[:, list(active)] * sympy.Matrix(u) + dynamics.c + dynamics.e).extract(order, [0])
    det = sympy.expand(matrix.det(method="berkowitz"))
    x_num = (matrix.adjugate(method="berkowitz") * rhs).applyfunc(sympy.expand)
    x_num = [-x if i >= m else x for i, x in enumerate(x_num)]
    zero_u = {ui: 0 for ui in u}
    numerators = [{1: x.subs(zero_u), **{ui: x.coeff(ui) for ui in u}} for x in x_num]
    return det, numerators, lambda x: x, lambda x: normalized(x / det)


def passive_choices(n: int, m: int):
    """Every choice of n - m passive coordinates, as index tuples."""
    return list(combinations(range(n), n - m))


def singular_set(lin: Linearization, ranges) -> dict:
    """Where the rank condition (5) fails: its equation and, for a determinant
    that depends on one coordinate, the solutions in that coordinate's range
    (numerically, see `roots_in_range`)."""
    det = lin.rank_det
    if det == 0:
        return {"equation": "0 = 0", "everywhere": True, "solutions": {}}
    coords = [(i, q) for i, q in enumerate(lin.dynamics.q) if q in det.free_symbols]
    if not coords:
        return {"equation": None, "everywhere": False, "solutions": {}}  # a nonzero constant
    solutions = {}
    if len(coords) == 1:
        i, q = coords[0]
        found = roots_in_range(det.xreplace(lin.dynamics.parameters), q, *ranges[i])
        if found is not None:
            solutions[str(q)] = found
    if worth_factoring(det):
        shown = factor(det)
    else:  # its primitive part, with a positive leading term
        shown = det.as_content_primitive()[1]
        shown = -shown if shown.could_extract_minus_sign() else shown
    _, shape = shown.as_independent(*lin.dynamics.q, as_Add=False)
    return {"equation": f"{shape} = 0", "everywhere": False, "solutions": solutions}


#: Roots closer than this to a multiple of pi/12 (or to 0) are reported as that value.
_SNAP = 1e-10


def roots_in_range(det: sympy.Expr, q: sympy.Symbol, lo: float, hi: float) -> list[float] | None:
    """The zeros of det(q) in [lo, hi], sorted; None when det is neither a trigonometric
    polynomial in q nor a polynomial in q.

    A trigonometric polynomial sum_k c_k e^{ikq} (|k| < 32) is sampled at 64 points, its
    coefficients c_k come from the FFT, and its zeros are the arguments of the roots of
    z^K sum_k c_k z^k on the unit circle; a polynomial's zeros are its real roots.  Both by
    ``numpy.roots``: multiple roots are found too, to about 1e-8.
    """
    f = lambdify([det], [q])
    trig_only = q not in det.xreplace({t: sympy.Integer(1) for t in det.atoms(sympy.sin, sympy.cos)}).free_symbols
    if trig_only and det.has(sympy.sin, sympy.cos):
        N = 64
        samples = f(2 * np.pi * np.arange(N) / N)[0]
        c = np.fft.fft(samples) / N  # c[k] for k = 0..31, c[N - k] for -k
        if np.abs(c[28:37]).max() > 1e-12 * np.abs(c).max():
            return None  # degree 28 or more: beyond what 64 samples resolve
        K = int(max(k for k in range(28) if abs(c[k]) > 1e-13 * np.abs(c).max()))
        coeffs = [c[k % N] for k in range(K, -K - 1, -1)]  # z^(2K) ... z^0 of z^K sum c_k z^k
        z = np.roots(coeffs) if K else np.array([])
        angles = np.angle(z[np.abs(np.abs(z) - 1) < 1e-6])
        found = [
            a + 2 * np.pi * j
            for a in angles
            for j in range(int(np.floor((lo - a) / (2 * np.pi))), int(np.ceil((hi - a) / (2 * np.pi))) + 1)
        ]
        step = np.pi / 12
        snap = lambda x: round(x / step) * step if abs(x - round(x / step) * step) < _SNAP else x  # noqa: E731
    elif not trig_only:
        try:
            poly = sympy.Poly(det, q)
        except sympy.PolynomialError:
            return None
        if poly.free_symbols - {q}:
            return None
        z = np.roots([complex(x) for x in poly.all_coeffs()])
        found = [x.real for x in z if abs(x.imag) <= 1e-9 * max(1.0, abs(x))]
        snap = lambda x: 0.0 if abs(x) < _SNAP else x  # noqa: E731
    else:
        return None
    inside = sorted(snap(float(x)) for x in found if lo - 1e-9 <= x <= hi + 1e-9)
    merged = []
    for x in inside:
        if not merged or x - merged[-1] > 1e-7:
            merged.append(x)
    return merged
