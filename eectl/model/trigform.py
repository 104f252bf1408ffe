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
import math
import types

import flint
import sympy
from flint.utils.flint_exceptions import DomainError
from sympy.polys.domains import EX, QQ, QQ_I
from sympy.polys.polyerrors import CoercionFailed
from sympy.polys.rings import ring

from eectl.model.factoring import factor


class NotTrigonometricPolynomial(Exception):
    """The expression is outside the class this normal form handles."""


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
    constants = _constants(expr)
    if constants is not None:
        try:
            return _fourier_ring(expr, *constants)
        except _OutsideDomain:
            pass
    return _fourier_ring(expr, EX, None)


class _OutsideDomain(Exception):
    """A constant that the chosen coefficient domain cannot hold."""


def _constants(expr):
    """(coefficient domain, phase base beta or None) for ``expr``, or None for the expression domain.

    Every angle of a sine or cosine is k.q + a pi + r with a and r rational: exp(i a pi) is
    algebraic, exp(i r) = y^(r / beta).  Bare numbers must be rational or algebraic radicals.
    """
    offsets, algebraic = [], set()
    for t in expr.atoms(sympy.sin, sympy.cos):
        constant = t.args[0].as_independent(*t.args[0].free_symbols, as_Add=True)[0]
        rest, pi_part = constant.as_independent(sympy.pi, as_Add=True)
        a = pi_part / sympy.pi
        if not (a.is_Rational and rest.is_Rational):
            return None
        if rest:
            offsets.append(rest)
        if (2 * a).q != 1:  # exp(i a pi) is not one of 1, i, -1, -i
            algebraic.add(sympy.exp(sympy.I * sympy.pi * (a % 2)))
    outside_trig = expr.xreplace({t: sympy.Integer(1) for t in expr.atoms(sympy.sin, sympy.cos)})
    if outside_trig.atoms(sympy.NumberSymbol) or any(f.is_number for f in outside_trig.atoms(sympy.Function)):
        return None  # pi, E, exp(2), ... as coefficients
    for power in outside_trig.atoms(sympy.Pow):
        if not power.is_number or power.exp.is_Integer:
            continue  # 1/(2 + 5*sqrt(3)): field operations on numbers whose radicals are collected
        if not (power.exp.is_Rational and power.base.is_algebraic):
            return None
        algebraic.add(power)  # a radical such as sqrt(3)
    beta = functools.reduce(_rational_gcd, offsets) if offsets else None
    return (_field(tuple(sorted(algebraic, key=sympy.default_sort_key))) if algebraic else QQ_I), beta


def _rational_gcd(a: sympy.Rational, b: sympy.Rational) -> sympy.Rational:
    return sympy.Rational(math.gcd(a.p, b.p), math.lcm(a.q, b.q))


@functools.lru_cache(maxsize=64)
def _field(numbers):
    """The algebraic number field generated by i and ``numbers`` (constructed once per set)."""
    return QQ.algebraic_field(sympy.I, *numbers)


@functools.lru_cache(maxsize=4096)
def _in_domain(domain, e):
    """A constant as an element of the coefficient domain (cached: in a number field each
    conversion solves a field isomorphism)."""
    try:
        return domain.from_sympy(e)
    except (CoercionFailed, NotImplementedError, ValueError):
        raise _OutsideDomain from None


def _fourier_ring(expr, domain, beta):
    ring_ = _new_ring(expr, domain, beta)
    return ring_.to_sympy(ring_.convert(expr)) if ring_.R is not None else sympy.expand(expr)


