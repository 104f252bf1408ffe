"""A normal form for the trigonometric rational functions the derivation produces.

The models of planar chains are rational functions whose numerator and
denominator are polynomials in the velocities and parameters with
coefficients that are trigonometric polynomials in the joint angles.  Such a
trigonometric polynomial has a unique Fourier expansion
sum_k (a_k cos(k.q) + b_k sin(k.q)) over integer vectors k, so writing
numerator and denominator in that form decides exactly whether an expression
is zero or depends on a coordinate, without calling ``simplify``.  The
expansion goes through z_i = exp(i q_i): cos and sin become Laurent monomials,
which ``expand`` multiplies out (the rings: `eectl.model.trigring`).
"""

from __future__ import annotations

import functools

import sympy
from sympy.polys.domains import EX, QQ_I

from eectl.model.factoring import factor, worth_factoring
from eectl.model.trigring import (
    FlintMinors,
    FlintRing,
    NotTrigonometricPolynomial,
    OutsideDomain,
    coefficient_domain,
    fourier_ring,
    new_ring,
)


def normal_form(expr: sympy.Expr) -> sympy.Expr:
    """The expression as N/D with N and D in Fourier normal form.

    Raises NotTrigonometricPolynomial when the expression is not a rational
    function of sines and cosines of integer combinations of symbols.
    Results are remembered, and a result is its own normal form: the forms
    that the derivation passes on (f~, G~, psi) are not expanded again.
    """
    if expr in _NORMAL_FORMS:
        return _NORMAL_FORMS[expr]
    out = _normal_form(expr)
    if len(_NORMAL_FORMS) > 20_000:
        _NORMAL_FORMS.clear()
    _NORMAL_FORMS[expr] = _NORMAL_FORMS[out] = out
    return out


_NORMAL_FORMS: dict = {}


def _normal_form(expr: sympy.Expr) -> sympy.Expr:
    if expr.is_number and not expr.has(sympy.zoo, sympy.nan, sympy.sin, sympy.cos, sympy.tan):
        return expr
    expr = _sin_cos(expr)
    if not expr.has(sympy.sin, sympy.cos):
        return sympy.cancel(expr)  # a rational function: cancel is its normal form
    num, den = sympy.fraction(sympy.together(expr))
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


def normalized(expr: sympy.Expr) -> sympy.Expr:
    """The normal form where it applies, else the expression unchanged."""
    try:
        return normal_form(sympy.sympify(expr))
    except NotTrigonometricPolynomial:
        return sympy.sympify(expr)


def fourier(expr: sympy.Expr) -> sympy.Expr:
    """Fourier normal form of a polynomial in sines and cosines.

    The expression is multiplied out in a sparse polynomial ring with
    generators z_i = exp(i q_i), w_i = 1/z_i and the other symbols.  Its
    coefficients lie in the Gaussian rationals, or in the algebraic number
    field the expression's constants generate (sqrt(3), exp(i pi/3) for a
    joint axis at 60 degrees); rational angle offsets (a measured axis of
    -0.735 rad) are integer powers of one more generator y = exp(i beta), beta
    the greatest common divisor of the offsets, which is transcendental
    (Lindemann), so that the form stays exact and canonical.  Only other
    constants (pi or E as coefficients, an offset of sqrt(2) rad) fall back to
    sympy's expression domain, which is slower.
    """
    expr = sympy.sympify(expr)
    constants = coefficient_domain(expr)
    if constants is not None:
        try:
            return fourier_ring(expr, *constants)
        except OutsideDomain:
            pass
    return fourier_ring(expr, EX, None)


