"""A normal form for the trigonometric rational functions the derivation produces.

The models of planar chains are rational functions whose numerator and
denominator are polynomials in the velocities and parameters with
coefficients that are trigonometric polynomials in the joint angles.  Such a
trigonometric polynomial has a unique Fourier expansion
sum_k (a_k cos(k.q) + b_k sin(k.q)) over integer vectors k, so writing
numerator and denominator in that form decides exactly whether an expression
is zero or depends on a coordinate, without calling ``simplify``.  The
expansion goes through z_i = exp(i q_i): cos and sin become Laurent monomials,
which ``expand`` multiplies out.
"""

from __future__ import annotations

import functools

import sympy


class NotTrigonometricPolynomial(Exception):
    """The expression is outside the class this normal form handles."""


@functools.lru_cache(maxsize=4096)
def normal_form(expr: sympy.Expr) -> sympy.Expr:
    """The expression as N/D with N and D in Fourier normal form.

    Raises NotTrigonometricPolynomial when the expression is not a rational
    function of sines and cosines of integer combinations of symbols.
    """
    if expr.is_number and not expr.has(sympy.zoo, sympy.nan):
        return expr
    num, den = sympy.fraction(sympy.together(_sin_cos(expr)))
    num, den = fourier(num), fourier(den)
    if num == 0:
        return sympy.Integer(0)
    content, den = den.as_content_primitive()
    if content != 1:
        num = sympy.expand(num / content)
    return num / den if den != 1 else num


def _sin_cos(expr):
    """tan, cot, sec and csc written with sin and cos."""
    rules = {
        sympy.tan: lambda a: sympy.sin(a) / sympy.cos(a),
        sympy.cot: lambda a: sympy.cos(a) / sympy.sin(a),
        sympy.sec: lambda a: 1 / sympy.cos(a),
        sympy.csc: lambda a: 1 / sympy.sin(a),
    }
    atoms = expr.atoms(*rules)
    return expr.xreplace({t: rules[type(t)](t.args[0]) for t in atoms}) if atoms else expr


def fourier(expr: sympy.Expr) -> sympy.Expr:
    """Fourier normal form of a polynomial in sines and cosines."""
    expr = sympy.expand(sympy.sympify(expr))
    trig = sorted(expr.atoms(sympy.sin, sympy.cos), key=sympy.default_sort_key)
    if not trig:
        return expr
    angles = sorted(set().union(*(t.args[0].free_symbols for t in trig)), key=str)
    z = [sympy.Dummy(f"z_{a}") for a in angles]
    subs = {}
    for t in trig:
        Z = _monomial(t.args[0], angles, z)
        subs[t] = (Z + 1 / Z) / 2 if isinstance(t, sympy.cos) else (Z - 1 / Z) / (2 * sympy.I)
    laurent = sympy.expand(expr.xreplace(subs))
    terms: dict[tuple, sympy.Expr] = {}
    for term in sympy.Add.make_args(laurent):
        coeff, k = _split(term, z)
        terms[k] = terms.get(k, 0) + coeff
    out = []
    seen = set()
    for k in sorted(terms, key=lambda k: tuple(abs(x) for x in k) + k):
        if k in seen:
            continue
        minus = tuple(-x for x in k)
        seen.update({k, minus})
        a, b = terms[k], terms.get(minus, 0)
        if all(x == 0 for x in k):
            out.append(sympy.expand(a))
            continue
        if next(x for x in k if x != 0) < 0:
            k, a, b = minus, b, a
        angle = sympy.Add(*(ki * ai for ki, ai in zip(k, angles)))
        out.append(sympy.expand(a + b) * sympy.cos(angle))
        out.append(sympy.expand(sympy.I * (a - b)) * sympy.sin(angle))
    result = sympy.Add(*out)
    if result.has(sympy.I):
        raise NotTrigonometricPolynomial("complex coefficients left over")
    return result