class _FourierRing:
    """The sparse polynomial ring of the Fourier normal form for the symbols and constants of
    ``expr`` (an expression, or a Tuple of several sharing one ring).

    Generators z_i = exp(i q_i) and w_i = 1/z_i for the angles (and for the phase base beta),
    x_j for the other symbols; ``reduce`` applies z_i w_i = 1.
    """

    def __init__(self, expr, domain, beta):
        self.domain, self.beta = domain, beta
        trig = sorted(expr.atoms(sympy.sin, sympy.cos), key=sympy.default_sort_key)
        angles = sorted(set().union(*(t.args[0].free_symbols for t in trig)), key=str)
        others = sorted(expr.free_symbols - set(angles), key=str)
        self.poly_symbols = others + [s for s in angles if _appears_outside_trig(expr, s)]
        self.phase = sympy.Dummy("beta") if beta is not None else None  # y = exp(i beta): one more "angle"
        self.angles = angles + ([self.phase] if self.phase is not None else [])
        names = [f"z{i}" for i in range(len(self.angles))] + [f"w{i}" for i in range(len(self.angles))]
        names += [f"x{i}" for i in range(len(self.poly_symbols))]
        self.R = None
        if not names:
            return
        gens = self._make_ring(names)
        self.na = na = len(self.angles)
        self.z, self.w, self.x = gens[:na], gens[na : 2 * na], gens[2 * na :]
        self.symbol_gen = dict(zip(self.poly_symbols, self.x))
        self.half, self.half_i = self.number(sympy.Rational(1, 2)), self.number(-sympy.I / 2)
        self.memo = {}

    def _make_ring(self, names):
        self.R, *gens = ring(names, self.domain)
        return gens

    def number(self, e):
        if self.domain == QQ_I and not all(part.is_Rational for part in e.as_real_imag()):
            raise _OutsideDomain
        return self.R(_in_domain(self.domain, e))

    def exp_i(self, arg):
        """exp(i arg) and exp(-i arg) for arg = k.q + a pi + r, k integer."""
        R, z, w = self.R, self.z, self.w
        Z, W = R.one, R.one
        free_angles = self.angles[: self.na - (self.phase is not None)]
        terms = sympy.Poly(arg, *free_angles).as_dict() if arg.free_symbols else {(): arg}
        for powers, c in terms.items():
            if sum(powers) == 0:
                if c != 0:
                    Z, W = self._times_phase(Z, W, c)
                continue
            if sum(powers) != 1 or not c.is_integer:
                raise NotTrigonometricPolynomial(f"angle {arg} is not an integer combination")
            i, c = powers.index(1), int(c)
            Z, W = (Z * z[i] ** c, W * w[i] ** c) if c > 0 else (Z * w[i] ** -c, W * z[i] ** -c)
        return Z, W

    def _times_phase(self, Z, W, c):
        """Z exp(i c), W exp(-i c) for a constant c = a pi + r: the algebraic part in the domain,
        exp(i r) = y^(r / beta)."""
        rest, pi_part = c.as_independent(sympy.pi, as_Add=True) if self.domain != EX else (0, c)
        if pi_part != 0:
            Z, W = Z * self.number(sympy.exp(sympy.I * pi_part)), W * self.number(sympy.exp(-sympy.I * pi_part))
        if rest != 0:
            k = rest / self.beta
            if not k.is_integer:
                raise _OutsideDomain
            k = int(k)
            z, w = self.z[-1], self.w[-1]
            Z, W = (Z * z**k, W * w**k) if k > 0 else (Z * w**-k, W * z**-k)
        return Z, W

    def convert(self, e):
        """A sympy expression as an element of the ring."""
        memo = self.memo
        if e in memo:
            return memo[e]
        if e.is_Add:
            out = self.R.zero
            for a in e.args:
                out += self.convert(a)
        elif e.is_Mul:
            out = self.R.one
            for a in e.args:
                out *= self.convert(a)
        elif e.is_Pow and e.exp.is_Integer and e.exp >= 0:
            out = self.convert(e.base) ** int(e.exp)
        elif e in self.symbol_gen:
            out = self.symbol_gen[e]
        elif isinstance(e, (sympy.sin, sympy.cos)):
            Z, W = self.exp_i(e.args[0])
            out = (Z + W) * self.half if isinstance(e, sympy.cos) else (Z - W) * self.half_i
        elif e.is_number:
            out = self.number(e)
        else:
            raise NotTrigonometricPolynomial(f"{e} is not a polynomial in sines and cosines")
        memo[e] = out
        return out

    def reduce(self, p):
        """p with z_i w_i = 1 applied (the same Laurent polynomial, fewer terms)."""
        na = self.na
        if not any(m[i] and m[na + i] for m in p for i in range(na)):
            return p
        out = {}
        for monom, c in p.items():
            m = list(monom)
            for i in range(na):
                d = min(m[i], m[na + i])
                m[i] -= d
                m[na + i] -= d
            key = tuple(m)
            out[key] = out[key] + c if key in out else c
        return self.R.from_dict({k: v for k, v in out.items() if v})

    def diff(self, p, symbol):
        """dp/d symbol: for an angle q_i, d z_i/dq_i = i z_i and d w_i/dq_i = -i w_i."""
        out = p.diff(self.symbol_gen[symbol]) if symbol in self.symbol_gen else self.R.zero
        if symbol in self.angles:
            i, na = self.angles.index(symbol), self.na
            i_unit = self.domain.from_sympy(sympy.I)
            terms = {m: c * i_unit * (m[i] - m[na + i]) for m, c in p.items() if m[i] != m[na + i]}
            out = out + self.R.from_dict(terms) if terms else out
        return out

    def to_sympy(self, poly):
        """A ring element as a real expression in Fourier form: sums of coefficients times
        cos(k.q) and sin(k.q)."""
        domain, na = self.domain, self.na
        by_k: dict[tuple, list] = {}
        for monom, coeff in self._terms(poly):
            k = tuple(monom[i] - monom[na + i] for i in range(na))
            mono = sympy.Mul(*(s**e for s, e in zip(self.poly_symbols, monom[2 * na :])))
            by_k.setdefault(k, []).append((coeff, mono))
        out = []
        i_unit = domain.from_sympy(sympy.I)
        values = {self.phase: self.beta} if self.phase is not None else {}
        for k, (a, b) in _pairs(by_k):
            if not any(k):
                out.append(_coefficient(domain, a, lambda c: c))
                continue
            angle = sympy.Add(*(ki * ai for ki, ai in zip(k, self.angles))).xreplace(values)
            # a_k e^{ik.q} + a_-k e^{-ik.q} = (a_k + a_-k) cos(k.q) + i (a_k - a_-k) sin(k.q)
            cos_part = _coefficient(domain, a + b, lambda c: c)
            sin_part = _coefficient(domain, a + [(-c, m) for c, m in b], lambda c: i_unit * c)
            out += [c * _trig(f, angle) for c, f in ((cos_part, sympy.cos), (sin_part, sympy.sin)) if c != 0]
        return sympy.Add(*out)

    def _terms(self, poly):
        return poly.terms()

    def symbols_in(self, p) -> set:
        """The symbols that occur in the ring element p (angles through z_i or w_i)."""
        na, used = self.na, set()
        for monom in p.monoms():
            used.update(s for i, s in enumerate(self.angles) if monom[i] or monom[na + i])
            used.update(s for s, e in zip(self.poly_symbols, monom[2 * na :]) if e)
        return used - {self.phase}

    def at_zero(self, p, symbols):
        """p with the polynomial variables ``symbols`` set to 0."""
        for s in symbols:
            if s in self.symbol_gen:
                p = p.subs(self.symbol_gen[s], 0)
        return p

    def content(self, p):
        """(rational content, p / content); here (1, p): the domain's numbers have no content."""
        return sympy.Integer(1), p

    def to_text(self, p) -> str:
        return str(self.to_sympy(p))