class Minors:
    """The determinants of square column selections of one matrix G, in the Fourier ring, every
    sub-minor computed once.

    Cramer's rule for every partition of (4) needs only such determinants of
    G = [J^T | B | h] (h = c + e): det (5) takes the columns of J^T and B_b, and the numerator of
    an unknown replaces one of them by a column B_j (the coefficient of u_j) or by h.  All the
    partitions of a robot therefore share one set of minors.  Raises NotTrigonometricPolynomial
    when the entries are outside the ring.

    Parameters
    ----------
    matrix : sympy.Matrix, (n, k), k >= n
    expand_last : bool
        Expand a determinant that uses the last column along that column (for h, whose entries
        hold the velocities: the minors of the other columns stay free of them).
    """

    def __init__(self, matrix: sympy.Matrix, expand_last: bool = False):
        self.R, entries = _ring_of(*matrix)
        self.n, k = matrix.shape
        self.A = [entries[i * k : (i + 1) * k] for i in range(self.n)]
        self.last = k - 1 if expand_last else None
        self._minor = FlintMinors(self.R, self.A) if isinstance(self.R, FlintRing) else _minors(self.R, self.A)
        self._sympy, self._contents, self._along_last = {}, {}, {}

    def det(self, columns, sign: int = 1):
        """sign * det of the matrix of G's rows and ``columns`` in that order, a ring element."""
        cols = tuple(sorted(columns))
        sign *= permutation_sign(columns)
        rows = tuple(range(self.n))
        if cols[-1] != self.last:
            value = self._minor(rows, cols)
        elif cols in self._along_last:  # a numerator of f~ that several partitions share
            value = self._along_last[cols]
        elif isinstance(self._minor, FlintMinors):
            value = self._along_last[cols] = self._minor.along(rows, cols)
        else:  # along the last column: sum_r (-1)^(r + n - 1) G[r][last] minor(rows - r, cols - last)
            value = self.R.R.zero
            for r in rows:
                if self.A[r][self.last]:
                    term = self.A[r][self.last] * self._minor(rows[:r] + rows[r + 1 :], cols[:-1])
                    value = value + term if (r + self.n - 1) % 2 == 0 else value - term
            value = self._along_last[cols] = self.R.reduce(value)
        return value if sign > 0 else -value

    def sympy(self, columns, sign: int = 1) -> sympy.Expr:
        """`det` in Fourier normal form as a sympy expression (each converted once)."""
        key = (tuple(sorted(columns)), sign * permutation_sign(columns))
        if key not in self._sympy:
            value = self.det(*key)
            self._sympy[key] = expr = self.R.to_sympy(value)
            _remember(expr, self.R, value, self.R.R.one)
            if expr.has(sympy.sin, sympy.cos):  # its own normal form (a rational one is cancelled there)
                _NORMAL_FORMS[expr] = expr
        return self._sympy[key]

    def _content(self, den_key):
        """(rational content of det(den_key), its inverse in the ring), once per denominator: the
        entries of a partition share det (5)."""
        key = (tuple(den_key[0]), den_key[1])
        if key not in self._contents:
            content = self.sympy(*den_key).as_content_primitive()[0]
            self._contents[key] = content, self.R.number(1 / content)
        return self._contents[key]

    def quotient(self, num_key, den_key) -> Quotient:
        """det(num_key) / det(den_key), keys as (columns, sign), with the denominator's content
        divided out: zero and dependence are decided on the ring elements, and the sympy normal
        form (that of `fourier_quotient`) is built on first use.  A numerator of more than
        SMALL_TERMS terms goes to sympy once, from the ring (expanding its sympy form over the
        content took seconds per entry for a 5-joint chain)."""
        num, den = self.det(*num_key), self.det(*den_key)
        content, scale = self._content(den_key)

        def build():
            if len(num) <= SMALL_TERMS:
                return fourier_quotient(self.sympy(*num_key), self.sympy(*den_key))
            return _from_ring(self.R, num * scale, self.sympy(*den_key) / content)

        return Quotient(self.R, num * scale, den * scale, build)


def _from_ring(R, num, den_expr) -> sympy.Expr:
    """num / den_expr, num a ring element: its sympy form straight from the ring (a normal form)."""
    out = R.to_sympy(num)
    out = out / den_expr if den_expr != 1 else out
    _NORMAL_FORMS[out] = out
    return out


def ring_quotient(R, num, den) -> Quotient:
    """num / den, ring elements, as a `Quotient` with the content of den's Fourier form divided out
    and the sympy form `Minors.quotient` would give."""
    den_expr = R.to_sympy(den)
    content = den_expr.as_content_primitive()[0]
    scale = R.number(1 / content)

    def build():
        if len(num) > SMALL_TERMS:
            return _from_ring(R, num * scale, den_expr / content)
        out = fourier_quotient(R.to_sympy(num), den_expr)
        if not out.has(sympy.sin, sympy.cos):  # a rational function: cancel is its normal form
            out = _NORMAL_FORMS[out] = sympy.cancel(out)
        return out

    return Quotient(R, num * scale, den * scale, build)


