"""Tests of eectl.model.expressions: the grammar of expressions in robot files."""

import builtins
import math
import time
from fractions import Fraction

import pytest
import sympy
import sympy.parsing.sympy_parser
from hypothesis import given
from hypothesis import strategies as st

from eectl.errors import ExpressionError
from eectl.model.expressions import check_name, exact_number, parse_expression

L = sympy.Symbol("l", real=True)
Q1 = sympy.Symbol("q1", real=True)
NAMES = {"l": L, "q1": Q1}


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("-2**2", -4),  # ** binds tighter than unary minus on its left
        ("(-2)**2", 4),
        ("2**-1", sympy.Rational(1, 2)),  # unary minus in an exponent
        ("-3**-2", sympy.Rational(-1, 9)),
        ("2*3+4", 10),
        ("2+3*4", 14),
        ("2-3-4", -5),  # left-associative
        ("2/4/2", sympy.Rational(1, 4)),
        ("+-+1", -1),
        ("--1", 1),
        ("2*-3", -6),
        ("(1+2)*(3-5)", -6),
        ("2**(1/2)", sympy.sqrt(2)),
        ("sin(pi/6)", sympy.Rational(1, 2)),
        ("cos(pi)", -1),
        ("tan(pi/4)", 1),
        ("sqrt(4)", 2),
        ("exp(0)", 1),
        ("  1 +\n 2\t", 3),
    ],
)
def test_precedence_and_values(text, expected):
    assert parse_expression(text, {}) == expected


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("0.5", sympy.Rational(1, 2)),
        ("0.1+0.2", sympy.Rational(3, 10)),
        ("1e-3", sympy.Rational(1, 1000)),
        ("2.5e2", sympy.Integer(250)),
        ("1E+2", sympy.Integer(100)),
        (".25", sympy.Rational(1, 4)),
        ("3.", sympy.Integer(3)),
        ("007", sympy.Integer(7)),
    ],
)
def test_decimal_literals_are_exact_rationals(text, expected):
    value = parse_expression(text, {})
    assert value == expected
    assert isinstance(value, sympy.Rational)


def test_names_and_pi():
    assert parse_expression("1.0*l**2/12 + pi*q1", NAMES) == L**2 / 12 + sympy.pi * Q1
    assert parse_expression("-l**2", NAMES) == -(L**2)


@st.composite
def _trees(draw, depth=0):
    """Random arithmetic on small integers: (text, exact value)."""
    if depth > 3 or draw(st.booleans()):
        n = draw(st.integers(-20, 20))
        return f"({n})", Fraction(n)
    op = draw(st.sampled_from("+-*/"))
    left_text, left = draw(_trees(depth + 1))
    right_text, right = draw(_trees(depth + 1))
    if op == "/" and right == 0:
        op = "*"
    value = {"+": left + right, "-": left - right, "*": left * right, "/": left / (right or 1)}[op]
    return f"({left_text} {op} {right_text})", value


@given(_trees())
def test_arithmetic_is_exact(case):
    text, value = case
    assert parse_expression(text, {}) == sympy.Rational(value.numerator, value.denominator)


@given(st.decimals(allow_nan=False, allow_infinity=False, places=6, min_value=-1e6, max_value=1e6))
def test_decimals_parse_to_their_exact_value(number):
    expected = Fraction(number)
    value = parse_expression(f"{number:f}", {})
    assert value == sympy.Rational(expected.numerator, expected.denominator)


def test_exact_number_integers_and_floats():
    assert exact_number(3) == 3 and isinstance(exact_number(3), sympy.Integer)
    assert exact_number(0.1) == sympy.Rational(1, 10)
    assert exact_number(1.0) == 1
    assert exact_number(0.0) == 0
    assert exact_number(-2.5) == sympy.Rational(-5, 2)


@pytest.mark.parametrize(
    ("p", "q"), [(1, 2), (1, 1), (-1, 1), (2, 1), (1, 3), (-2, 3), (1, 6), (5, 12), (24, 1), (-24, 7)]
)
def test_exact_number_snaps_multiples_of_pi(p, q):
    expected = sympy.Rational(p, q) * sympy.pi
    nearest = float(sympy.N(expected, 50))
    assert exact_number(nearest) == expected
    assert exact_number(p * math.pi / q) == expected  # as Python computes it


def test_exact_number_pi_half_from_the_spec():
    assert exact_number(1.5707963267948966) == sympy.pi / 2


def test_exact_number_does_not_snap_neighbours_of_pi():
    near = math.nextafter(math.nextafter(math.pi, 4.0), 4.0)
    assert exact_number(near) == sympy.Rational(repr(near))
    assert exact_number(3.14) == sympy.Rational(314, 100)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, True, False, "1", None])
def test_exact_number_refuses(value):
    with pytest.raises(ExpressionError):
        exact_number(value)


def test_exact_number_says_not_finite():
    with pytest.raises(ExpressionError, match="not a finite number"):
        exact_number(math.nan)


