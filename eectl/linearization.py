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

from dataclasses import dataclass
from itertools import combinations

import sympy

from eectl.dynamics import Dynamics
from eectl.trigform import normalized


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
        The feedback (7) as a function of (q, q', u), unsimplified.
    f_tilde : ImmutableMatrix, (n - m, 1)
        Drift f~(q, q') of (9).
    G_tilde : ImmutableMatrix, (n - m, m)
        Input matrix G~(q) of (9).
    u : tuple of sympy.Symbol
        Auxiliary inputs u1..um of (8).
    """

    dynamics: Dynamics
    active: tuple[int, ...]
    passive: tuple[int, ...]
    rank_det: sympy.Expr
    F: sympy.ImmutableMatrix
    f_tilde: sympy.ImmutableMatrix
    G_tilde: sympy.ImmutableMatrix
    u: tuple[sympy.Symbol, ...]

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
            sympy.BlockMatrix(
                [[sympy.eye(m), -Bab * Bbb.inv()], [-Bab.T * Baa.inv(), sympy.eye(r)]]
            ).as_explicit()
        )

    def blocks(self):
        """B_aa, B_ab, B_bb of (4)."""
        B = self.dynamics.B
        a, b = list(self.active), list(self.passive)
        return B.extract(a, a), B.extract(a, b), B.extract(b, b)


def input_symbols(m: int) -> tuple[sympy.Symbol, ...]:
    return tuple(sympy.Symbol(f"u{i + 1}", real=True) for i in range(m))


def linearize(dynamics: Dynamics, passive: tuple[int, ...]) -> Linearization:
    """Partial feedback linearization for the passive coordinates ``passive``.

    Parameters
    ----------
    dynamics : Dynamics
    passive : tuple of int
        Indices of the n - m passive coordinates q_b.
    """
    n, m = dynamics.n, dynamics.m
    active = tuple(i for i in range(n) if i not in passive)
    order = list(active) + list(passive)
    B, J = dynamics.B, dynamics.J
    h = dynamics.c + dynamics.e
    u = input_symbols(m)
    # The matrix of (5), rows in (a, b) order.  With the unknowns (F, -q_b'')
    # the rows of (4) read  rank_matrix [F; -q_b''] = B_{.a} u + h.
    rank_matrix = sympy.Matrix.hstack(J.T, B[:, list(passive)]).extract(order, list(range(n)))
    rhs = (B[:, list(active)] * sympy.Matrix(u) + h).extract(order, [0])
    det = sympy.expand(rank_matrix.det(method="berkowitz"))
    # Cramer's rule: x = adj(M) rhs / det(M); nothing is simplified yet.
    x_num = (rank_matrix.adjugate(method="berkowitz") * rhs).applyfunc(sympy.expand)
    qdd_b = [-x_num[m + i, 0] for i in range(n - m)]
    zero_u = {ui: 0 for ui in u}
    return Linearization(
        dynamics=dynamics,
        active=active,
        passive=tuple(passive),
        rank_det=normalized(det),
        F=sympy.ImmutableMatrix(x_num[:m, 0]) / det,
        f_tilde=sympy.ImmutableMatrix([[normalized(num.subs(zero_u) / det)] for num in qdd_b]),
        G_tilde=sympy.ImmutableMatrix([[normalized(num.coeff(ui) / det) for ui in u] for num in qdd_b]),
        u=u,
    )


def passive_choices(n: int, m: int):
    """Every choice of n - m passive coordinates, as index tuples."""
    return list(combinations(range(n), n - m))


def singular_set(lin: Linearization, ranges) -> dict:
    """Where the rank condition (5) fails: its equation and, for a determinant
    that depends on one coordinate, the solutions in that coordinate's range."""
    det = lin.rank_det
    if det == 0:
        return {"equation": "0 = 0", "everywhere": True, "solutions": {}}
    coords = [(i, q) for i, q in enumerate(lin.dynamics.q) if q in det.free_symbols]
    if not coords:
        return {"equation": None, "everywhere": False, "solutions": {}}  # a nonzero constant
    solutions = {}
    if len(coords) == 1:
        i, q = coords[0]
        lo, hi = ranges[i]
        interval = sympy.Interval(lo - 1e-12, hi + 1e-12)  # ranges are floats: keep +-pi in
        found = sympy.solveset(det.xreplace(lin.dynamics.parameters), q, interval)
        if isinstance(found, sympy.FiniteSet):
            solutions[str(q)] = sorted(float(s) for s in found)
    _, shape = sympy.factor(det).as_independent(*lin.dynamics.q, as_Add=False)
    return {"equation": f"{shape} = 0", "everywhere": False, "solutions": solutions}
