"""The Fourier normal form decides zeros and dependencies exactly."""

import pytest
import sympy

from eectl.model.trigform import decision_method, depends_on, fourier, is_zero, normal_form
from eectl.model.trigring import NotTrigonometricPolynomial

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

    from eectl.model.trigform import Minors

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


def _random_fourier(rng, q, offsets):
    """A random trigonometric polynomial with rational offsets and polynomial coefficients."""
    terms = []
    for _ in range(6):
        k = [int(v) for v in rng.integers(-2, 3, len(q))]
        angle = sum(ki * qi for ki, qi in zip(k, q)) + offsets[int(rng.integers(len(offsets)))]
        trig = sympy.cos(angle) if rng.random() < 0.5 else sympy.sin(angle)
        coefficient = sympy.Rational(int(rng.integers(-9, 10)), int(rng.integers(1, 7)))
        terms.append(coefficient * a ** int(rng.integers(0, 3)) * y ** int(rng.integers(0, 2)) * trig)
    return sympy.Add(*terms)


@pytest.mark.parametrize("seed", range(6))
def test_the_flint_ring_gives_the_form_of_sympys_ring(seed):
    """FlintRing (QQ(i) in FLINT) and _FourierRing (sympy's ring over QQ(i)) are two
    implementations of one canonical form: products, their Fourier forms (coefficients that are
    polynomials in two symbols a, y, factored when small) and the text agree."""
    import numpy as np

    from eectl.model.trigring import QQ_I, FlintRing, _FourierRing

    rng = np.random.default_rng(seed)
    q = sympy.symbols("q1 q2 q3", real=True)
    offsets = [sympy.Integer(0), sympy.Rational(-735, 1000), sympy.Rational(117, 500)]
    e1, e2 = _random_fourier(rng, q, offsets), _random_fourier(rng, q, offsets)
    product = e1 * e2 - e2 * e1 + e1 * e2  # the commutator cancels in the ring
    beta = sympy.Rational(1, 1000)
    flint_ring, sympy_ring = FlintRing(product, QQ_I, beta), _FourierRing(product, QQ_I, beta)
    p, s = flint_ring.convert(product), sympy_ring.reduce(sympy_ring.convert(product))
    form = flint_ring.to_sympy(p)
    assert form == sympy_ring.to_sympy(s)
    assert len(p) == len(s)
    text = sympy.sympify(flint_ring.to_text(p), locals={str(v): v for v in (*q, a, y)})
    assert sympy.expand(text - form) == 0
    assert is_zero(form - product)
    for symbol in q:  # d/dq in the ring, z -> i z, against sympy's derivative
        assert flint_ring.to_sympy(flint_ring.diff(p, symbol)) == fourier(sympy.diff(form, symbol))
    assert not flint_ring.convert(e1 * e2 - e2 * e1)  # zero is 0


def test_large_quotients_are_decided_in_the_ring_and_written_from_it():
    """A partition of a measured 4-joint chain: the f~ entries beyond SMALL_TERMS are written as
    text from the ring, and that text, its sympy form and the solve of (4) agree."""
    from pathlib import Path

    import numpy as np

    from eectl.analysis.accessibility import reduced_qbdd
    from eectl.analysis.linearization import linearize
    from eectl.model.dynamics import derive
    from eectl.model.robot import load_robot
    from eectl.model.trigform import Quotient

    robot = load_robot(Path(__file__).parents[1] / "benchmarks" / "chains" / "chain4_horizontal.toml")
    dyn = derive(robot)
    lin = linearize(dyn, (0, 1))
    large = [x for x in lin.f_entries if isinstance(x, Quotient) and x.large]
    assert large, "the chain should have an f~ entry of more than SMALL_TERMS terms"
    names = {str(s): s for s in (*dyn.q, *dyn.dq)}
    rng = np.random.default_rng(7)
    q, dq = rng.uniform(-1, 1, (dyn.n, 1)), rng.uniform(-1, 1, (dyn.n, 1))
    solved = reduced_qbdd(lin, q, dq, np.zeros((dyn.m, 1)))[:, 0]
    point = {**dict(zip(dyn.q, q[:, 0])), **dict(zip(dyn.dq, dq[:, 0]))}
    for x in large:
        content, rest = x.text()
        value = float((sympy.sympify(content) * sympy.sympify(rest, locals=names)).xreplace(point))
        # the same exact rational function evaluated in floats twice: rounding of a few thousand terms
        assert value == pytest.approx(float(x.expr.xreplace(point)), rel=1e-9)
        # against the numeric solve of (4): a float linear solve of the 4 x 4 system, so a looser bound
        assert value == pytest.approx(solved[lin.f_entries.index(x)], rel=1e-8)
        assert not is_zero(x) and depends_on(x, dyn.dq)
        assert is_zero(x.at_zero(dyn.dq)) == is_zero(x.expr.xreplace({d: 0 for d in dyn.dq}))