class _FlintRing(_FourierRing):
    """The Fourier ring with FLINT's sparse polynomials over QQ (python-flint) for coefficients in
    QQ(i): elements are `_Laurent` polynomials, i is one more generator j with j^2 = -1.

    The arithmetic runs in C: the minors of a 5-joint chain take about a second instead of half
    a minute in sympy's ring over the Gaussian rationals.
    """

    def _make_ring(self, names):
        na = len(self.angles)
        names = [f"z{i}" for i in range(na)] + [f"x{i}" for i in range(len(self.poly_symbols))] + ["j"]
        ctx = flint.fmpq_mpoly_ctx.get(tuple(names), "lex")
        *gens, self.j = ctx.gens()
        self.na = na
        zero = (0,) * na
        self.R = types.SimpleNamespace(zero=_Laurent(ctx.from_dict({}), zero), one=_Laurent(ctx.constant(1), zero))
        z = [_Laurent(g, zero) for g in gens[:na]]
        w = [_Laurent(ctx.constant(1), tuple(int(i == k) for k in range(na))) for i in range(na)]
        return z + w + [_Laurent(g, zero) for g in gens[na:]]

    def number(self, e):
        re_, im = e.as_real_imag()
        if not (re_.is_Rational and im.is_Rational):
            raise _OutsideDomain
        p = self.R.one.p * flint.fmpq(re_.p, re_.q) + flint.fmpq(im.p, im.q) * self.j
        return _Laurent(p, self.R.zero.shift)

    def reduce(self, p):
        return p  # every _Laurent is kept in its canonical form

    def diff(self, p, symbol):
        """dp/d symbol: d z^k/dq_i = i k_i z^k (i = j)."""
        zero = self.R.zero.shift
        out = self.R.zero
        if symbol in self.symbol_gen:
            out = _Laurent(p.p.derivative(self.na + self.poly_symbols.index(symbol)), p.shift)
        if symbol in self.angles:
            i = self.angles.index(symbol)
            euler = _Laurent(self.z[i].p * p.p.derivative(i) - p.shift[i] * p.p, p.shift)
            out = out + euler * _Laurent(self.j, zero)
        return out

    def divide(self, p, d):
        """p / d when d divides p in QQ(i)[z^-1, z, x], else None.  With d = a + b j (a, b free of
        j), p / d = p (a - b j) / (a^2 + b^2), whose divisor is free of j: FLINT's exact division
        decides it."""
        jj = self.R.one.p.context().nvars() - 1
        a, b = d.p.subs({jj: 0}), d.p.derivative(jj)
        c, e = p.p.subs({jj: 0}), p.p.derivative(jj)
        norm = a * a + b * b
        try:
            real, imaginary = (c * a + e * b) / norm, (e * a - c * b) / norm
        except DomainError:
            return None
        return _Laurent.canonical(real + imaginary * self.j, tuple(x - y for x, y in zip(p.shift, d.shift)))

    def exponentials(self, p):
        """p as sum_t c_t x^e_t exp(i k_t . (angles)), the phase generator's angle beta last:
        (k_t, e_t, c_t) with c_t complex (for numeric evaluation)."""
        na, shift = self.na, p.shift
        for monom, c in p.p.terms():
            k, e = tuple(int(m - s) for m, s in zip(monom[:na], shift)), tuple(int(x) for x in monom[na:-1])
            yield k, e, float(c) * (1j if monom[-1] else 1)

    def symbols_in(self, p) -> set:
        degrees = p.p.degrees()
        used = {s for i, s in enumerate(self.angles) if degrees[i] or p.shift[i]}
        used |= {s for k, s in enumerate(self.poly_symbols) if degrees[self.na + k]}
        return used - {self.phase}

    def at_zero(self, p, symbols):
        index = {self.na + self.poly_symbols.index(s): 0 for s in symbols if s in self.symbol_gen}
        return _Laurent.canonical(p.p.subs(index), p.shift) if index else p

    def content(self, p):
        """(c, p / c): c > 0 the gcd of the numerators over the lcm of the denominators."""
        coeffs = p.p.coeffs()
        if not coeffs:
            return sympy.Integer(1), p
        top = functools.reduce(math.gcd, (int(c.p) for c in coeffs))
        bottom = functools.reduce(math.lcm, (int(c.q) for c in coeffs))
        return sympy.Rational(top, bottom), p * flint.fmpq(bottom, top)

    def to_text(self, p) -> str:
        """The Fourier form of p as text that sympy reads back: sums of rational * monomial *
        cos(k.q) or sin(k.q), written term by term without building the expression (a 5-joint
        chain's f~ entry: milliseconds instead of seconds), from `_real_parts`."""
        parts = self._real_parts(p)
        terms = []
        for which, name in ((0, "cos"), (1, "sin")):
            table = {(k, mono): c for k, tables in parts.items() for mono, c in tables[which].items()}
            for (k, mono), value in sorted(table.items()):
                if value:
                    trig = f"{name}({self._angle_text(k)})" if any(k) else None
                    terms.append(self._term_text(value, mono, trig))
        return " + ".join(terms).replace("+ -", "- ") if terms else "0"

    def to_sympy(self, p):
        """`_FourierRing.to_sympy`'s expression from `_real_parts`, each monomial and each
        cos(k.q), sin(k.q) built once per ring (a 3-joint chain's partitions: a seventh of their
        time went to the conversions)."""
        parts = self._real_parts(p)
        out = []
        for k in sorted(parts, key=lambda k: tuple(abs(x) for x in k) + k):
            for table, f in zip(parts[k], (sympy.cos, sympy.sin)):
                coefficient = self._coefficient(table)
                if coefficient != 0:
                    out.append(coefficient * self._trig(f, k) if any(k) else coefficient)
        return sympy.Add(*out)

    def _real_parts(self, p) -> dict[tuple, tuple[dict, dict]]:
        """k -> ({x powers: cos coefficient}, {x powers: sin coefficient}), rationals, k with its
        first nonzero entry positive.  With P = sum_k A_k z^k real, A_-k is conj(A_k), so the pair
        +-k gives 2 Re A_k cos(k.q) - 2 Im A_k sin(k.q): the real parts (no j) of both go to cos,
        the imaginary parts (j) to sin, with the sign of the representative k."""
        na, shift = self.na, p.shift
        parts: dict[tuple, tuple[dict, dict]] = {}
        for monom, c in p.p.terms():
            k = tuple(monom[i] - shift[i] for i in range(na))
            first = next((x for x in k if x), 0)
            if first < 0:
                k = tuple(-x for x in k)
            cos, sin = parts.setdefault(k, ({}, {}))
            mono = monom[na:-1]
            if not monom[-1]:
                cos[mono] = cos.get(mono, 0) + c
            elif first:
                sin[mono] = sin.get(mono, 0) + (c if first < 0 else -c)
        return parts

    def _coefficient(self, table):
        """sum of rational * monomial, factored as `_coefficient` does."""
        terms = (sympy.Rational(int(c.p), int(c.q)) * self._monomial(m) for m, c in table.items() if c)
        return _factored(sympy.Add(*terms))

    @functools.lru_cache(maxsize=4096)  # noqa: B019 -- the ring lives as long as its quotients
    def _monomial(self, powers):
        return sympy.Mul(*(s**e for s, e in zip(self.poly_symbols, powers)))

    @functools.lru_cache(maxsize=4096)  # noqa: B019 -- the ring lives as long as its quotients
    def _trig(self, f, k):
        values = {self.phase: self.beta} if self.phase is not None else {}
        return _trig(f, sympy.Add(*(ki * ai for ki, ai in zip(k, self.angles))).xreplace(values))

    @functools.cached_property
    def _names(self):
        return [str(s) for s in self.poly_symbols]  # once: sympy's printer takes tens of microseconds a symbol

    def _term_text(self, value, mono, trig):
        factors = [f"{s}**{e}" if e > 1 else s for s, e in zip(self._names, mono) if e]
        factors += [trig] if trig else []
        number = str(value)
        if not factors:
            return number
        if number in ("1", "-1"):
            return ("-" if number == "-1" else "") + "*".join(factors)
        return "*".join([number] + factors)

    @functools.lru_cache(maxsize=4096)  # noqa: B019 -- the ring lives as long as its quotients
    def _angle_text(self, k):
        """k.q plus the offset k_beta beta, as text (sympy's printer took a millisecond each)."""
        parts = [
            str(a) if ki == 1 else f"-{a}" if ki == -1 else f"{ki}*{a}"
            for ki, a in zip(k, self.angles)
            if ki and a != self.phase
        ]
        if self.phase is not None and k[-1]:
            parts.append(str(k[-1] * self.beta))
        return " + ".join(parts).replace("+ -", "- ")