class Fraction:
    """num / den^k over one fixed den of a FLINT Fourier ring (det (5), which the entries of f~ and
    G~ share), for sums, products and derivatives of those entries formed in the ring (psi of
    (27)): `quotient` writes the result over the lowest power of den."""

    __slots__ = ("R", "den", "num", "k")

    def __init__(self, R, den, num, k):
        self.R, self.den, self.num, self.k = R, den, num, k

    @staticmethod
    def over_one_denominator(quotients) -> list[Fraction] | None:
        """The quotients as Fractions over their shared denominator; None unless they are
        `Quotient`s of one FLINT ring with one denominator."""
        if not quotients or not all(isinstance(x, Quotient) for x in quotients):
            return None
        R, den = quotients[0].R, quotients[0].den
        if not isinstance(R, FlintRing) or any(x.R is not R or not _equal(x.den, den) for x in quotients):
            return None
        return [Fraction(R, den, x.num, 1) for x in quotients]

    def constant(self, c) -> Fraction:
        return Fraction(self.R, self.den, self.R.R.one * c, 0)

    def _over(self, k):
        return self.num * self.den ** (k - self.k) if k > self.k else self.num

    def __add__(self, other):
        k = max(self.k, other.k)
        return Fraction(self.R, self.den, self._over(k) + other._over(k), k)

    def __neg__(self):
        return Fraction(self.R, self.den, -self.num, self.k)

    def __sub__(self, other):
        return self + (-other)

    def __mul__(self, other):
        return Fraction(self.R, self.den, self.num * other.num, self.k + other.k)

    def diff(self, symbol) -> Fraction:
        """d/d symbol of num / den^k = (num' den - k num den') / den^(k + 1)."""
        num_d, den_d = self.R.diff(self.num, symbol), self.R.diff(self.den, symbol)
        if not den_d or not self.k:
            return Fraction(self.R, self.den, num_d, self.k)
        return Fraction(self.R, self.den, num_d * self.den - self.num * den_d * self.k, self.k + 1)

    def quotient(self) -> Quotient:
        """The value as a `Quotient` over the lowest power of den (exact division in the ring)."""
        num, k = self.num, self.k if self.num else 0
        while k:
            reduced = self.R.divide(num, self.den)
            if reduced is None:
                break
            num, k = reduced, k - 1
        if not k or len(num) <= SMALL_TERMS:
            return ring_quotient(self.R, num, self.den**k if k else self.R.R.one)
        return _power_quotient(self.R, num, self.den, k)


def _power_quotient(R, num, base, k) -> Quotient:
    """num / base^k for a large num (more than SMALL_TERMS terms), with base^k kept as a power in
    its sympy form and its text: psi of a 3-joint chain is over det (5)^3, whose expanded Fourier
    form (147 terms from 13) took longer to build than the rest of psi."""
    base_expr = R.to_sympy(base)
    content = base_expr.as_content_primitive()[0]
    scale, unit = R.number(1 / content**k), R.number(1 / content)
    den = (base_expr / content) ** k
    return Quotient(R, num * scale, base**k * scale, lambda: _from_ring(R, num * scale, den), power=(base * unit, k))


def _equal(a, b) -> bool:
    return a.shift == b.shift and a.p == b.p