def test_a_large_psi_is_written_over_a_power_of_det_5():
    """psi of (27) for q_b = q1 of the measured vertical 3-joint chain is over det (5)^3: a large
    entry keeps that power unexpanded (det has 13 terms, its cube 147) in its sympy form and its
    text, and both have the value of the quotient in the ring."""
    from pathlib import Path

    import numpy as np

    from eectl.analysis.controllability import psi_quotients
    from eectl.analysis.forms import classify
    from eectl.analysis.linearization import linearize
    from eectl.model.dynamics import derive
    from eectl.model.robot import load_robot

    robot = load_robot(Path(__file__).parents[1] / "benchmarks" / "chains" / "chain3_vertical.toml")
    dyn = derive(robot)
    lin = linearize(dyn, (0,))
    entries = psi_quotients(lin, classify(lin).form)
    large = [column[0] for column in entries.values() if column[0].large]
    assert len(large) == 3
    names = {str(s): s for s in dyn.q}
    rng = np.random.default_rng(3)
    for x in large:
        expanded = x.R.to_sympy(x.num) / x.R.to_sympy(x.den)  # the ring's quotient, den^3 multiplied out
        base, k = x.power
        assert k == 3 and not x.den - base**3 and (len(base), len(x.den)) == (13, 147)
        assert x.expr.as_numer_denom()[1].is_Pow  # not expanded
        content, rest = x.text()
        assert rest.endswith(")**3")
        text = sympy.sympify(content) * sympy.sympify(rest, locals=names)
        for _ in range(3):
            point = dict(zip(dyn.q, rng.uniform(-1, 1, dyn.n)))
            exact = float(expanded.xreplace(point))
            assert float(text.xreplace(point)) == pytest.approx(exact, rel=1e-9)
            assert float(x.expr.xreplace(point)) == pytest.approx(exact, rel=1e-9)


def test_simple_factors_are_found_by_exact_division():
    """cos q, sin q and single variables dividing a numerator, with their multiplicities; the
    cofactor's size is what is left (a measured offset keeps the ring's phase generator)."""
    from eectl.model.trigform import _ring_of, simple_factors

    q1, q3, x, dq = sympy.symbols("q1 q3 x dq", real=True)
    rest = (2 + sympy.cos(q1)) * (x * sympy.sin(q3) + 1) * (sympy.sin(q1 + sympy.Rational(3, 10)) - sympy.cos(q1) / 3)
    R, (p, cofactor) = _ring_of(sympy.expand(sympy.cos(q3) ** 2 * dq * sympy.sin(q1) * rest), sympy.expand(rest))
    assert simple_factors(R, p) == ([(sympy.sin(q1), 1), (sympy.cos(q3), 2), (dq, 1)], len(cofactor))
    assert simple_factors(R, cofactor) == ([], len(cofactor))