class _Laurent:
    """p(z, x, j) / z^shift in canonical form: j^2 = -1 applied and p divisible by no z_i, so
    that equal Laurent polynomials have equal (p, shift) and zero is p = 0."""

    __slots__ = ("p", "shift")

    def __init__(self, p, shift):
        self.p, self.shift = p, shift

    @classmethod
    def canonical(cls, p, shift):
        na = len(shift)
        if not p:
            return cls(p, (0,) * na)
        if p.degrees()[-1] > 1:
            p = p % (p.context().gen(p.context().nvars() - 1) ** 2 + 1)
            if not p:
                return cls(p, (0,) * na)
        content = p.term_content().monoms()[0][:na]
        if any(content):
            p = p / _monomial(p, content)
            shift = tuple(s - c for s, c in zip(shift, content))
        return cls(p, shift)

    def __bool__(self):
        return bool(self.p)

    def __len__(self):
        return len(self.p)

    def __neg__(self):
        return _Laurent(-self.p, self.shift)

    def __add__(self, other):
        if self.shift == other.shift:
            return _Laurent.canonical(self.p + other.p, self.shift)
        shift = tuple(max(a, b) for a, b in zip(self.shift, other.shift))
        return _Laurent.canonical(self._at(shift) + other._at(shift), shift)

    def __sub__(self, other):
        return self + (-other)

    def __mul__(self, other):
        if not isinstance(other, _Laurent):
            return _Laurent.canonical(self.p * other, self.shift)
        return _Laurent.canonical(self.p * other.p, tuple(a + b for a, b in zip(self.shift, other.shift)))

    __rmul__ = __mul__

    def __pow__(self, k):
        return _Laurent.canonical(self.p**k, tuple(k * s for s in self.shift))

    def _at(self, shift):
        """p times the monomial that brings its shift to ``shift`` (componentwise >= its own)."""
        up = tuple(a - b for a, b in zip(shift, self.shift))
        return self.p * _monomial(self.p, up) if any(up) else self.p