REFUSALS = [
    ("x", "unknown name 'x' \\(known: l, q1\\)"),
    ("eval(1)", "function 'eval' is not allowed \\(allowed: sin cos tan sqrt exp\\)"),
    ("sin", "needs an argument"),
    ("sin(1, 2)", "commas"),
    ("9**9**9**9", "exponent towers are not accepted"),
    ("2**3**2", "exponent towers"),
    ("2**(1+3**2)", "exponent towers"),
    ("10**400", "number too large"),
    ("(9**300)**300", "number too large"),
    ("(10**99*l)**5", "number too large"),
    ("sqrt(10**99)**100", "number too large"),
    ("1" + "0" * 100, "number too large"),
    ("1e400", "number too large"),
    ("1e-400", "number too small"),
    ("1e99999999", "number too large"),
    ("l**1000", "exponent too large"),
    ("1" + "+1" * 1000, "too long"),
    ("(" * 10000 + "1" + ")" * 10000, "too long"),
    ("(" * 51 + "1" + ")" * 51, "nested too deeply"),
    ("-" * 1999 + "1", "nested too deeply"),
    ("sin(" * 60 + "1" + ")" * 60, "nested too deeply"),
    ("1/0", "not finite"),
    ("0**-1", "not finite"),
    ("tan(pi/2)", "not finite"),
    ("l/(l-l)", "not finite"),
    ("a.b", "attribute access"),
    ("l.evalf()", "attribute access"),
    ("().__class__", "attribute access"),
    ("__import__", "unknown name"),
    ("__import__(1)", "function '__import__' is not allowed"),
    ("lambda: 1", "not accepted"),
    ("lambda", "keyword"),
    ("[1]", "brackets"),
    ("{1}", "braces"),
    ("1, 2", "commas"),
    ("'a'", "strings"),
    ('"a"', "strings"),
    ("1; 2", "';'"),
    ("a = 1", "'='"),
    ("1 @ 2", "'@'"),
    ("1 % 2", "'%'"),
    ("2 3", "unexpected '3'"),
    ("(1", "expected '\\)'"),
    ("1)", "unexpected '\\)'"),
    ("1 +", "unexpected end"),
    ("*1", "unexpected '\\*'"),
    ("", "empty"),
    ("   ", "empty"),
]


@pytest.mark.parametrize(("text", "problem"), REFUSALS, ids=[t[:30] for t, _ in REFUSALS])
def test_refusals_are_clear_and_fast(text, problem):
    # Best of three, so that a busy machine does not make the test flaky.
    durations = []
    for _ in range(3):
        start = time.perf_counter()
        with pytest.raises(ExpressionError, match=problem):
            parse_expression(text, NAMES)
        durations.append(time.perf_counter() - start)
    assert min(durations) < 0.1


def test_refuses_non_strings():
    with pytest.raises(ExpressionError, match="expected an expression string"):
        parse_expression(3, {})


def test_no_code_runs(tmp_path):
    target = tmp_path / "pwned"
    attempts = [
        f"__import__('os').system('touch {target}')",
        f"open('{target}', 'w')",
        f"exec(\"open('{target}', 'w')\")",
        f"eval(\"__import__('os').system('touch {target}')\")",
        "().__class__.__bases__[0].__subclasses__()",
        "(1).__class__",
        "getattr(1, 'real')",
        "globals()",
        "__builtins__",
        "compile",
        "lambda: __import__('os')",
        "[c for c in ()]",
        "1 if 1 else 2",
        "import os",
        "sympify('1')",
        "Symbol('x')",
        "S.One",
    ]
    for text in attempts:
        with pytest.raises(ExpressionError):
            parse_expression(text, NAMES)
    assert not target.exists()


def test_valid_expressions_never_reach_eval(monkeypatch):
    def forbidden(*args, **kwargs):
        raise AssertionError("eval, exec or compile was called")

    for name in ("eval", "exec", "compile"):
        monkeypatch.setattr(builtins, name, forbidden)
    monkeypatch.setattr(sympy.parsing.sympy_parser, "parse_expr", forbidden)
    a4 = sympy.Symbol("a4", real=True)
    text = "a4*cos(q1) - sqrt(2)*exp(-l/2)**2 + tan(0.25)/sin(pi/3)"
    assert parse_expression(text, {**NAMES, "a4": a4}).free_symbols == {L, Q1, a4}


@pytest.mark.parametrize("name", ["q1", "l", "a_4", "_x", "I2"])
def test_check_name_accepts_identifiers(name):
    check_name(name)


@pytest.mark.parametrize(
    ("name", "problem"),
    [
        ("pi", "reserved"),
        ("sin", "function"),
        ("lambda", "keyword"),
        ("1q", "not a valid name"),
        ("q-1", "not a valid name"),
        ("", "not a valid name"),
        ("α", "not a valid name"),
    ],
)
def test_check_name_refuses(name, problem):
    with pytest.raises(ExpressionError, match=problem):
        check_name(name)
