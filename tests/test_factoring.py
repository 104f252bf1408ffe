"""FLINT's factorizations are sympy's, term for term (eectl.model.factoring)."""

import random

import pytest
import sympy

from eectl.model.factoring import factor, factor_list

x, y, z, a = sympy.symbols("x y z a", real=True)
s1, c1, s2, c2 = sympy.sin(x), sympy.cos(x), sympy.sin(y), sympy.cos(y)


def _random_factor(rng):
    gens = [s1, c1, s2, c2, z, a]
    terms = [
        sympy.Rational(rng.randint(-9, 9), rng.randint(1, 7)) * rng.choice(gens) ** rng.randint(0, 2)
        for _ in range(rng.randint(2, 4))
    ]
    return sympy.Add(*terms) + sympy.Rational(rng.randint(-5, 5), rng.randint(1, 4)) * rng.choice(gens)


@pytest.mark.parametrize("seed", range(24))
def test_random_products_factor_as_sympy_does(seed):
    rng = random.Random(seed)
    numerator = sympy.Mul(*(_random_factor(rng) ** rng.randint(1, 2) for _ in range(rng.randint(1, 2))))
    denominator = sympy.Mul(*(_random_factor(rng) for _ in range(rng.randint(0, 2))))
    scale = sympy.Rational(rng.randint(-30, 30) or 1, rng.randint(1, 30))
    expr = sympy.expand(scale * numerator)
    assert sympy.srepr(factor(expr)) == sympy.srepr(sympy.factor(expr))
    coeff, found = factor_list(expr)
    expected_coeff, expected = sympy.factor_list(expr)
    assert coeff == expected_coeff
    assert sorted(map(str, found)) == sorted(map(str, expected))
    quotient = expr / sympy.expand(denominator)
    assert sympy.srepr(factor(quotient)) == sympy.srepr(sympy.factor(quotient))


def test_signs_and_contents_are_normalized_as_sympy():
    expr = sympy.expand(-sympy.Rational(6, 35) * (2 * s1 - 3 * c2) ** 2 * (c1 * z - sympy.Rational(1, 2)))
    coeff, found = factor_list(expr)
    assert coeff == -sympy.Rational(3, 35)  # -6/35 * 1/2: the 1/2 of (c1 z - 1/2) = (2 c1 z - 1)/2
    square = next(f for f, k in found if k == 2)
    assert {f for f, k in found if k == 1} == {2 * c1 * z - 1}
    assert square in (2 * s1 - 3 * c2, 3 * c2 - 2 * s1)
    assert sorted(map(str, found)) == sorted(map(str, sympy.factor_list(expr)[1]))
    assert factor(expr) == sympy.factor(expr)


def test_what_flint_does_not_take_goes_to_sympy():
    univariate = x**2 - 2 * x + 1
    with_pi = sympy.pi * x * y + sympy.pi * x
    with_float = sympy.Float(0.5) * x * y + x
    for expr in (univariate, with_pi, with_float, sympy.Integer(6), x ** sympy.Rational(1, 2) * y + y):
        assert factor(expr) == sympy.factor(expr)
    coeff, found = factor_list(with_pi)  # pi is a generator to sympy as to FLINT
    assert (coeff, set(found)) == (1, {(sympy.pi, 1), (x, 1), (y + 1, 1)})
