"""The numeric functions steering and simulation need, compiled once per partition."""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np

from eectl.linearization import Linearization
from eectl.numeric import full_model, lambdify
from eectl.trigform import depends_on, is_zero


class _Effort(threading.local):
    evaluations = 0.0


_EFFORT = _Effort()
#: What an evaluation costs in `effort`: f~ and G~ at one point (`at`, the integration of (9))
#: is the unit, det (5) at one point a fifth of it (`at` takes both); a call over P points at
#: once 5 + P / 200 (measured: 33-70 us a point at a time, 0.2 ms + 0.15-0.5 us a point on
#: arrays, robots of 3 joints).
AT, DET_AT, CALL, POINT = 1.0, 0.2, 5.0, 1 / 200


def effort() -> float:
    """The evaluations of the models this thread has made so far, weighted by what they cost: a
    clock for the planners' budgets (`plan.shooting_budget`) that counts work, not seconds, so
    that a plan is found or refused alike on a busy and an idle machine."""
    return _EFFORT.evaluations


def _spend(cost: float) -> None:
    _EFFORT.evaluations += cost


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
    _full: object
    _reduced: object
    _det: object
    det_scale: float
    ranges: tuple = ()  # (lo, hi) of every coordinate, the robot file's joint ranges

    @classmethod
    def build(cls, lin: Linearization, form: str, ranges) -> NumericModel:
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
            _full=full,
            _reduced=reduced,
            _det=det_f,
            det_scale=scale,
            ranges=tuple((float(lo), float(hi)) for lo, hi in ranges),
        )

    def full(self, q, dq):
        """B (n, n), h = c + e (n,), J (m, n) at one state."""
        B, h, J = self._full.at(*q, *dq)
        return B, h.reshape(-1), J

    def reduced(self, q, dq):
        """f~ (n-m, ...) and G~ (n-m, m, ...) of (9); q, dq may be arrays of shape (n, ...)."""
        _spend(CALL + POINT * np.size(q[0]))
        f, G = self._reduced(*q, *dq)
        return f.reshape((self.n - self.m,) + f.shape[2:]), G

    def det(self, q):
        """Determinant of (5), normalized by its largest value over the joint ranges."""
        _spend(CALL + POINT * np.size(q[0]))
        return self._det(*q)[0] / self.det_scale

    def det_at(self, q):
        """`det` at one configuration, without numpy's per-call overhead."""
        _spend(DET_AT)
        return self._det.at(*q)[0] / self.det_scale

    def at(self, q, dq):
        """(normalized det (5), f~ (n-m,), G~ (n-m, m)) at one state, without numpy's per-call
        overhead (the integration of (9) calls it thousands of times)."""
        _spend(AT)
        f, G = self._reduced.at(*q, *dq)
        return self.det_at(q), f.reshape(self.n - self.m), G

    def feedback(self, q, dq, u):
        """F of (7) and the full-model accelerations it produces, at one state.

        Solves (4) with q_a'' = u for (F, q_b''), then q'' = B^-1 (J^T F - h) on
        the full model, independently of the reduced model.
        """
        B, h, J = self.full(q, dq)
        a, b = list(self.active), list(self.passive)
        M = np.hstack([J.T, -B[:, b]])
        F_qbdd = np.linalg.solve(M, B[:, a] @ np.asarray(u, dtype=float) + h)
        F = F_qbdd[: self.m]
        return F, np.linalg.solve(B, J.T @ F - h)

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
