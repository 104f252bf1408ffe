"""The Fourier normal form decides zeros and dependencies exactly."""

import pytest
import sympy

from eectl.trigform import NotTrigonometricPolynomial, depends_on, fourier, is_zero, normal_form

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
