"""Lagrangian dynamics B(q) q'' + c(q, q') + e(q) = J(q)^T u, eq. (3).

B comes from the kinetic energy, c from the Christoffel symbols of B, e from
the potential energy and the input map J = dp/dq from the coordinates p(q) the
inputs push: the tip position (the paper's force F), the tip position and the
last link's angle (a wrench), or the actuated joints' coordinates.  For a planar
chain every position is kept as a sum of terms ``coef * (cos phi, sin phi)``,
so that the dot products in the kinetic energy come out as ``cos(phi1 - phi2)``
and need no trigonometric simplification afterwards.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import sympy

from eectl.defaults import TIP_FORCE
from eectl.errors import RobotFileError
from eectl.model.numeric import file_model
from eectl.model.robot import Robot, coordinate_symbol, velocity_symbol


@dataclass(frozen=True)
class Dynamics:
    """The model (3) of one robot, with the parameters kept or substituted.

    Attributes
    ----------
    q, dq : tuple of sympy.Symbol, length n
        Joint coordinates and velocities (``dq1`` is the velocity of ``q1``).
    B : ImmutableMatrix, (n, n)
        Inertia matrix.
    c : ImmutableMatrix, (n, 1)
        Centrifugal and Coriolis terms, quadratic in dq.
    e : ImmutableMatrix, (n, 1)
        Gravity terms dU/dq.
    p : ImmutableMatrix, (m, 1)
        The coordinates the inputs push (the end-effector position for the paper's
        force); J = dp/dq is the (m, n) input map.
    inputs : tuple of str
        The names of the m inputs u (`Robot.inputs`).
    tip : ImmutableMatrix, (2, 1) or None
        The end-effector position of a chain (or of an explicit model with a planar task).
    parameters : dict
        Value of every parameter symbol still present in the expressions
        (empty unless the parameters were kept symbolic).
    """

    robot: str
    content_hash: str
    symbolic: bool
    q: tuple[sympy.Symbol, ...]
    dq: tuple[sympy.Symbol, ...]
    B: sympy.ImmutableMatrix
    c: sympy.ImmutableMatrix
    e: sympy.ImmutableMatrix
    p: sympy.ImmutableMatrix
    J: sympy.ImmutableMatrix
    inputs: tuple[str, ...]
    tip: sympy.ImmutableMatrix | None
    potential: sympy.Expr
    points: tuple  # planar chains: (x, y) of the base, of each link's origin (after its joint) and of the tip
    parameters: dict
    first_joint_angle: sympy.Expr | None  # Remark 1: angle of link 1 if joint 1 is revolute

    @property
    def n(self) -> int:
        return len(self.q)

    @property
    def m(self) -> int:
        return self.J.shape[0]

    @property
    def input_map(self) -> str:
        """How the text names J^T: the paper's "J^T" for an end-effector task, else "the input map J^T"."""
        pushed = self.inputs[:2] == TIP_FORCE or self.inputs[0] == "F1"
        return "J^T" if pushed else "the input map J^T"

    def christoffel_matrix(self) -> sympy.ImmutableMatrix:
        """C(q, q') with C q' = c and dB/dt - 2 C skew-symmetric."""
        n, B, q, dq = self.n, self.B, self.q, self.dq
        C = sympy.zeros(n, n)
        for i in range(n):
            for j in range(n):
                C[i, j] = sum(
                    (B[i, j].diff(q[k]) + B[i, k].diff(q[j]) - B[j, k].diff(q[i])) * dq[k] / 2 for k in range(n)
                )
        return sympy.ImmutableMatrix(C)


@functools.lru_cache(maxsize=32)
def derive(robot: Robot, symbolic: bool = False) -> Dynamics:
    """Derive the model (3) of a robot (once per process for equal robots: the result is immutable).

    Parameters
    ----------
    robot : Robot
    symbolic : bool
        Keep the ``[parameters]`` as symbols instead of substituting their values.
    """
    values = robot.parameter_values
    subs = {} if symbolic else values

    def fix(expr):
        return sympy.sympify(expr).xreplace(subs)

    q = tuple(coordinate_symbol(name) for name in robot.coordinates)
    dq = tuple(velocity_symbol(name) for name in robot.coordinates)
    first_angle, points = None, ()
    if robot.joints is not None:
        B, U, tip, angle, first_angle, points = _chain_model(robot, q, fix)
        p = _pushed(robot.actuation, q, tip, angle)
    else:
        model = robot.explicit
        B = sympy.Matrix(model.inertia).applyfunc(fix)
        U = fix(model.potential)
        p = sympy.Matrix([fix(x) for x in model.task])
        tip = p if robot.m == 2 else None
    c = _coriolis(B, q, dq)
    e = sympy.Matrix([U.diff(qi) for qi in q])
    J = p.jacobian(q)
    kept = {s: v for s, v in values.items() if symbolic and s in _free(B, U, p)}
    dynamics = Dynamics(
        robot=robot.name,
        content_hash=robot.content_hash,
        symbolic=symbolic,
        q=q,
        dq=dq,
        B=sympy.ImmutableMatrix(B),
        c=sympy.ImmutableMatrix(c),
        e=sympy.ImmutableMatrix(e),
        p=sympy.ImmutableMatrix(p),
        J=sympy.ImmutableMatrix(J),
        inputs=robot.inputs,
        tip=None if tip is None else sympy.ImmutableMatrix(tip),
        potential=U,
        points=points,
        parameters=kept,
        first_joint_angle=first_angle,
    )
    _check_positive_definite(robot, dynamics)
    return dynamics