class Quotient:
    """num / den, elements of one Fourier ring: the decisions of `is_zero` and `depends_on` are
    made on them, the sympy form (``expr``) is built only when something asks for it, and a
    large one is written as text straight from the ring (`text`)."""

    def __init__(self, R, num, den, build, power=None):
        self.R, self.num, self.den, self._build = R, num, den, build
        self.power = power  # (base, k) with den = base^k, written so in `text`

    @functools.cached_property
    def expr(self) -> sympy.Expr:
        out = self._build()
        _remember(out, self.R, self.num, self.den)
        return out

    @property
    def large(self) -> bool:
        """More than SMALL_TERMS terms in its numerator: too large to read or to typeset."""
        return len(self.num) > SMALL_TERMS

    @property
    def terms(self) -> int:
        """Terms as written: numerator and denominator (its base, when it is a power)."""
        return len(self.num) + len(self.den if self.power is None else self.power[0])

    @functools.cached_property
    def free_symbols(self) -> set:
        return self.R.symbols_in(self.num) | self.R.symbols_in(self.den)

    def at_zero(self, symbols) -> Quotient:
        """The quotient with ``symbols`` (polynomial variables, e.g. the velocities) set to 0."""
        num, den = self.R.at_zero(self.num, symbols), self.R.at_zero(self.den, symbols)
        if isinstance(self.R, FlintRing):  # its sympy form from the ring, as Minors.quotient's
            return ring_quotient(self.R, num, den)
        return Quotient(self.R, num, den, lambda: normal_form(self.expr.xreplace({s: 0 for s in symbols})))

    def text(self) -> tuple[str, str]:
        """(rational content c, rest) with num / den = c * rest, as text sympy reads back."""
        content, num = self.R.content(self.num)
        rest = f"({self.R.to_text(num)})"
        if self.power is not None:
            base, k = self.power
            rest += f"/({self.R.to_text(base)})" + (f"**{k}" if k > 1 else "")
        elif self.den != self.R.R.one:
            rest += f"/({self.R.to_text(self.den)})"
        return str(content), rest


#: Numerators up to this many ring terms take the path of `fourier_quotient` and are printed and
#: typeset from sympy (the robots of robots/ and tests/ have at most 22: their forms stay as they
#: were); larger ones are written from the ring, which is what a reader of them can use.
SMALL_TERMS = 40


def permutation_sign(sequence) -> int:
    """+1 or -1: the sign of the permutation that sorts ``sequence`` (distinct items)."""
    sign, items = 1, list(sequence)
    for i in range(len(items)):
        for j in range(i + 1, len(items)):
            if items[i] > items[j]:
                sign = -sign
    return sign


def _minors(R, A):
    """minor(rows, columns): det of the ring matrix A restricted to sorted ``rows`` and
    ``columns``, by expansion along its first row, each minor computed once."""
    memo = {}

    def minor(rows, columns):
        if not rows:
            return R.R.one
        key = (rows, columns)
        if key in memo:
            return memo[key]
        total = R.R.zero
        for position, j in enumerate(columns):
            if A[rows[0]][j]:
                term = A[rows[0]][j] * minor(rows[1:], columns[:position] + columns[position + 1 :])
                total = total - term if position % 2 else total + term
        memo[key] = out = R.reduce(total)
        return out

    return minor


def determinant_is_zero(matrix: sympy.Matrix) -> bool:
    """Whether det(matrix) is identically zero (exact): in the Fourier ring where the entries
    allow it, else by the normal form of sympy's Berkowitz determinant."""
    try:
        R, entries = _ring_of(*matrix)
    except NotTrigonometricPolynomial:
        return is_zero(matrix.det(method="berkowitz"))
    n = matrix.rows
    A = [entries[i * n : (i + 1) * n] for i in range(n)]
    return not _minors(R, A)(tuple(range(n)), tuple(range(n)))


def fourier_quotient(num: sympy.Expr, den: sympy.Expr) -> sympy.Expr:
    """The normal form of num/den for num and den already in Fourier form (as `Minors.sympy`
    gives them): what `normal_form` would return, without expanding them again."""
    if num == 0:
        return sympy.Integer(0)
    known_num, known_den = _IN_RING.get(num), _IN_RING.get(den)
    content, den = den.as_content_primitive()
    if content != 1:
        num = sympy.expand(num / content)
    out = num / den if den != 1 else num
    _NORMAL_FORMS[out] = out
    if known_num and known_den and known_num[0] is known_den[0]:
        _remember(out, known_num[0], known_num[1], known_den[1])
    return out


def _remember(expr, R, num, den):
    """Keep expr = num/den as ring elements, for `is_zero` and `depends_on` to decide on without
    converting expr back (f~ and G~ of a 5-joint chain: seconds each)."""
    if len(_IN_RING) > 4096:
        _IN_RING.clear()
    _IN_RING[expr] = (R, num, den)


