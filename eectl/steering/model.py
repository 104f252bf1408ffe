"""The numeric functions steering and simulation need, compiled once per partition."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from eectl.analysis.linearization import Linearization
from eectl.model.numeric import full_model, lambdify
from eectl.model.trigform import depends_on, is_zero
from eectl.steering.budget import Budget
from eectl.steering.constants import AT, CALL, DET_AT, POINT


@dataclass(frozen=True)
class NumericModel:
    """Full model (3) and reduced model (8)-(9) of one partition, as numpy functions.

    Coordinates are in the robot's order; ``active`` and ``passive`` index them.
    """

    n: int
    m: int
    active: tuple[int, ...]
    passive: tuple[int, ...]
    form: str
    quadrature: bool  # f~ = f~(q_a, dq_a), G~ = G~(q_a) (triangular or Caplygin): q_b by quadratures
    caplygin: bool  # moreover f~ = 0
    G_depends_on_first_active: bool  # False: the velocity change of a cycle does not depend on U1
    det_coordinates: tuple[int, ...]  # the coordinates det (5) depends on
    _full: object
    _reduced: object
    _det: object
    det_scale: float
    ranges: tuple = ()  # (lo, hi) of every coordinate, the robot file's joint ranges
    turns: tuple[int, ...] = ()  # the revolute coordinates: a turn of 2 pi leaves the robot as it was
    #: what the evaluations cost, counted for the task planned with this model (and the task's
    #: other partitions' models: they share it)
    budget: Budget = field(default_factory=Budget, compare=False, repr=False)

    @classmethod
    def build(cls, lin: Linearization, form: str, ranges, turns=(), budget: Budget | None = None) -> NumericModel:
        dyn = lin.dynamics
        params = dyn.parameters
        f, G = lin.f_tilde.xreplace(params), lin.G_tilde.xreplace(params)
        det = lin.rank_det.xreplace(params)
        full = full_model(dyn)
        reduced = lambdify([f, G], list(dyn.q) + list(dyn.dq))
        det_f = lambdify([det], dyn.q)
        coarse = np.meshgrid(*[np.linspace(lo, hi, 9) for lo, hi in ranges], indexing="ij", sparse=True)
        scale = float(np.nanmax(np.abs(det_f(*coarse)[0]))) or 1.0
        quadrature = not depends_on(G, lin.q_b) and not depends_on(f, lin.q_b + lin.dq_b)
        caplygin = quadrature and all(is_zero(x) for x in f)
        return cls(
            n=dyn.n,
            m=dyn.m,
            active=lin.active,
            passive=lin.passive,
            form=form,
            quadrature=quadrature,
            caplygin=caplygin,
            G_depends_on_first_active=depends_on(G, [lin.q_a[0]]),
            det_coordinates=tuple(i for i, x in enumerate(dyn.q) if depends_on(det, [x])),
            _full=full,
            _reduced=reduced,
            _det=det_f,
            det_scale=scale,
            ranges=tuple((float(lo), float(hi)) for lo, hi in ranges),
            turns=tuple(turns),
            budget=Budget() if budget is None else budget,
        )

    @property
    def det_depends_on_passive(self) -> bool:
        """False: whether q_a's path meets the singular set does not depend on q_b."""
        return any(i in self.det_coordinates for i in self.passive)

    def full(self, q, dq):
        """B (n, n), h = c + e (n,), J (m, n) at one state."""
        B, h, J = self._full.at(*q, *dq)
        return B, h.reshape(-1), J

    def reduced(self, q, dq):
        """f~ (n-m, ...) and G~ (n-m, m, ...) of (9); q, dq may be arrays of shape (n, ...)."""
        self.budget.spend(CALL + POINT * np.size(q[0]))
        f, G = self._reduced(*q, *dq)
        return f.reshape((self.n - self.m,) + f.shape[2:]), G

    def det(self, q):
        """Determinant of (5), normalized by its largest value over the joint ranges."""
        self.budget.spend(CALL + POINT * np.size(q[0]))
        return self._det(*q)[0] / self.det_scale

    def det_at(self, q):
        """`det` at one configuration, without numpy's per-call overhead."""
        self.budget.spend(DET_AT)
        return self._det.flat_at(*q)[0] / self.det_scale

    def at(self, q, dq, u):
        """(normalized det (5), [q_b'' = f~ + G~ u]) at one state and input of floats, in plain
        floats (the integration of (9) calls it thousands of times)."""
        self.budget.spend(AT + DET_AT)
        r, m = self.n - self.m, self.m
        values = self._reduced.flat_at(*q, *dq)
        qdd_b = [values[i] + sum(values[r + i * m + j] * u[j] for j in range(m)) for i in range(r)]
        return self._det.flat_at(*q)[0] / self.det_scale, qdd_b

    def feedback(self, q, dq, u):
        """F of (7) and the full-model accelerations it produces, at one state.

        (4) with q_a'' = u, from B, h and J of (3) alone (not the reduced model), reads
        [J^T | -B_b] [F; q_b''] = B_a u + h; q'' = (u, q_b'') then satisfies (3) for that F.
        Solved in plain floats (`_solve`): the simulations call it thousands of times, and numpy's
        per-call overhead on 3 x 3 systems is most of their cost.
        """
        n, m, a, b = self.n, self.m, self.active, self.passive
        values = self._full.flat_at(*_floats(q), *_floats(dq))
        B, h, J = values[: n * n], values[n * n : n * n + n], values[n * n + n :]
        u = _floats(u)
        rows = [
            [J[k * n + i] for k in range(m)]
            + [-B[i * n + j] for j in b]
            + [h[i] + sum(B[i * n + j] * x for j, x in zip(a, u))]
            for i in range(n)
        ]
        x = _solve(rows)
        qdd = [0.0] * n
        for j, value in zip(a, u):
            qdd[j] = value
        for j, value in zip(b, x[m:]):
            qdd[j] = value
        return np.array(x[:m]), np.array(qdd)

    def forces(self, q, dq, u):
        """F of (7) at k states at once: q, dq of shape (k, n), u of shape (k, m); (k, m)."""
        k = len(q)
        B, h, J = (np.broadcast_to(np.asarray(x, dtype=float), np.shape(x)[:2] + (k,)) for x in self._full(*q.T, *dq.T))
        B, h, J = (
            np.moveaxis(B, -1, 0),
            np.moveaxis(h, -1, 0)[..., 0],
            np.moveaxis(J, -1, 0),
        )  # (k, n, n), (k, n), (k, m, n)
        a, b = list(self.active), list(self.passive)
        M = np.concatenate([np.swapaxes(J, 1, 2), -B[:, :, b]], axis=2)
        rhs = np.einsum("kij,kj->ki", B[:, :, a], u) + h
        return np.linalg.solve(M, rhs[..., None])[:, : self.m, 0]


def _solve(rows: list[list[float]]) -> list[float]:
    """x of A x = y for the augmented rows [A | y] (replaced in the list), by Gaussian elimination
    with partial pivoting (LAPACK's algorithm) in plain floats; LinAlgError where A is singular."""
    n = len(rows)
    for k in range(n):
        p = max(range(k, n), key=lambda i: abs(rows[i][k]))
        if rows[p][k] == 0.0:
            raise np.linalg.LinAlgError("Singular matrix")
        rows[k], rows[p] = rows[p], rows[k]
        pivot, tail = rows[k][k], rows[k][k + 1 :]
        for i in range(k + 1, n):
            row = rows[i]
            factor = row[k] / pivot
            if factor:
                rows[i] = row[: k + 1] + [x - factor * y for x, y in zip(row[k + 1 :], tail)]
    x = [0.0] * n
    for k in range(n - 1, -1, -1):
        row = rows[k]
        x[k] = (row[n] - sum(row[j] * x[j] for j in range(k + 1, n))) / row[k]
    return x


def _floats(x) -> list[float]:
    return x.tolist() if isinstance(x, np.ndarray) else [float(v) for v in x]