def _monomial(p, z_powers):
    ctx = p.context()
    return ctx.term(exp_vec=tuple(z_powers) + (0,) * (ctx.nvars() - len(z_powers)))


def _new_ring(expr, domain, beta):
    """The Fourier ring for ``expr``: in FLINT for the Gaussian rationals, else in sympy's ring
    over the algebraic number field or the expression domain."""
    return (_FlintRing if domain == QQ_I else _FourierRing)(expr, domain, beta)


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
        self._minor = _minors(self.R, self.A)
        self._sympy, self._contents = {}, {}

    def det(self, columns, sign: int = 1):
        """sign * det of the matrix of G's rows and ``columns`` in that order, a ring element."""
        cols = tuple(sorted(columns))
        sign *= permutation_sign(columns)
        rows = tuple(range(self.n))
        if cols[-1] != self.last:
            value = self._minor(rows, cols)
        else:  # along the last column: sum_r (-1)^(r + n - 1) G[r][last] minor(rows - r, cols - last)
            value = self.R.R.zero
            for r in rows:
                if self.A[r][self.last]:
                    term = self.A[r][self.last] * self._minor(rows[:r] + rows[r + 1 :], cols[:-1])
                    value = value + term if (r + self.n - 1) % 2 == 0 else value - term
            value = self.R.reduce(value)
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
        if not isinstance(R, _FlintRing) or any(x.R is not R or not _equal(x.den, den) for x in quotients):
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
        if isinstance(self.R, _FlintRing):  # its sympy form from the ring, as Minors.quotient's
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
    return known if known is not None and isinstance(known[0], _FlintRing) else None


