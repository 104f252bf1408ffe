"""Robot files: TOML -> a validated, immutable robot description.

The format is ``../shared/spec/robot-format.md`` (documented in the README).
Every number is kept exact (a sympy Rational, or a multiple of pi) so that the
symbolic derivation downstream gives exact results.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy


@dataclass(frozen=True)
class Link:
    """Inertial and geometric data of one link of a planar chain (SI units)."""

    mass: sympy.Expr
    length: sympy.Expr
    com: sympy.Expr
    inertia: sympy.Expr


@dataclass(frozen=True)
class Joint:
    """One joint of a planar serial chain; joint i moves link i."""

    name: str
    type: str  # "prismatic" or "revolute"
    axis: sympy.Expr
    range: tuple[float, float]
    link: Link


@dataclass(frozen=True)
class ExplicitModel:
    """A model entered as B(q), U(q) and p(q) (the ``[explicit]`` table)."""

    coordinates: tuple[str, ...]
    inertia: sympy.ImmutableMatrix  # n x n, symmetric
    potential: sympy.Expr
    task: tuple[sympy.Expr, ...]  # m end-effector coordinates p(q)
    ranges: tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class SteerDefaults:
    """The optional ``[steer]`` table; None where the file gives no value."""

    start: tuple[float, ...] | None = None
    start_velocity: tuple[float, ...] | None = None
    goal: tuple[float, ...] | None = None
    passive: tuple[str, ...] | None = None
    cycle_time: float | None = None
    max_accel: tuple[float, ...] | None = None
    phase1_gain: tuple[float, ...] | None = None


@dataclass(frozen=True)
class Robot:
    """A validated robot file.

    Expressions hold parameters as sympy Symbols (named as in ``[parameters]``)
    and joint coordinates as real Symbols named as in the file;
    ``parameters`` maps each parameter name to its exact value.
    Exactly one of ``joints`` and ``explicit`` is set.
    """

    name: str
    title: str
    source: str
    path: str
    content_hash: str  # sha256 hex digest of the file's bytes
    plane: str  # "horizontal" or "vertical"
    gravity: sympy.Expr
    base: tuple[sympy.Expr, sympy.Expr]
    parameters: tuple[tuple[str, sympy.Expr], ...]
    joints: tuple[Joint, ...] | None
    explicit: ExplicitModel | None
    steer: SteerDefaults

    @property
    def coordinates(self) -> tuple[str, ...]:
        if self.joints is not None:
            return tuple(j.name for j in self.joints)
        return self.explicit.coordinates

    @property
    def n(self) -> int:
        return len(self.coordinates)

    @property
    def m(self) -> int:
        return 2 if self.joints is not None else len(self.explicit.task)

    @property
    def ranges(self) -> tuple[tuple[float, float], ...]:
        if self.joints is not None:
            return tuple(j.range for j in self.joints)
        return self.explicit.ranges

    @property
    def parameter_values(self) -> dict[sympy.Symbol, sympy.Expr]:
        """Substitution that replaces every parameter symbol by its value."""
        return {sympy.Symbol(k, real=True): v for k, v in self.parameters}


def coordinate_symbol(name: str) -> sympy.Symbol:
    """The sympy symbol of a joint coordinate (real)."""
    return sympy.Symbol(name, real=True)


def velocity_symbol(name: str) -> sympy.Symbol:
    """The symbol of a joint velocity: the coordinate's name prefixed by ``d``."""
    return sympy.Symbol("d" + name, real=True)


def load_robot(path) -> Robot:
    """Read and validate a robot file; raise RobotFileError naming the key."""
    raise NotImplementedError
