"""Is an explicit B(q) the inertia of a robot?  Checked where it can be: positive definite and
finite on a grid of the ranges and at pseudo-random configurations (read by `eectl.model.robot`
for ``[explicit]`` files and by `eectl.studies.sweep` at every swept parameter point)."""

from __future__ import annotations

import numpy
import sympy

# An explicit B(q) is checked for positive definiteness on a grid of the ranges
# (GRID_POINTS per coordinate, which puts a point at the middle of each range,
# at most GRID_MAX configurations) and at SAMPLES pseudo-random configurations.
GRID_POINTS = 9
GRID_MAX = 6561
SAMPLES = 64
SEED = 20240601
SINGULAR_TOLERANCE = 1e-10  # relative to the largest eigenvalue


def inertia_configurations(B, coordinates, ranges) -> numpy.ndarray:
    """The configurations (rows) where an explicit B(q) is checked: a grid of the ranges over the
    coordinates B depends on (the middle of each range among them) and pseudo-random ones."""
    used = [i for i, c in enumerate(coordinates) if sympy.Symbol(c, real=True) in B.free_symbols]
    lo, hi = numpy.array(ranges, dtype=float).T
    points_per = max(2, min(GRID_POINTS, int(GRID_MAX ** (1 / max(1, len(used))))) | 1)
    axes = [
        numpy.linspace(lo[i], hi[i], points_per) if i in used else numpy.array([(lo[i] + hi[i]) / 2])
        for i in range(len(coordinates))
    ]
    grid = numpy.stack(numpy.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(coordinates))
    random = numpy.random.default_rng(SEED).uniform(lo, hi, size=(SAMPLES, len(coordinates)))
    return numpy.concatenate([grid, random])


def inertia_problem(matrices, q) -> str | None:
    """Why the inertias ``matrices`` (one per row of ``q``, the `inertia_configurations`) are not
    those of a robot: not finite, singular or not positive definite somewhere; None if they are."""
    checked = f"(checked at {len(q)} configurations: a grid of the ranges and {SAMPLES} random points)"
    finite = numpy.isfinite(matrices).all(axis=(1, 2))
    if not finite.all():
        return f"not finite at {_where(q[~finite][0])} {checked}"
    eigenvalues = numpy.linalg.eigvalsh(matrices)
    scale = numpy.abs(eigenvalues).max(axis=1)
    singular = (scale == 0) | (numpy.abs(eigenvalues).min(axis=1) <= SINGULAR_TOLERANCE * scale)
    negative = ~singular & (eigenvalues.min(axis=1) < 0)
    if singular.all():
        return f"singular inertia: det B(q) = 0 at every checked configuration {checked}"
    if negative.any():
        return f"not positive definite at {_where(q[negative][0])} {checked}"
    if singular.any():
        return f"not positive definite: singular at {_where(q[singular][0])} {checked}"
    return None


def _where(q) -> str:
    return "q = (" + ", ".join(f"{x:.3g}" for x in q) + ")"