def _pushed(actuation, q, tip, angle) -> sympy.Matrix:
    """The coordinates p(q) whose Jacobian is the input map: a generalized force u on p does the
    work u . dp, so J^T u is the force of each input on the joints (robot-format.md, [actuation])."""
    if actuation.kind == "joints":
        return sympy.Matrix([q[[str(x) for x in q].index(name)] for name in actuation.joints])
    return sympy.Matrix([*tip, angle]) if actuation.kind == "tip-wrench" else tip


def _free(*exprs):
    out = set()
    for x in exprs:
        out |= sympy.sympify(x).free_symbols
    return out


class _PlanarVector:
    """A planar vector as a sum of terms coef * (cos phi, sin phi)."""

    def __init__(self, terms=()):
        self.terms = tuple((c, phi) for c, phi in terms if c != 0)

    def __add__(self, other):
        return _PlanarVector(self.terms + other.terms)

    def diff(self, x):
        """d/dx, using d(cos phi, sin phi)/dphi = (cos(phi + pi/2), sin(phi + pi/2))."""
        out = []
        for c, phi in self.terms:
            out.append((c.diff(x), phi))
            out.append((c * phi.diff(x), phi + sympy.pi / 2))
        return _PlanarVector(out)

    def dot(self, other):
        return sympy.Add(*(c1 * c2 * sympy.cos(p1 - p2) for c1, p1 in self.terms for c2, p2 in other.terms))

    def xy(self):
        return (
            sympy.Add(*(c * sympy.cos(phi) for c, phi in self.terms)),
            sympy.Add(*(c * sympy.sin(phi) for c, phi in self.terms)),
        )


def _chain_model(robot, q, fix):
    """Kinetic energy matrix, potential, tip position and last link's angle of a planar chain."""
    n = len(q)
    theta = sympy.Integer(0)  # orientation of the previous link
    joint_pos = _PlanarVector()  # position of joint i relative to the base
    B = sympy.zeros(n, n)
    U = sympy.Integer(0)
    g = fix(robot.gravity)
    first_angle = None
    base = (fix(robot.base[0]), fix(robot.base[1]))
    points = [base]
    for i, joint in enumerate(robot.joints):
        link = joint.link
        axis = fix(joint.axis)
        if joint.type == "revolute":
            theta = theta + q[i] + axis
            origin = joint_pos
            if i == 0:
                first_angle = theta
        else:
            origin = joint_pos + _PlanarVector([(q[i], theta + axis)])
        com = origin + _PlanarVector([(fix(link.com), theta)])
        velocity_jacobian = [com.diff(qj) for qj in q]
        mass, inertia = fix(link.mass), fix(link.inertia)
        for j in range(n):
            for k in range(j, n):
                b = mass * velocity_jacobian[j].dot(velocity_jacobian[k])
                b += inertia * theta.diff(q[j]) * theta.diff(q[k])
                B[j, k] += b
                if k != j:
                    B[k, j] += b
        if robot.plane == "vertical":
            U += mass * g * (fix(robot.base[1]) + com.xy()[1])
        joint_pos = origin + _PlanarVector([(fix(link.length), theta)])
        x, y = origin.xy()
        points.append((base[0] + x, base[1] + y))
    x, y = joint_pos.xy()
    points.append((base[0] + x, base[1] + y))
    tip = sympy.Matrix([base[0] + x, base[1] + y])
    return B.applyfunc(sympy.expand), U, tip, theta, first_angle, tuple(points)


def _coriolis(B, q, dq):
    """c_i = sum_jk Gamma_ijk dq_j dq_k with the Christoffel symbols of B."""
    n = len(q)
    c = []
    for i in range(n):
        terms = []
        for j in range(n):
            for k in range(n):
                gamma = B[i, j].diff(q[k]) - B[j, k].diff(q[i]) / 2
                if gamma != 0:
                    terms.append(gamma * dq[j] * dq[k])
        c.append(sympy.expand(sympy.Add(*terms)))
    return sympy.Matrix(c)


def _check_positive_definite(robot, dynamics, samples=5):
    """Refuse a robot whose B(q) is not positive definite (e.g. all masses zero)."""
    rng = np.random.default_rng(0)
    lo, hi = np.array(robot.ranges).T
    points = np.array([rng.uniform(lo, hi) for _ in range(samples)]).T  # (n, samples)
    B = file_model(dynamics)(*points, *np.zeros_like(points))[0]  # (n, n, samples)
    for qs, Bq in zip(points.T, np.moveaxis(B, -1, 0)):
        if np.linalg.eigvalsh(Bq).min() <= 1e-12 * max(1.0, abs(Bq).max()):
            key = "joints" if robot.joints is not None else "explicit.inertia"
            raise RobotFileError(
                robot.path, key, f"the inertia matrix B(q) is not positive definite at q = {qs.round(3).tolist()}"
            )