def test_exact_division_in_the_flint_ring():
    """FlintRing.divide: p / d when d divides p over QQ(i) (with the sine parts, which carry the
    generator j), None otherwise; offsets as powers of the phase generator."""
    from eectl.model.trigring import QQ_I, FlintRing

    x, y = sympy.symbols("x y", real=True)
    d_expr = sympy.sin(x) + 2 * sympy.cos(y + sympy.Rational(3, 10)) + a
    q_expr = sympy.cos(x - y) * a**2 - sympy.sin(2 * y + sympy.Rational(1, 10)) / 3
    R = FlintRing(sympy.Tuple(d_expr, q_expr), QQ_I, sympy.Rational(1, 10))
    d, q = R.convert(d_expr), R.convert(q_expr)
    quotient = R.divide(q * d, d)
    assert quotient is not None and R.to_sympy(quotient) == R.to_sympy(q)
    assert R.divide(q * d + R.convert(sympy.sin(x)), d) is None
    assert R.divide(d, q) is None


def test_trig_of_a_plain_angle_is_sympys_own_expression():
    """_trig builds cos and sin of k.q + r (r rational, no sign to extract) unevaluated: the same
    expression (srepr and hash) as sympy's evaluation, on random angles; those with pi or an
    extractable sign go through the evaluation (cos(pi/2 + q) = -sin(q), sin(-q) = -sin(q))."""
    import random

    from eectl.model.trigring import _trig

    q = sympy.symbols("q1 q2 q3", real=True)
    rng = random.Random(1)
    for _ in range(500):
        k = [rng.randint(-3, 3) for _ in q]
        r = sympy.Rational(rng.randint(-3000, 3000), rng.choice([1, 7, 125, 1000])) * rng.randint(0, 1)
        angle = sum(ki * qi for ki, qi in zip(k, q)) + r
        for f in (sympy.cos, sympy.sin):
            assert sympy.srepr(_trig(f, angle)) == sympy.srepr(f(angle)), angle
    assert _trig(sympy.cos, sympy.pi / 2 + q[0]) == -sympy.sin(q[0])
    assert _trig(sympy.sin, -q[0] + sympy.Rational(1, 3)) == -sympy.sin(q[0] - sympy.Rational(1, 3))


@pytest.mark.parametrize("seed", range(4))
def test_flint_minors_are_the_canonical_elements_of_laurent_arithmetic(seed):
    """`FlintMinors` (one shift, parts free of j and with j) gives every minor, and the expansion
    along the last column, as the same canonical `_Laurent` (shift and polynomial) as expanding
    in `_Laurent` arithmetic does (`trigform._minors`): random 4 x 5 matrices of trigonometric
    polynomials with offsets, polynomial coefficients and zero entries."""
    import itertools

    import numpy as np

    from eectl.model.trigform import _minors, _ring_of
    from eectl.model.trigring import FlintMinors, FlintRing

    rng = np.random.default_rng(seed)
    z = sympy.Symbol("z", real=True)
    zero = sympy.Integer(0)
    entries = [
        _random_fourier(rng, [x, y, z], [zero, sympy.Rational(1, 5)]) if rng.random() < 0.8 else zero for _ in range(20)
    ]
    R, elements = _ring_of(*entries)
    assert isinstance(R, FlintRing)
    A = [elements[i * 5 : (i + 1) * 5] for i in range(4)]
    fast, plain = FlintMinors(R, A), _minors(R, A)
    same = lambda u, v: u.shift == v.shift and u.p == v.p  # noqa: E731
    for k in (1, 2, 3, 4):
        for rows in itertools.combinations(range(4), k):
            for columns in itertools.combinations(range(5), k):
                assert same(fast(rows, columns), plain(rows, columns)), (rows, columns)
    for columns in itertools.combinations(range(5), 4):
        expected = R.R.zero
        for position in range(4):
            rows = tuple(r for r in range(4) if r != position)
            term = A[position][columns[-1]] * plain(rows, columns[:-1])
            expected = expected + term if (position + 3) % 2 == 0 else expected - term
        assert same(fast.along(tuple(range(4)), columns), expected), columns
