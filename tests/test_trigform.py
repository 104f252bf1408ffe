"""The Fourier normal form decides zeros and dependencies exactly."""

import pytest
import sympy

from eectl.trigform import NotTrigonometricPolynomial, decision_method, depends_on, fourier, is_zero, normal_form

x, y, a = sympy.symbols("x y a", real=True)


def test_pythagoras_and_angle_sums_vanish():
    assert is_zero(sympy.sin(x) ** 2 + sympy.cos(x) ** 2 - 1)
    assert is_zero(sympy.sin(x + y) - sympy.sin(x) * sympy.cos(y) - sympy.cos(x) * sympy.sin(y))
    assert not is_zero(sympy.sin(x) ** 2 - sympy.cos(x) ** 2)


def test_products_become_sums():
    assert fourier(2 * sympy.sin(x) * sympy.cos(x)) == sympy.sin(2 * x)
    assert fourier(sympy.cos(x) ** 2) == sympy.cos(2 * x) / 2 + sympy.Rational(1, 2)


def test_quotients_and_parameters():
    expr = a * sympy.sin(x) / sympy.cos(x) - a * sympy.tan(x)
    assert is_zero(expr)
    assert is_zero(normal_form(sympy.sin(2 * x) / (2 * sympy.cos(x))) - sympy.sin(x))


def test_dependence_that_cancels_is_not_dependence():
    expr = sympy.sin(x + y) ** 2 + sympy.cos(x + y) ** 2 + y
    assert not depends_on(expr, [x])
    assert depends_on(expr, [y])


def test_non_integer_angles_are_outside_the_form():
    with pytest.raises(NotTrigonometricPolynomial):
        fourier(sympy.sin(x / 2))
    # is_zero falls back to simplify there
    assert is_zero(sympy.sin(x / 2) ** 2 + sympy.cos(x / 2) ** 2 - 1)


def test_other_constants_and_offsets():
    """sqrt(2) and the angle offset 1 are outside the Gaussian rationals: the expression domain takes them."""
    assert is_zero(sympy.sqrt(2) * (sympy.sin(x) ** 2 + sympy.cos(x) ** 2) - sympy.sqrt(2))
    assert is_zero(sympy.cos(x + 1) - sympy.cos(x) * sympy.cos(1) + sympy.sin(x) * sympy.sin(1))
    assert not is_zero(sympy.cos(x + 1) - sympy.cos(x))


# --- exact domains for measured offsets and 30/45/60-degree axes (issue 10) ---------------------


def test_rational_offsets_are_exact_and_canonical():
    """cos(x + r) with rational offsets r: powers of one transcendental exp(i beta)."""
    r1, r2 = sympy.Rational(-147, 200), sympy.Rational(-9, 250)
    assert is_zero(sympy.cos(x + r1) - sympy.cos(x) * sympy.cos(r1) + sympy.sin(x) * sympy.sin(r1))
    assert is_zero(sympy.sin(x + r1 + r2) - sympy.sin(x + r1) * sympy.cos(r2) - sympy.cos(x + r1) * sympy.sin(r2))
    assert not is_zero(sympy.cos(x + r1) - sympy.cos(x + r2))
    # a numeric identity between offsets: cos(2r) = 2 cos(r)^2 - 1
    assert is_zero(sympy.cos(2 * r1) - 2 * sympy.cos(r1) ** 2 + 1)
    assert "exp(i*1/1000)" in decision_method(
        sympy.cos(x - sympy.Rational(3, 10)), sympy.sin(y + sympy.Rational(1, 1000))
    )


def test_pi_rational_axes_and_radicals_live_in_a_number_field():
    """A 60-degree slider: cos(q + pi/3) and sqrt(3)/2 side by side, and 1/(2 + 5 sqrt(3))."""
    e = sympy.cos(x + sympy.pi / 3) - sympy.cos(x) / 2 + sympy.sqrt(3) * sympy.sin(x) / 2
    assert is_zero(e)
    assert is_zero(e / (2 + 5 * sympy.sqrt(3)))
    assert not is_zero(sympy.cos(x + sympy.pi / 3) - sympy.cos(x))
    assert is_zero(sympy.cos(2 * x + sympy.pi / 7) ** 2 + sympy.sin(2 * x + sympy.pi / 7) ** 2 - 1)
    assert "number field" in decision_method(e / (2 + 5 * sympy.sqrt(3)))
    assert (
        decision_method(sympy.sin(x) * a)
        == "exact: Fourier normal form with coefficients in the Gaussian rationals QQ(i)"
    )


def test_outside_the_exact_domains_the_method_says_so():
    assert decision_method(sympy.pi * sympy.sin(x)).startswith("exact up to sympy's expression domain")
    assert decision_method(sympy.sqrt(x) + sympy.sin(x)).startswith("heuristic")
    assert decision_method(sympy.exp(x)).startswith("heuristic")


def test_dependence_in_the_ring_matches_the_derivative():
    assert depends_on(sympy.sin(x + y) / sympy.cos(y), [x])
    assert not depends_on(sympy.sin(x) * sympy.cos(y) / (sympy.sin(x) * (1 + sympy.cos(y) ** 2)), [x])
    assert depends_on(a * sympy.cos(x - sympy.Rational(1, 3)), [a])


def test_minors_are_the_determinants_of_the_chosen_columns_in_their_order():
    import itertools

    from eectl.trigform import Minors

    d = sympy.Symbol("d", real=True)
    G = sympy.Matrix(
        [
            [sympy.cos(x), 1, sympy.sin(x + y - sympy.Rational(3, 10)), 2 * d * sympy.cos(y)],
            [sympy.sin(y), sympy.cos(x - y), a, d**2 * sympy.sin(x)],
            [3, sympy.sin(x) * sympy.cos(y), sympy.cos(2 * y), d + 1],
        ]
    )
    for expand_last in (False, True):
        minors = Minors(G, expand_last=expand_last)
        for columns in itertools.permutations(range(4), 3):
            for sign in (1, -1):
                expected = sign * G.extract([0, 1, 2], list(columns)).det()
                assert is_zero(minors.sympy(columns, sign) - expected), (columns, sign, expand_last)
