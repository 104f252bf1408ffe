"""One cycle solved for U* (Sect. 6): U2* from the velocity change and U1* from the position
where the velocity change depends on U2 alone (Caplygin, G~ free of q_a1), else bounded least
squares on the integrated reduced model (shooting); k cycles sharing the change (`interpolated`)."""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq, least_squares

from eectl.steering.constants import PLAN_TOL
from eectl.steering.cycle import IntegrationError, cycle_pieces, propagate
from eectl.steering.plan import clear_many, ends_many


def interpolated(model, state, p_goal, delta, U_max, k):
    """k cycles whose targets split the changes of q_b and q_b' into equal parts."""
    b = model.passive[0]
    p0, v0 = state.q[b], state.dq[b]
    out = []
    for i in range(1, k + 1):
        target = (p0 + (p_goal - p0) * i / k, v0 * (1 - i / k))
        U = solve_cycle(model, state, delta, U_max, target)
        if U is None:
            return None
        state = propagate(model, state, cycle_pieces(delta, U))
        out.append(U)
    return out


def solve_cycle(model, state, delta, U_max, target):
    """U = (U1, U2) with |U_i| <= U_max_i taking (q_b, q_b') of ``state`` to ``target`` in one cycle."""
    if sequential(model):
        return _solve_sequential(model, state, delta, U_max, target)
    return solve_shooting(model, state, delta, U_max, target)


def sequential(model):
    """Whether a cycle's velocity change depends on U2 alone (Caplygin, G~ free of q_a1)."""
    return model.caplygin and not model.G_depends_on_first_active


def _solve_sequential(model, state, delta, U_max, target):
    """Sect. 6: U2* from the velocity change, then U1* from the position (affine in U1)."""
    b = model.passive[0]
    U2 = velocity_root(model, state, delta, U_max, target[1], U1=0.0)
    if U2 is None:
        return None
    p = [propagate(model, state, cycle_pieces(delta, (U1, U2))).q[b] - target[0] for U1 in (0.0, 1.0)]
    if abs(p[1] - p[0]) <= 1e-14:
        return None  # U1 does not move q_b (e.g. U2 = 0): no solution in this class
    U1 = -p[0] / (p[1] - p[0])
    if abs(U1) > U_max[0]:
        return None
    end = propagate(model, state, cycle_pieces(delta, (U1, U2)))
    if abs(end.q[b] - target[0]) > PLAN_TOL or abs(end.dq[b] - target[1]) > PLAN_TOL:
        return None
    return (float(U1), float(U2))


def velocity_root(model, state, delta, U_max, v_target, U1):
    """The U2 of smallest size, |U2| <= U_max_2, whose cycle ends with q_b' = v_target."""
    b = model.passive[0]

    def excess(U2):
        return propagate(model, state, cycle_pieces(delta, (U1, U2))).dq[b] - v_target

    grid = np.linspace(-U_max[1], U_max[1], 9)
    values = np.array(
        [s.dq[b] - v_target for s in ends_many(model, state, [cycle_pieces(delta, (U1, x)) for x in grid])]
    )
    clear = clear_many(model, state, delta, [(U1, x) for x in grid])  # a bracket across the singular set means nothing
    roots = [float(x) for x, f, ok in zip(grid, values, clear) if ok and abs(f) <= PLAN_TOL]
    roots += [
        root_of(excess, x0, x1)
        for x0, x1, f0, f1, ok0, ok1 in zip(grid, grid[1:], values, values[1:], clear, clear[1:])
        if ok0 and ok1 and f0 * f1 < 0
    ]
    roots = [r for r in roots if r is not None]
    return float(min(roots, key=abs)) if roots else None


def root_of(f, x0, x1):
    """A root of f in [x0, x1] by Brent's method, or None where f is undefined inside the bracket
    (NaN, or no value: the cycle meets the singular set of (7)) or the integration fails."""

    def value(x):
        y = f(x)
        if y is None or not np.isfinite(y):
            raise _Undefined
        return y

    try:
        return brentq(value, x0, x1, xtol=1e-15, rtol=1e-15)
    except (_Undefined, IntegrationError, ValueError):
        return None


class _Undefined(Exception):
    """f has no finite value at a point of the bracket."""


def solve_shooting(model, state, delta, U_max, target):
    """eta(U) = target by bounded least squares, from the first of several starts that converges.

    In a triangular or Caplygin form a residual comes with its forward-difference Jacobian (the
    steps of scipy's '2-point' rule) from one batched evaluation of the three cycles (`ends_many`),
    instead of three evaluations one after the other; a cycle that comes within CLEARANCE of the
    singular set of (5) (`clear_many`) is not integrated, and counts as far off like one that
    runs into it (its quadratures would take a thousand subintervals, for a cycle no plan keeps)."""
    b = model.passive[0]

    def residuals(Us):
        model.budget.check_shooting()
        variants = [cycle_pieces(delta, U) for U in Us]
        clear = clear_many(model, state, delta, Us) if model.quadrature else [True] * len(Us)
        ends = iter(ends_many(model, state, [x for x, ok in zip(variants, clear) if ok], alone=False))
        out = []
        for pieces, ok in zip(variants, clear):
            end = next(ends) if ok else None
            if ok and end is None:
                try:
                    end = propagate(model, state, pieces)
                except IntegrationError:  # the cycle runs into the singular set of (7)
                    ok = False
            out.append(np.array([end.q[b] - target[0], end.dq[b] - target[1]]) if ok else np.array([1e3, 1e3]))
        return out

    def residual(U):
        return residuals([U])[0]

    jacobians = {}

    def with_jacobian(U):
        """The residual at U, its Jacobian kept for `jacobian` (least_squares asks for it next)."""
        steps = forward_steps(U, U_max)
        values = residuals([U] + [U + np.eye(len(U))[i] * h for i, h in enumerate(steps)])
        jacobians[tuple(U)] = np.column_stack([(v - values[0]) / h for v, h in zip(values[1:], steps)])
        return values[0]

    def jacobian(U):
        known = jacobians.pop(tuple(U), None)
        if known is None:
            with_jacobian(U)
            known = jacobians.pop(tuple(U))
        return known

    fun, jac = (with_jacobian, jacobian) if model.quadrature else (residual, "2-point")

    for s1, s2 in [
        (0.3, 0.3),
        (-0.3, 0.3),
        (0.3, -0.3),
        (-0.3, -0.3),
        (0.7, 0.7),
        (-0.7, 0.7),
        (0.7, -0.7),
        (-0.7, -0.7),
    ]:
        x0 = np.array([s1, s2]) * U_max
        jacobians.clear()
        fit = least_squares(fun, x0, jac=jac, bounds=(-U_max, U_max), xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=100)
        if np.abs(fit.fun).max() <= PLAN_TOL:
            return (float(fit.x[0]), float(fit.x[1]))
    return None


def forward_steps(x, upper):
    """The steps of scipy's '2-point' rule at x in the box |x_i| <= upper_i: sqrt(eps) max(1, |x_i|)
    with the sign of x_i (+ at 0), reversed where it would leave the box, made exact in floats."""
    x = np.asarray(x, dtype=float)
    h = np.sqrt(np.finfo(float).eps) * np.where(x >= 0, 1.0, -1.0) * np.maximum(1.0, np.abs(x))
    h = np.where(np.abs(x + h) > upper, -h, h)
    return (x + h) - x