def simple_factors(R, num) -> tuple[list[tuple[sympy.Expr, int]], int]:
    """The factors cos q_i and sin q_i (each angle) and s (each polynomial variable: prismatic
    coordinates, velocities) of the ring element ``num`` of a FLINT ring, found by exact division
    (`_FlintRing.divide`), with their multiplicities; and the number of terms of what is left.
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


def _coefficient(domain, terms, scale):
    """sum of scale(c) * monomial, real, factored when it is a polynomial in several symbols."""
    total = {}
    for c, mono in terms:
        total[mono] = total.get(mono, domain.zero) + scale(c)
    return _factored(sympy.Add(*(_real(domain, c) * mono for mono, c in total.items() if c)))


def _factored(expr):
    """A coefficient factored when it is a small polynomial in several symbols with short numbers."""
    small = expr.is_Add and len(expr.args) <= MAX_FACTOR_TERMS
    return factor(expr) if small and len(expr.free_symbols) > 1 and short_numbers(expr) else expr


#: Coefficients of more terms than this are left expanded: factoring them is slow and, in an
#: expression that large, no help to a reader.
MAX_FACTOR_TERMS = 8


def _appears_outside_trig(expr, s):
    return s in expr.xreplace({t: sympy.Integer(1) for t in expr.atoms(sympy.sin, sympy.cos)}).free_symbols


def _trig(f, angle):
    """f(angle) for f = cos or sin, as sympy evaluates it.  An angle k.q + r with r rational and no
    sign to extract is one where sympy's evaluation (looking for multiples of pi, an imaginary
    unit, a sign) returns nothing, so the function is built unevaluated: the same expression, at a
    fraction of the cost (a measured chain's psi has dozens of such angles, 4 ms each)."""
    constant = angle.as_coeff_Add()[0]
    if constant.is_Rational and not angle.has(sympy.pi) and not angle.could_extract_minus_sign():
        return f(angle, evaluate=False)
    return f(angle)


def _pairs(terms):
    """(k, (terms of k, terms of -k)) once for each pair +-k, the first nonzero entry of k positive."""
    seen = set()
    for k in sorted(terms, key=lambda k: tuple(abs(x) for x in k) + k):
        if k in seen:
            continue
        minus = tuple(-x for x in k)
        seen.update({k, minus})
        a, b = terms[k], terms.get(minus, [])
        if any(k) and next(x for x in k if x != 0) < 0:
            k, a, b = minus, b, a
        yield k, (a, b if any(k) else [])


def _real(domain, c):
    """A coefficient that is real by construction, as a sympy number or expression."""
    value = domain.to_sympy(c)
    if domain == QQ_I:
        if value.has(sympy.I):
            raise NotTrigonometricPolynomial("complex coefficients left over")
        return value
    value = sympy.expand_complex(value)
    if not value.has(sympy.I):
        return value
    real, imaginary = value.as_real_imag()
    if domain == EX and imaginary != 0:
        raise NotTrigonometricPolynomial("complex coefficients left over")
    # an algebraic field: the imaginary part is zero (the coefficient is real), if not visibly so
    return real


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
    constants = _constants(whole)
    if constants is None:
        raise NotTrigonometricPolynomial("constants outside the exact domains")
    try:
        R = _new_ring(whole, *constants)
        if R.R is None:
            raise NotTrigonometricPolynomial("no symbols")
        return R, [R.convert(e) for e in exprs]
    except _OutsideDomain:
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
    constants = _constants(whole)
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