#: sympy expression -> (its ring, numerator, denominator), for the quotients `Minors` built.
_IN_RING: dict = {}


def flint_form(expr):
    """(ring, numerator, denominator) of an expression that a FLINT ring built (`Minors`, the
    quotients of f~, G~ and psi), else None: its terms can then be read without sympy."""
    known = _IN_RING.get(expr)
    return known if known is not None and isinstance(known[0], FlintRing) else None


def simple_factors(R, num) -> tuple[list[tuple[sympy.Expr, int]], int]:
    """The factors cos q_i and sin q_i (each angle) and s (each polynomial variable: prismatic
    coordinates, velocities) of the ring element ``num`` of a FLINT ring, found by exact division
    (`FlintRing.divide`), with their multiplicities; and the number of terms of what is left.
    Other factors are not looked for: what is left may factor further."""
    angles = [q for q in R.angles if q is not R.phase]
    candidates = [f(q) for q in angles for f in (sympy.cos, sympy.sin)] + list(R.poly_symbols)
    found = []
    for candidate in candidates:
        divisor, k = R.convert(candidate), 0
        while num and len(num) > 1 and (reduced := R.divide(num, divisor)) is not None:
            num, k = reduced, k + 1
        if k:
            found.append((candidate, k))
    return found, len(num)


def is_zero(expr: sympy.Expr) -> bool:
    """Whether an expression is identically zero (exact).

    Uses the Fourier normal form when it applies and ``sympy.simplify`` otherwise.
    """
    if isinstance(expr, Quotient):
        return not expr.num
    expr = sympy.sympify(expr)
    if expr == 0:
        return True
    if expr.is_number and not expr.has(sympy.sin, sympy.cos, sympy.tan):
        return False  # sympy evaluates numbers built of rationals and radicals: nonzero
    if expr in _IN_RING:
        return not _IN_RING[expr][1]
    if _NORMAL_FORMS.get(expr) is expr:
        return False  # a normal form other than 0 (the normal form is canonical: zero is 0)
    try:
        num, _ = _fraction(expr)
        R, (p,) = _ring_of(num)
        return not R.reduce(p)  # the numerator's Fourier form is zero: no sympy form is built
    except NotTrigonometricPolynomial:
        pass
    try:
        return normal_form(expr) == 0
    except NotTrigonometricPolynomial:
        return sympy.simplify(expr) == 0


def depends_on(expr: sympy.Expr, symbols) -> bool:
    """Whether ``expr`` (an expression or a matrix) really depends on any of ``symbols`` (exact).

    N/D depends on s iff N' D - N D' is not zero (' = d/ds), decided in the Fourier ring, where
    d/dq z = i z; outside the ring, by the normal form of the derivative.
    """
    if isinstance(expr, (sympy.MatrixBase, list, tuple)):
        return any(depends_on(x, symbols) for x in expr)
    x = expr if isinstance(expr, Quotient) else sympy.sympify(expr)
    present = [s for s in symbols if s in x.free_symbols]
    if not present:
        return False
    try:
        if isinstance(x, Quotient):
            R, N, D = x.R, x.num, x.den
        elif x in _IN_RING:
            R, N, D = _IN_RING[x]
        else:
            R, (N, D) = _ring_of(*_fraction(x))
        return any(R.reduce(R.diff(N, s) * D - N * R.diff(D, s)) for s in present)
    except NotTrigonometricPolynomial:
        return any(not is_zero(x.diff(s)) for s in present)


def _fraction(expr):
    """(numerator, denominator) of expr over one denominator, tan etc. as sin and cos; a sum of
    products with no negative power is its own numerator (``together`` of the model's entries
    was seconds per 5-joint chain)."""
    expr = _sin_cos(expr)
    if not any(p.exp.is_negative for p in expr.atoms(sympy.Pow)):
        return expr, sympy.Integer(1)
    return sympy.fraction(sympy.together(expr))


