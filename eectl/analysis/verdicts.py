"""Verdicts of the controllability tests of Sect. 4 from the exact structure of psi (27).

Condition (26) holds at a regular equilibrium q for the pair (j, k) when psi_jj(q) = 0 and
psi_jk(q) != 0.  Each psi_jk is a trigonometric rational function, analytic where (5) holds, so
it is either identically zero (decided exactly in the Fourier ring) or zero only on a proper
analytic subset: a thin set, with no interior and of measure zero.  Hence, for each pair,

- psi_jj not identically zero: (26) can hold only on the thin zero set of psi_jj: inconclusive;
- psi_jj = 0 and psi_jk = 0 identically: (26) holds nowhere: inconclusive;
- psi_jj = 0 identically, psi_jk not: (26) holds off the zero set of psi_jk, its exceptional
  set: "holds" when that set provably has no regular point in the ranges, else
  "holds generically", with the set's equation.

The grid never decides a verdict; it gives the maps and the fractions.  The input-change test
(Psi indefinite, README) is exact where det Psi = -psi_12^2 (a zero diagonal entry) and is
otherwise searched on a fixed grid that does not depend on ``--grid``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from itertools import combinations

import numpy as np
import sympy

from eectl.analysis.linearization import roots_in_range
from eectl.model.factoring import factor_list, worth_factoring
from eectl.model.numeric import lambdify
from eectl.model.trigform import fourier, is_zero, normal_form
from eectl.model.trigring import NotTrigonometricPolynomial

HOLDS, GENERIC, PART, INCONCLUSIVE = "holds", "holds generically", "holds on part", "inconclusive"
#: Verdicts from strongest to weakest.
VERDICTS = (HOLDS, GENERIC, PART, INCONCLUSIVE)


@dataclass(frozen=True)
class Verdict:
    """A verdict, the equation of its exceptional set (None: there is none), and why."""

    verdict: str
    exceptional_set: str | None
    reason: str
    method: str


def condition26(psi: sympy.Matrix, j: int, k: int, det: sympy.Expr, coords, ranges) -> Verdict:
    """The verdict of (26) for the pair (j, k) (0-based), from psi_jj and psi_jk."""
    exact = "exact: psi_jj and psi_jk tested for identical zero in the Fourier ring"
    if not is_zero(psi[j, j]):
        return Verdict(
            INCONCLUSIVE,
            None,
            f"psi_{j + 1}{j + 1} is not identically zero, so (26) can hold only on its zero set, a thin set",
            exact,
        )
    if is_zero(psi[j, k]):
        return Verdict(
            INCONCLUSIVE,
            None,
            f"psi_{j + 1}{j + 1} and psi_{j + 1}{k + 1} are both identically zero: (26) holds nowhere",
            exact,
        )
    equation = zero_set(sympy.fraction(psi[j, k])[0], det, coords, ranges)
    return _off(
        equation,
        f"psi_{j + 1}{j + 1} = 0 identically and psi_{j + 1}{k + 1} vanishes at no configuration "
        "of the ranges where (5) holds",
        f"psi_{j + 1}{j + 1} = 0 identically; psi_{j + 1}{k + 1} vanishes only where {{}}",
        exact,
    )


def _off(equation, holds_reason, generic_reason, method) -> Verdict:
    """ "holds" when there is no exceptional set, else "holds generically" off ``equation``
    (``generic_reason`` names it at its "{}")."""
    if equation is None:
        return Verdict(HOLDS, None, holds_reason, method)
    return Verdict(GENERIC, equation, generic_reason.format(equation), method)


def condition26_general(psi: dict, j: int, m: int, det: sympy.Expr, coords, ranges):
    """The generalized (26) for n - m = r > 1 with the index j (0-based): psi~_jj = 0 and the
    vectors psi~_jk (k != j) span R^r (README: the proof of Prop. 3 carries over, with the same
    weights).  Returns the verdict, the k of the first r x r minor that is not identically zero
    (or ()) and that minor in normal form (or 0)."""
    exact = "exact: psi~_jj and the r x r minors of [psi~_jk, k != j] tested for identical zero in the Fourier ring"
    vec = lambda a, b: psi[min(a, b), max(a, b)]  # noqa: E731
    r = vec(j, j).rows
    if not all(is_zero(x) for x in vec(j, j)):
        return (
            Verdict(
                INCONCLUSIVE,
                None,
                f"psi~_{j + 1}{j + 1} is not identically zero, so the condition can hold "
                "only on its zero set, a thin set",
                exact,
            ),
            (),
            sympy.Integer(0),
        )
    others = [k for k in range(m) if k != j]
    minors = []
    for ks in combinations(others, r):
        minor = normal_form(sympy.Matrix.hstack(*(vec(j, k) for k in ks)).det(method="berkowitz"))
        if minor != 0:
            minors.append((ks, minor))
    if not minors:
        return (
            Verdict(
                INCONCLUSIVE,
                None,
                f"psi~_{j + 1}{j + 1} = 0 but the psi~_{j + 1}k, k != {j + 1}, never span "
                f"R^{r}: every {r} x {r} minor is identically zero",
                exact,
            ),
            (),
            sympy.Integer(0),
        )
    equations = [zero_set(sympy.fraction(minor)[0], det, coords, ranges) for _, minor in minors]
    equation = None if any(e is None for e in equations) else " and ".join(equations)
    verdict = _off(
        equation,
        f"psi~_{j + 1}{j + 1} = 0 identically and the psi~_{j + 1}k span R^{r} at every "
        "configuration of the ranges where (5) holds",
        f"psi~_{j + 1}{j + 1} = 0 identically; the psi~_{j + 1}k span R^{r} except where {{}}",
        exact,
    )
    return (verdict, *minors[0])


def zero_set(expr: sympy.Expr, det: sympy.Expr, coords, ranges) -> str | None:
    """The equation of the zeros of the trigonometric polynomial ``expr`` where (5) holds, from
    its real factors, or None when provably there are none in the ranges.

    A factor is left out when it never vanishes (a constant term larger than the sum of the
    other Fourier coefficients), when it is a factor of det (5) (its zeros are singular), or when
    it depends on one angle only and has no root in that angle's range (FFT, `roots_in_range`).
    """
    coords = [q for q in coords if q in expr.free_symbols]
    if not coords:
        return None
    factors = _factors(expr)
    singular = _factors(det) if det.free_symbols else ()
    kept = [
        f
        for f in factors
        if f.free_symbols & set(coords)
        and not _never_zero(f, coords)
        and not any(_proportional(f, g) for g in singular)
        and _regular_roots(f, det, coords, ranges)
    ]
    if not kept:
        return None
    return f"{sympy.Mul(*kept)} = 0"


@functools.lru_cache(maxsize=256)
def _factors(expr):
    """Real factors of a trigonometric polynomial, written in sines and cosines of the coordinates
    (one factor, itself, when it is too large to factor)."""
    if not worth_factoring(expr):
        return (expr,)
    _, factors = factor_list(sympy.expand_trig(expr))
    return tuple(f for f, _ in factors)


def _never_zero(f, coords) -> bool:
    """|c_0| > sum |c_k| in the Fourier form of f: then f has no real zero."""
    try:
        form = fourier(f)
    except NotTrigonometricPolynomial:  # outside the ring: not provably nonzero
        return False
    constant, rest = form.as_independent(*coords, as_Add=True)
    if not constant.is_number or constant == 0:
        return False
    bound = 0
    for term in sympy.Add.make_args(rest):
        c, trig = term.as_independent(*coords, as_Add=False)
        if not (c.is_number and isinstance(trig, (sympy.sin, sympy.cos))):
            return False  # a polynomial in a prismatic coordinate: not bounded this way
        bound += abs(c)
    return bool(abs(constant) > bound)


def _proportional(f, g) -> bool:
    """f = c g for a nonzero constant c, as polynomials in their symbols and functions (the
    sines and cosines of the factors): f lc(g) = g lc(f)."""
    try:
        (pf, pg), _ = sympy.parallel_poly_from_expr([f, g])
    except sympy.PolynomialError:
        ratio = sympy.cancel(f / g)
        return ratio.is_number and ratio != 0
    return not (pf.is_zero or pg.is_zero) and pf * pg.LC() == pg * pf.LC()


def _regular_roots(f, det, coords, ranges) -> bool:
    """False when f depends on one angle only and has no root in its range, or only roots where
    det (5), a function of that angle alone, vanishes too (FFT and numpy.roots, `roots_in_range`)."""
    free = [q for q in coords if q in f.free_symbols]
    if len(free) != 1:
        return True
    q = free[0]
    found = roots_in_range(f, q, *ranges[q])
    if found is None:
        return True  # not a trigonometric polynomial in q: its roots are not known
    if not found:
        return False
    if det.free_symbols - {q}:
        return True
    value = lambdify([det], [q])
    scale = float(np.abs(value(np.linspace(*ranges[q], 65))[0]).max()) or 1.0
    return any(abs(float(value(x)[0])) > 1e-6 * scale for x in found)  # a double root: about 1e-8


def input_change(psi: sympy.Matrix, det: sympy.Expr, coords, ranges, search) -> Verdict:
    """The verdict of (26) after a constant input change u = T v: Psi(q) indefinite.

    ``search()`` gives, over a fixed grid, whether Psi is indefinite at some point and a point
    where it is robustly definite (all eigenvalues of one sign, above 1e-6 of their scale), or None.
    """
    m = psi.shape[0]
    if m == 2 and (is_zero(psi[0, 0]) or is_zero(psi[1, 1])):
        exact = "exact: a zero diagonal entry of Psi (Fourier ring), so det Psi = -psi_12^2"
        if is_zero(psi[0, 1]):
            return Verdict(
                INCONCLUSIVE,
                None,
                "Psi has a zero diagonal entry and psi_12 = 0 identically: it is semidefinite everywhere",
                exact,
            )
        equation = zero_set(sympy.fraction(psi[0, 1])[0], det, coords, ranges)
        return _off(
            equation, "det Psi = -psi_12^2 < 0 wherever (5) holds", "det Psi = -psi_12^2 < 0 except where {}", exact
        )
    indefinite, definite = search()
    sampled = (
        "sampled: the eigenvalues of Psi on a fixed search grid (independent of --grid); "
        "indefinite and definite parts are open sets"
    )
    if indefinite and definite is not None:
        return Verdict(
            PART,
            None,
            f"Psi is indefinite at some configurations and definite at others (e.g. q = "
            f"({', '.join(f'{x:.4g}' for x in definite)})), both on open sets",
            sampled,
        )
    if indefinite:
        equation = "det(Psi) = 0" if m == 2 else "Psi singular"
        return Verdict(
            GENERIC,
            equation,
            "Psi is indefinite at every point of the search grid off the zero set of det Psi",
            sampled,
        )
    return Verdict(INCONCLUSIVE, None, "Psi is semidefinite at every point of the search grid", sampled)


#: Points of the fixed search grid in all, at most, beyond 5 coordinates (17^5 = 1.4 million at 5).
SEARCH_BUDGET = 2**20


def search_points(dimensions: int) -> int:
    """Points per coordinate of the fixed search grid: about 2^16 in all, at least 17 each up to 5
    coordinates; beyond, at most SEARCH_BUDGET in all (10 for 6 coordinates, 7 for 7: 17 each would
    be 24 and 410 million points, hours for a chain of 7 or 8 joints with one free joint)."""
    if dimensions <= 5:
        return {0: 1, 1: 4097, 2: 257, 3: 41}.get(dimensions, 17)
    return int(SEARCH_BUDGET ** (1 / dimensions) + 1e-9)


def equilibria(f0, coords, ranges, det) -> tuple[str, bool]:
    """Which configurations are equilibria (q, 0), f~(q, 0) = 0 (Prop. 3 speaks of them only),
    in words, and whether there is any where (5) holds."""
    if all(is_zero(x) for x in f0):
        return "every configuration: f~(q, 0) = 0 identically", True
    equations = [zero_set(sympy.fraction(normal_form(x))[0], det, coords, ranges) for x in f0]
    if any(e is None for e in equations):
        return "none: f~(q, 0) != 0 at every regular configuration of the ranges", False
    return (
        f"the configurations with f~(q, 0) = 0 ({'; '.join(equations)}); the verdict is for these, "
        "the grid's fractions are over all configurations"
    ), True


NO_EQUILIBRIUM = Verdict(
    INCONCLUSIVE,
    None,
    "no equilibrium: f~(q, 0) != 0 wherever (5) holds, so Prop. 3 does not apply",
    "exact: f~(q, 0) has no zero off the singular set (its factors)",
)
