"""sympy's ``factor`` and ``factor_list`` with the multivariate factorizations done by FLINT.

The printed forms (tidy) and the exceptional sets (`eectl.analysis.verdicts.zero_set`) factor polynomials
in the sines, cosines and prismatic coordinates of a chain.  sympy factors them in its dense
Python representation: for a 3-joint vertical chain, a second per numerator of f~(q, 0).
FLINT's ``fmpq_mpoly.factor`` takes milliseconds.  A factorization over QQ is unique up to
constant multiples, and FLINT normalizes each factor as sympy does (integer coefficients with
gcd 1, a positive leading coefficient in lex order of the generators), so the results are
sympy's own, term for term (tests/test_factoring.py).  Anything but a polynomial with rational
coefficients in two or more generators goes to sympy.  `worth_factoring` says when factoring an
expression for display is cheap enough to try.
"""

from __future__ import annotations

import functools
from collections import defaultdict

import flint
import sympy
from sympy.core.mul import _keep_coeff
from sympy.polys.domains import QQ, ZZ
from sympy.polys.polyerrors import PolynomialError


def factor(expr: sympy.Expr) -> sympy.Expr:
    """``sympy.factor(expr)`` for a rational function (the same expression)."""
    coeff, factors = _factor_list(sympy.sympify(expr))
    if factors is None:
        return sympy.factor(expr)
    return _keep_coeff(coeff, sympy.Mul(*(f**k for f, k in factors)))


def factor_list(expr: sympy.Expr) -> tuple[sympy.Expr, list[tuple[sympy.Expr, int]]]:
    """``sympy.factor_list(expr)`` for a polynomial: (constant, [(factor, multiplicity)]), the
    factors in an order of their own."""
    coeff, factors = _factor_list(sympy.sympify(expr))
    if factors is None or any(k < 0 for _, k in factors):
        return sympy.factor_list(expr)
    return coeff, factors


def _factor_list(expr):
    """(coeff, [(factor, k)]) of the numerator and the denominator of ``expr`` (k < 0), or
    (None, None) for an expression this module does not handle (then sympy does all of it).

    sympy brings ``expr`` to one fraction with ``together`` first; ``as_numer_denom`` gives the
    same rational function, whose factorization is unique, and costs a fraction of it."""
    coeff, factors = sympy.Integer(1), defaultdict(int)
    num, den = expr.as_numer_denom()
    for part, sign in ((num, 1), (den, -1)):
        for arg in sympy.Mul.make_args(part):
            if arg.is_Number:
                coeff *= arg**sign
                continue
            base, exp = arg.as_base_exp() if arg.is_Pow else (arg, sympy.Integer(1))
            if not exp.is_Integer or base.is_number:
                return None, None
            try:
                poly = sympy.Poly(base)
            except PolynomialError:
                return None, None
            c, found = _poly_factor_list(poly)
            coeff *= c ** (sign * exp)
            for f, k in found:
                factors[f.as_expr()] += sign * k * exp
    return coeff, [(f, k) for f, k in factors.items() if k]


def _poly_factor_list(poly: sympy.Poly):
    """``poly.factor_list()``, by FLINT for rational coefficients and several generators."""
    if poly.domain not in (ZZ, QQ) or len(poly.gens) < 2:
        return poly.factor_list()
    terms = {m: flint.fmpq(int(c.numerator), int(c.denominator)) for m, c in poly.terms()}
    content, found = _context(len(poly.gens)).from_dict(terms).factor()
    coeff, out = sympy.Rational(int(content.p), int(content.q)), []
    for f, k in found:  # FLINT's factors are sympy's: integer, primitive, leading coefficient > 0 in lex order
        integer = {m: ZZ(int(c.p)) for m, c in f.to_dict().items()}
        out.append((sympy.Poly.from_dict(integer, *poly.gens, domain=ZZ), int(k)))
    return coeff, out


@functools.lru_cache(maxsize=16)
def _context(n: int):
    return flint.fmpq_mpoly_ctx.get(tuple(f"x{i}" for i in range(n)), "lex")


#: Expressions larger than this (nodes of the tree) are not factored for display: factoring
#: them costs seconds to minutes and gives nothing a reader can use.
MAX_FACTOR_SIZE = 300


#: Rationals with a numerator or denominator above this (measured values, 0.1181 -> 1181/10000,
#: multiplied through a chain) make factoring slow and its result no easier to read.
MAX_FACTOR_DIGITS = 12


def expression_size(expr) -> int:
    """Nodes of the expression tree (a cheap measure of how large it is to show; remembered for
    expressions, as the printing asks it of one expression several times)."""
    if isinstance(expr, sympy.Basic) and not isinstance(expr, sympy.MatrixBase):
        return _size(expr)
    return sum(1 for _ in sympy.preorder_traversal(expr))


@functools.lru_cache(maxsize=4096)
def _size(expr) -> int:
    return sum(1 for _ in sympy.preorder_traversal(expr))


def worth_factoring(expr) -> bool:
    """Whether factoring ``expr`` for display is cheap and helps a reader: at most
    MAX_FACTOR_SIZE nodes and no rational of more than MAX_FACTOR_DIGITS digits."""
    return expression_size(expr) <= MAX_FACTOR_SIZE and short_numbers(expr)


def short_numbers(expr) -> bool:
    """No rational of more than MAX_FACTOR_DIGITS digits in ``expr``."""
    bound = 10**MAX_FACTOR_DIGITS
    return all(abs(r.p) < bound and r.q < bound for r in expr.atoms(sympy.Rational))