def _ring_of(*exprs):
    """One Fourier ring for ``exprs`` and their elements in it (NotTrigonometricPolynomial outside
    the exact domains, where the callers fall back to the normal form)."""
    whole = sympy.Tuple(*exprs)
    constants = coefficient_domain(whole)
    if constants is None:
        raise NotTrigonometricPolynomial("constants outside the exact domains")
    try:
        R = new_ring(whole, *constants)
        if R.R is None:
            raise NotTrigonometricPolynomial("no symbols")
        return R, [R.convert(e) for e in exprs]
    except OutsideDomain:
        raise NotTrigonometricPolynomial("constants outside the exact domains") from None


_FOURIER_FUNCTIONS = (sympy.sin, sympy.cos, sympy.tan, sympy.cot, sympy.sec, sympy.csc)


def decision_method(*exprs) -> str:
    """How `is_zero` and `depends_on` decide for these expressions, in words (for analysis.json)."""
    whole = _sin_cos(sympy.Tuple(*exprs))
    others = {type(f).__name__ for f in whole.atoms(sympy.Function) if not isinstance(f, _FOURIER_FUNCTIONS)}
    roots = any(p.exp.is_Rational and not p.exp.is_Integer and p.base.free_symbols for p in whole.atoms(sympy.Pow))
    if others or roots:
        what = ", ".join(sorted(others)) or "non-integer powers of symbols"
        return f"heuristic: sympy.simplify where the Fourier normal form does not apply ({what})"
    constants = coefficient_domain(whole)
    if constants is None:
        return (
            "exact up to sympy's expression domain: Fourier normal form with coefficients in EX "
            "(constants such as pi or E as coefficients), whose zero test is heuristic"
        )
    domain, beta = constants
    where = "the Gaussian rationals QQ(i)" if domain == QQ_I else f"the algebraic number field {domain}"
    offsets = f"; angle offsets are powers of exp(i*{beta}), transcendental (Lindemann)" if beta else ""
    return f"exact: Fourier normal form with coefficients in {where}{offsets}"


def tidy(expr, base: sympy.Expr | None = None) -> sympy.Expr:
    """A readable form for output.

    The normal form with its rational content in front and sin/cos written as
    tan where they form one.  With ``base`` (e.g. the determinant of (5)), a
    quotient whose denominator is a power of it is written over that power
    instead of over its expanded Fourier form.  A `Quotient`'s expression is
    a normal form already.
    """
    expr = expr.expr if isinstance(expr, Quotient) else normalized(expr)
    small = worth_factoring(expr)
    if not expr.has(sympy.sin, sympy.cos):
        return factor(expr) if small else expr
    num, den = sympy.fraction(expr)
    if not den.free_symbols:
        return _pull_content(expr)
    if not num.is_Add and not den.is_Add:
        return _tangents(expr)
    if base is not None and base.free_symbols and small:
        for k in (1, 2, 3):
            c = _multiple(den, base**k)
            if c is not None:
                return _pull_content(factor(num / c)) / base**k
    return _pull_content(num) / den


def _tangents(expr):
    """sin(x)**p * cos(x)**-p -> tan(x)**p in a product."""
    powers = expr.as_powers_dict()
    out = sympy.Integer(1)
    for b, e in powers.items():
        if isinstance(b, sympy.sin) and powers.get(sympy.cos(b.args[0]), 0) == -e:
            out *= sympy.tan(b.args[0]) ** e
        elif isinstance(b, sympy.cos) and powers.get(sympy.sin(b.args[0]), 0) == -e:
            continue
        else:
            out *= b**e
    return out


def _multiple(expr, ref):
    """c free of ref's variables with expr = c * ref (trigonometric polynomials), or None."""
    ref = _fourier_cached(ref)
    terms = [t for t in sympy.Add.make_args(ref) if t.has(sympy.sin, sympy.cos)]
    if not terms:
        return None
    trig = sympy.Mul(*[f for f in sympy.Mul.make_args(terms[0]) if f.has(sympy.sin, sympy.cos)])
    a, b = ref.coeff(trig), expr.coeff(trig)
    c = sympy.cancel(b / a)
    if b == 0 or c.free_symbols & ref.free_symbols:
        return None
    return c if fourier(expr - c * ref) == 0 else None


@functools.lru_cache(maxsize=256)
def _fourier_cached(expr):
    return fourier(expr)


def _pull_content(expr):
    """c * (primitive sum): the rational content in front, the arguments untouched."""
    content, primitive = expr.as_content_primitive()
    return content * primitive