def _monomial(arg, angles, z):
    """exp(i * arg) as a Laurent monomial in z, for arg an integer combination."""
    coeffs = sympy.Poly(arg, *angles).as_dict() if arg.free_symbols else {}
    out, const = sympy.Integer(1), sympy.Integer(0)
    for powers, c in coeffs.items():
        if sum(powers) == 0:
            const = c
            continue
        if sum(powers) != 1 or not c.is_integer:
            raise NotTrigonometricPolynomial(f"angle {arg} is not an integer combination")
        out *= z[powers.index(1)] ** c
    if const != 0:
        out *= sympy.exp(sympy.I * const)
    return out


def _split(term, z):
    """A Laurent term as (coefficient, exponent tuple)."""
    index = {zi: i for i, zi in enumerate(z)}
    k = [0] * len(z)
    rest = []
    for factor in sympy.Mul.make_args(term):
        base, e = factor.as_base_exp()
        if base in index and e.is_Integer:
            k[index[base]] += int(e)
        elif factor.has(*z):
            raise NotTrigonometricPolynomial("not a Laurent polynomial")
        else:
            rest.append(factor)
    return sympy.Mul(*rest), tuple(k)


def is_zero(expr: sympy.Expr) -> bool:
    """Whether an expression is identically zero (exact).

    Uses the Fourier normal form when it applies and ``sympy.simplify`` otherwise.
    """
    expr = sympy.sympify(expr)
    if expr == 0:
        return True
    if expr.is_number:
        return False
    try:
        return normal_form(expr) == 0
    except NotTrigonometricPolynomial:
        return sympy.simplify(expr) == 0


def depends_on(expr: sympy.Expr, symbols) -> bool:
    """Whether ``expr`` (an expression or a matrix) really depends on any of ``symbols`` (exact)."""
    entries = expr if isinstance(expr, sympy.MatrixBase) else [sympy.sympify(expr)]
    return any(
        s in x.free_symbols and not is_zero(x.diff(s)) for x in entries for s in symbols
    )


def tidy(expr: sympy.Expr, budget: int = 12, base: sympy.Expr | None = None) -> sympy.Expr:
    """A readable form for output.

    The normal form with common factors pulled out; ``simplify`` (which turns
    sin/cos into tan) only for small quotients.  With ``base`` (e.g. the
    determinant of (5)), a quotient whose denominator is a power of it is
    written over that power instead of over its expanded Fourier form.
    """
    expr = sympy.sympify(expr)
    try:
        expr = normal_form(expr)
    except NotTrigonometricPolynomial:
        return expr
    num, den = sympy.fraction(expr)
    if not den.free_symbols:
        return _pull_content(expr)
    if sympy.count_ops(expr) <= budget:
        simpler = sympy.simplify(expr)
        if sympy.count_ops(simpler) <= sympy.count_ops(expr):
            return simpler
    if base is not None and base.free_symbols:
        for k in (1, 2, 3):
            c = _multiple(den, base**k)
            if c is not None:
                return _pull_content(sympy.expand(num / c)) / base**k
    return _pull_content(num) / den


def _pull_content(expr):
    """c * (primitive sum): the rational content in front, the arguments untouched."""
    content, primitive = expr.as_content_primitive()
    return content * primitive


def _multiple(expr, ref):
    """The constant c with expr = c * ref (both trigonometric polynomials), or None."""
    ref = _fourier_cached(ref)
    terms = [t for t in sympy.Add.make_args(ref) if t.has(sympy.sin, sympy.cos)]
    if not terms:
        return None
    trig = sympy.Mul(*[f for f in sympy.Mul.make_args(terms[0]) if f.has(sympy.sin, sympy.cos)])
    a, b = ref.coeff(trig), expr.coeff(trig)
    if b == 0 or not (b / a).is_number:
        return None
    c = b / a
    return c if fourier(expr - c * ref) == 0 else None


@functools.lru_cache(maxsize=256)
def _fourier_cached(expr):
    return fourier(expr)
