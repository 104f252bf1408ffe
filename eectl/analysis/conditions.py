"""The parameter conditions of a partition's structural decisions (issue 36).

Every structural decision of Sects. 2-4 is "these trigonometric polynomials in q vanish
identically": det (5) for admissibility, the q_b-derivatives of B, e and J for Assumption 1, the
minors of [J^T c''] for (13), the numerators of f~, G~ and their derivatives for the forms, the
numerators of psi_jk (27).  Derived with the parameters as symbols, each polynomial's Fourier
coefficients (`eectl.model.trigform`) are polynomials in the parameters, and the decision holds at
a parameter point exactly where all of them vanish: on the variety of the ideal they generate.
That variety is written as the hypersurfaces of the gcd of the coefficients (factored) and the
variety of the cofactors (a Groebner basis, within a budget).  Where the decision holds at the
file's values, the conditions are the components through them (leaving them changes it); where it
fails, every component (reaching one changes it).  Factors that cannot vanish for a physical robot
(a mass, gravity, a sum of terms of one sign in masses and inertias) are dropped and named, and so
are components on which det (5) vanishes identically (no feedback (7) there).

The derivation at a parameter point p equals the symbolic one evaluated at p wherever det (5) does
not vanish identically at p: the entries of f~, G~ and psi are numerators over powers of det (5).
"""

from __future__ import annotations

import functools
import hashlib
import math
import random
from dataclasses import dataclass, replace
from itertools import combinations, permutations, product

import flint
import sympy
from flint.utils.flint_exceptions import DomainError
from sympy.polys.domains import QQ

from eectl.analysis.controllability import psi_in_ring
from eectl.analysis.linearization import linearize, minors_of
from eectl.model.dynamics import Dynamics, derive
from eectl.model.robot import Robot
from eectl.model.trigform import Minors, Quotient, permutation_sign
from eectl.model.trigring import FlintRing, NotTrigonometricPolynomial

#: Link fields that become parameters (named ``JOINT.FIELD``, as `eectl sweep` names them) in a
#: chain without ``[parameters]``.
LINK_FIELDS = ("mass", "inertia", "length", "com")


@dataclass(frozen=True)
class Condition:
    """One set of parameter values where a decision differs from the one at the file's values.

    Attributes
    ----------
    decision : str
        Which decision: ``admissible``, a reason's id (``prop1.13``), ``equilibria``,
        ``psi_22``.
    statement : str
        The identically-zero test it is, in words.
    equation : str
        ``"<sympy str> = 0"``, several joined by `` and ``, in the parameters' names.
    effect : str
        What changes, in words.
    holds_at_file : bool
        Whether the file's values satisfy the equation (then leaving it is the change).
    method : str
        How the equation was obtained (exact, or the system as it is, beyond the budget).
    excluded : tuple of str
        The factors dropped from it, each with the reason.
    """

    decision: str
    statement: str
    equation: str
    effect: str
    holds_at_file: bool
    method: str
    excluded: tuple[str, ...] = ()

    def as_dict(self) -> dict:
        out = {
            "decision": self.decision,
            "statement": self.statement,
            "equation": self.equation,
            "effect": self.effect,
            "holds_at_file": self.holds_at_file,
            "method": self.method,
        }
        return out | ({"excluded_factors": list(self.excluded)} if self.excluded else {})


@dataclass(frozen=True)
class _Decision:
    """A conjunction of identically-zero tests: ``elements`` are (ring, element) pairs, or
    `_Products` not multiplied out (their expansion is budgeted, `MAX_EXPANSION`)."""

    id: str
    statement: str
    elements: list
    when_zero: str
    when_nonzero: str


def symbolic_robot(robot: Robot) -> Robot:
    """The robot whose symbols the conditions are written in: as it is with ``[parameters]``; a
    chain without them with every nonzero link field a parameter named ``JOINT.FIELD``."""
    if robot.parameters or robot.joints is None:
        return robot
    joints, added = [], []
    for joint in robot.joints:
        fields = {}
        for field in LINK_FIELDS:
            value = sympy.sympify(getattr(joint.link, field))
            if value != 0:
                name = f"{joint.name}.{field}"
                fields[field] = sympy.Symbol(name, real=True)
                added.append((name, value))
        joints.append(replace(joint, link=replace(joint.link, **fields)))
    return replace(robot, joints=tuple(joints), parameters=tuple(added))


def parameter_names(robot: Robot) -> list[str]:
    """The names the conditions of ``robot`` are written in (`symbolic_robot`)."""
    return [name for name, _ in symbolic_robot(robot).parameters]


def symbolic_dynamics(robot: Robot) -> Dynamics:
    """The model (3) of `symbolic_robot`, the parameters kept as symbols."""
    return derive(symbolic_robot(robot), symbolic=True)


def partition_conditions(robot: Robot, passive: tuple[int, ...]) -> list[Condition]:
    """The parameter conditions of every structural decision of one partition (module docstring).

    Parameters
    ----------
    robot : Robot
        As read from its file (`symbolic_robot` gives the symbols).
    passive : tuple of int
        Indices of q_b.

    Returns
    -------
    list of Condition
        Sorted by decision, as they are listed in `_decisions`; empty when no parameter value
        changes a decision.
    """
    dyn = symbolic_dynamics(robot)
    ring = _Parameters(dict(dyn.parameters), *_signs(symbolic_robot(robot)))
    try:
        lin = linearize(dyn, passive)
        decisions, det = _decisions(dyn, lin)
        det_coefficients = _linear_basis(_coefficients(*det, ring), ring)
    except NotTrigonometricPolynomial as why:
        return [_unsupported("all", f"the model is outside the Fourier ring with polynomial parameters ({why})")]
    out, known = [], {}
    for decision in decisions:
        try:
            elements = decision.elements
            if any(isinstance(e, _Products) for e in elements):
                products = [e if isinstance(e, _Products) else _Products(e[0], ((1, (e[1],)),)) for e in elements]
                work = sum(x.work for x in products)
                if work > MAX_EXPANSION:
                    out.append(_randomized(decision, products, ring, work, _seed(robot, passive, decision.id)))
                    continue
                elements = [(x.R, x.expanded()) for x in products]
            if id(decision.elements) not in known:  # the equilibria's and Brockett's f~(q, 0) are one
                known[id(decision.elements)] = [c for R, p in elements for c in _coefficients(R, p, ring)]
            coefficients = known[id(decision.elements)]
        except NotTrigonometricPolynomial as why:
            out.append(_unsupported(decision.id, str(why)))
            continue
        singular = [] if decision.id == "admissible" else det_coefficients
        out += _conditions(decision, coefficients, singular, ring)
        if decision.id == "admissible" and any(c.holds_at_file for c in out):
            break  # not admissible at the file's values: the other decisions are not made there
    return out


def _unsupported(decision, why) -> Condition:
    return Condition(decision, "", "", "not computed", False, f"not computed: {why}")


def _seed(robot, passive, decision) -> int:
    """The random points' seed: from the robot file's content, the choice of q_b and the decision
    (the same file gets the same answer)."""
    return int(hashlib.sha256(f"{robot.content_hash} {passive} {decision}".encode()).hexdigest(), 16)


def _decisions(dyn, lin) -> tuple[list[_Decision], tuple]:
    """The decisions of one partition as conjunctions of zero tests, and det (5) as (ring, element)."""
    q_b, dq_b = lin.q_b, lin.dq_b
    minors = minors_of(dyn)
    det_q = lin.f_entries[0] if lin.f_entries and isinstance(lin.f_entries[0], Quotient) else None
    if det_q is None:
        raise NotTrigonometricPolynomial("f~ is not a quotient in the Fourier ring")
    R = minors.R
    det = (R, det_q.den)
    out = [_Decision("admissible", "det (5) = 0 identically", [det], _NOT_ADMISSIBLE, _ADMISSIBLE)]
    c_second = dyn.c - dyn.c.xreplace({d: 0 for d in dq_b})
    JT = dyn.J.T
    out.append(
        _Decision(
            "assumption1",
            "B, e and J (R1(q1)^T J by Remark 1) do not depend on q_b",
            [(ring, p) for M in (dyn.B, dyn.e, _remark1(dyn, lin)) for ring, p in _derivatives(M, q_b)],
            "Assumption 1 holds: B, e and J do not depend on q_b",
            "Assumption 1 fails: B, e or J depends on q_b",
        )
    )
    range_tests = (
        ("prop1.13", "the (m+1)-minors of [J^T c''] = 0 identically", [c_second], "Prop. 1's (13) holds"),
        ("case2", "the (m+1)-minors of [J^T c] = 0 identically", [dyn.c], "Case 2 holds: c is in the range of J^T"),
        ("prop2.18", "the (m+1)-minors of [J^T c] and [J^T e] = 0", [dyn.c, dyn.e], "Prop. 2's (18) holds"),
    )
    for id_, statement, columns, holds in range_tests:
        elements = [e for v in columns for e in _range_minors(JT, v)]
        out.append(_Decision(id_, statement, elements, holds, holds.replace("holds", "fails")))
    B, q = dyn.B, dyn.q
    symmetric = [
        B[i, k].diff(q[j]) - B[j, k].diff(q[i]) for k in lin.passive for i in range(dyn.n) for j in range(i + 1, dyn.n)
    ]
    out.append(
        _Decision(
            "case1.15", "db_ik/dq_j - db_jk/dq_i = 0 for q_k in q_b", _converted(symmetric), "(15) holds", "(15) fails"
        )
    )
    out.append(_Decision("case1.c''=0", "c'' = 0 identically", _converted(c_second), "c'' = 0", "c'' is not 0"))
    f_dep = [e for x in lin.f_entries for s in (*q_b, *dq_b) for e in _dependence(x, s)]
    G_dep = [e for row in lin.G_entries for x in row for s in q_b for e in _dependence(x, s)]
    f_zero = [(x.R, x.num) for x in lin.f_entries]
    out.append(
        _Decision(
            "def.11-12",
            "f~ free of (q_b, dq_b) and G~ free of q_b",
            f_dep + G_dep,
            "the model is in triangular form (11)-(12) (Caplygin where also f~ = 0)",
            "the model is not triangular: f~ depends on (q_b, dq_b) or G~ on q_b",
        )
    )
    out.append(
        _Decision(
            "def.16-17",
            "f~ = 0 and G~ free of q_b",
            f_zero + G_dep,
            "the model is in Caplygin form (16)-(17)",
            "the model is not in Caplygin form: f~ is not 0 or G~ depends on q_b",
        )
    )
    at_rest = [(x.R, x.R.at_zero(x.num, dyn.dq)) for x in lin.f_entries]
    out.append(
        _Decision(
            "equilibria",
            "f~(q, 0) = 0 identically",
            at_rest,
            "every configuration is an equilibrium: f~(q, 0) = 0",
            "f~(q, 0) is not 0: equilibria only where it vanishes",
        )
    )
    out += _psi_decisions(lin)
    out += _det_psi_decision(lin)
    out += _brockett_decisions(dyn, lin, at_rest)
    return out, det


_NOT_ADMISSIBLE = "det (5) = 0 identically: this choice of q_b is not admissible (no feedback (7))"
_ADMISSIBLE = "det (5) is not identically 0: this choice of q_b is admissible"


def _psi_decisions(lin) -> list[_Decision]:
    """psi_jk (27) = 0 identically, each j <= k (every component for n - m > 1)."""
    dyn = lin.dynamics
    m, r = dyn.m, dyn.n - dyn.m
    if m == 1 or (r > 1 and m < r + 1):
        return []
    psi = psi_in_ring(lin, "general")
    if psi is None:
        raise NotTrigonometricPolynomial("psi is not formed in a FLINT ring")
    out = []
    for (j, k), column in psi.items():
        name = f"psi_{j + 1}{k + 1}"
        if j == k:
            zero = f"{name} = 0 identically: (26) can hold for j = {j + 1} (with a k where psi_jk is not 0)"
            nonzero = f"{name} is not 0: (26) for j = {j + 1} can hold only on a thin set"
        else:
            zero = f"{name} = 0 identically: the pairs ({j + 1}, {k + 1}) and ({k + 1}, {j + 1}) cannot satisfy (26)"
            nonzero = f"{name} is not 0: the pair ({j + 1}, {k + 1}) satisfies (26) where psi_{j + 1}{j + 1} = 0"
        out.append(_Decision(name, f"{name} (27) = 0 identically", [(x.R, x.num) for x in column], zero, nonzero))
    return out


def _det_psi_decision(lin) -> list[_Decision]:
    """det Psi = psi_11 psi_22 - psi_12^2 = 0 identically, the input change's test (m = 2, n - m = 1):
    its numerator over one denominator, not multiplied out."""
    dyn = lin.dynamics
    if dyn.m != 2 or dyn.n - dyn.m != 1:
        return []
    psi = psi_in_ring(lin, "general")
    (a,), (b,), (c,) = psi[0, 0], psi[1, 1], psi[0, 1]
    if _same(a.den, b.den) and _same(a.den, c.den):
        terms = ((1, (a.num, b.num)), (-1, (c.num, c.num)))
    else:
        terms = ((1, (a.num, b.num, c.den, c.den)), (-1, (c.num, c.num, a.den, b.den)))
    return [
        _Decision(
            "det_psi",
            "det Psi = psi_11 psi_22 - psi_12^2 = 0 identically",
            [_Products(a.R, terms)],
            "det Psi = 0 identically: Psi is semidefinite everywhere, so no input change u = T v gives (26)",
            "det Psi is not 0: an input change u = T v gives (26) where det Psi < 0",
        )
    ]


def _same(x, y) -> bool:
    return x.shift == y.shift and x.p == y.p


def _brockett_decisions(dyn, lin, at_rest) -> list[_Decision]:
    """Prop. 4: f~(q, 0) = 0 identically (the equilibria's test), and the (n - m)-minors of
    df~(q, 0)/dq = 0 identically (the rank below n - m everywhere), each minor of the rows
    N_c' D_c - N_c D_c' of f~_c(q, 0) = N_c / D_c (a row's common factor 1 / D_c^2 left out), not
    multiplied out."""
    rows = [x.at_zero(dyn.dq) for x in lin.f_entries]
    R, r = rows[0].R, dyn.n - dyn.m
    columns = [q for q in dyn.q if any(q in R.symbols_in(x.num) | R.symbols_in(x.den) for x in rows)]

    def entry(x, q):  # (N/D)' D^2 = N' D - N D', as (coefficient, factors) terms
        return [(1, (R.diff(x.num, q), x.den)), (-1, (x.num, R.diff(x.den, q)))]

    minors = []
    for chosen in combinations(columns, r):
        terms = []
        for order in permutations(range(r)):
            for picked in product(*(entry(rows[c], chosen[order[c]]) for c in range(r))):
                sign = permutation_sign(order) * math.prod(k for k, _ in picked)
                terms.append((sign, tuple(f for _, factors in picked for f in factors)))
        minors.append(_Products(R, tuple(terms)))
    return [
        _Decision(
            "brockett.f0",
            "f~(q, 0) = 0 identically",
            at_rest,
            "f~(q, 0) = 0 identically: Brockett's condition fails (Prop. 4)",
            "f~(q, 0) is not 0: Brockett's condition is decided by the rank of df~(q, 0)/dq",
        ),
        _Decision(
            "brockett.rank",
            f"the {r}-minors of df~(q, 0)/dq = 0 identically (rank < n - m = {r} everywhere)",
            minors,
            f"rank df~(q, 0)/dq < n - m = {r} at every configuration: Brockett's condition fails (Prop. 4)",
            f"df~(q, 0)/dq has rank n - m = {r} at generic configurations: Brockett's necessary condition holds "
            "at the equilibria where it does (Prop. 4)",
        ),
    ]


@dataclass(frozen=True)
class _Products:
    """sum_t c_t prod(factors_t) of elements of a FLINT ring R, not multiplied out: that may be
    too dear (`MAX_EXPANSION`), and `at` evaluates it at parameter values instead."""

    R: FlintRing
    terms: tuple  # ((integer coefficient, (element, ...)), ...)

    @property
    def work(self) -> int:
        """Term products its expansion takes: the product of its factors' terms, summed."""
        return sum(math.prod(len(f) for f in factors) for _, factors in self.terms)

    def expanded(self):
        out = self.R.R.zero
        for c, factors in self.terms:
            out = out + functools.reduce(lambda x, y: x * y, factors) * c
        return out

    def at(self, values):
        """Multiplied out with the parameters at ``values`` ({symbol: int or fmpq}), exactly."""
        terms = tuple((c, tuple(self.R.substituted(f, values) for f in factors)) for c, factors in self.terms)
        return _Products(self.R, terms).expanded()

    def degree(self, symbols) -> int:
        """A bound on its total degree in ``symbols``: the largest sum of the degrees of a product's
        factors (a product with a zero factor left out)."""
        where = [self.R.na + i for i, s in enumerate(self.R.poly_symbols) if s in symbols]

        def degree(f):
            return max((int(sum(m[i] for i in where)) for m in f.p.monoms()), default=0)

        return max((sum(degree(f) for f in factors) for _, factors in self.terms if all(factors)), default=0)


#: Term products that the polynomials of a decision built as `_Products` (det Psi, Brockett's
#: minors) may take to multiply out; past it the decision is made by `_randomized`.
MAX_EXPANSION = 100_000
#: Random points of `_randomized`, and how many integers (from 1) their coordinates are drawn from.
TRIALS, SAMPLE_SIZE = 2, 2**62


def _randomized(decision, products, ring, work, seed) -> Condition:
    """A decision too dear to multiply out, by evaluation: exactly at the file's values and at
    TRIALS random points of {1, ..., SAMPLE_SIZE}^k, k parameters.  Schwartz-Zippel: a nonzero
    polynomial of degree d vanishes at such a point with probability at most d / SAMPLE_SIZE.

    Decided: the test at the file's values (exact); at generic values (certain where a point makes
    it fail, else within the bound); whether a Fourier coefficient is a nonzero constant, the
    same at the file's values and every point (then no parameter value changes the decision;
    within the bound).  Not decided: the equations of the set where the decision changes."""
    for x in products:
        if not isinstance(x.R, FlintRing):
            raise NotTrigonometricPolynomial("coefficients outside the Gaussian rationals")
    degree = max(x.degree(set(ring.symbols)) for x in products)
    try:
        file = _values(products, {s: flint.fmpq(int(v.p), int(v.q)) for s, v in zip(ring.symbols, ring.values)})
    except AttributeError:
        raise NotTrigonometricPolynomial("a parameter's value is not rational") from None
    rng = random.Random(seed)
    points = [_values(products, {s: rng.randint(1, SAMPLE_SIZE) for s in ring.symbols}) for _ in range(TRIALS)]
    bound = f"{(max(degree, 1) / SAMPLE_SIZE) ** TRIALS:.1e}"
    method = (
        f"randomized, not exact: multiplying out takes {work} term products, over the budget of {MAX_EXPANSION}; "
        f"evaluated exactly at the file's values and at {TRIALS} random points of {{1, ..., 2^62}}^{len(ring.symbols)} "
        f"(seeded by the robot file's content); degree <= {degree} in the parameters"
    )
    at_file = not file
    if at_file and not any(points):
        effect = f"no parameter value changes it: {decision.statement} for every value"
        method += f"; 0 at every point: taken as 0 for every value, wrong with probability <= {bound}"
    elif at_file:
        effect = f"the file's values lie on it; off it, {decision.when_nonzero}"
        method += (
            "; not 0 at a random point (certain): the file's values lie on a proper algebraic subset of the "
            "parameter values (where every Fourier coefficient vanishes), whose equations are not computed"
        )
    elif any(all(point.get(k) == c for point in points) for k, c in file.items()):
        effect = "no parameter value changes it: a Fourier coefficient is a nonzero constant"
        method += (
            "; a Fourier coefficient the same at the file's values and at every point is taken as constant: "
            f"wrong with probability <= {bound}"
        )
    else:
        effect = f"on it, {decision.when_zero}"
        method += (
            "; not 0 at the file's values (exact), and no Fourier coefficient is constant (each differs between "
            "points; certain): it is 0 only on a proper algebraic subset of the parameter values (where every "
            "Fourier coefficient vanishes, perhaps at no physical point), whose equations are not computed"
        )
    return Condition(decision.id, decision.statement, "", effect, at_file, method)


def _values(products, values) -> dict:
    """The nonzero Fourier coefficients of the products at parameter values: {(product, monomial): value}."""
    out = {}
    for i, x in enumerate(products):
        element, na = x.at(values), x.R.na
        for monom, c in element.p.terms():
            out[i, tuple(e - s for e, s in zip(monom[:na], element.shift)) + tuple(monom[na:])] = c
    return out


def _remark1(dyn, lin):
    """J, or R1(q1)^T J where Remark 1 applies (first joint revolute, m = 2, q_b = q1)."""
    theta = dyn.first_joint_angle
    if theta is not None and dyn.m == 2 and lin.q_b == (dyn.q[0],):
        c, s = sympy.cos(theta), sympy.sin(theta)
        return sympy.Matrix([[c, s], [-s, c]]) * dyn.J
    return dyn.J


def _converted(exprs) -> list:
    """Expressions (polynomials in sines, cosines and symbols) as (ring, element) pairs."""
    exprs = [sympy.expand(x) for x in exprs]
    exprs = [x for x in exprs if x != 0]
    if not exprs:
        return []
    M = Minors(sympy.Matrix([exprs]))
    return [(M.R, row) for row in M.A[0]]


def _derivatives(M, symbols) -> list:
    """d x/d s for every entry x of M and s of ``symbols``, in the ring."""
    pairs = _converted(list(M))
    return [(R, R.diff(p, s)) for R, p in pairs for s in symbols if s in R.symbol_gen or s in R.angles]


def _range_minors(JT, v) -> list:
    """The (m+1)-minors of [J^T v] (n x (m + 1)) as ring elements: v in the range of J^T."""
    A = sympy.Matrix.hstack(JT, v).T  # (m + 1, n): its column selections are the rows of [J^T v]
    if all(x == 0 for x in v):
        return []
    minors = Minors(A)
    n, k = A.shape[1], A.shape[0]
    return [(minors.R, minors.det(columns)) for columns in combinations(range(n), k)]


def _dependence(x, s) -> list:
    """N' D - N D' (' = d/ds) of a quotient N/D: zero exactly where N/D is free of s."""
    if s not in x.R.symbol_gen and s not in x.R.angles:
        return []
    R = x.R
    return [(R, R.diff(x.num, s) * x.den - x.num * R.diff(x.den, s))]


def _coefficients(R, p, ring) -> list:
    """The Fourier coefficients of the ring element p as polynomials of ``ring`` (`_Parameters`),
    real and imaginary parts apart: p = 0 at a parameter point exactly where all vanish."""
    if not isinstance(R, FlintRing) or R.phase is not None:
        raise NotTrigonometricPolynomial("coefficients outside the Gaussian rationals, or angle offsets")
    where = {R.na + i: ring.index[s] for i, s in enumerate(R.poly_symbols) if s in ring.index}
    groups: dict = {}
    for monom, c in p.p.terms():
        key = tuple(e for i, e in enumerate(monom) if i not in where)
        powers = [0] * len(ring.symbols)
        for i, k in where.items():
            powers[k] = monom[i]
        groups.setdefault(key, {})[tuple(powers)] = c
    return [ring.ctx.from_dict(terms) for terms in groups.values()]


class _Parameters:
    """The polynomials in the parameters (FLINT's, over QQ), their values in the file."""

    def __init__(self, values, positive, nonnegative):
        self.symbols = sorted(values, key=str)
        self.index = {s: i for i, s in enumerate(self.symbols)}
        self.values = [values[s] for s in self.symbols]
        self.ctx = flint.fmpq_mpoly_ctx.get(tuple(f"x{i}" for i in range(max(1, len(self.symbols)))), "lex")
        self.positive, self.nonnegative = positive, nonnegative

    def expr(self, p) -> sympy.Expr:
        return sympy.Add(
            *(
                sympy.Rational(int(c.p), int(c.q)) * sympy.Mul(*(s**e for s, e in zip(self.symbols, m)))
                for m, c in p.to_dict().items()
            )
        )

    def at_file(self, p) -> bool:
        """Whether p vanishes at the file's values (exact)."""
        return self.expr(p).xreplace(dict(zip(self.symbols, self.values))) == 0

    def text(self, p) -> str:
        """p = 0 written with integer coefficients, its first term positive."""
        content = p.content() if hasattr(p, "content") else None
        expr = sympy.factor_terms(self.expr(p / content if content else p))
        expr = -expr if expr.could_extract_minus_sign() else expr
        return f"{expr} = 0"

    def never_zero(self, f) -> str | None:
        """Why f cannot vanish for a physical robot, or None: every term of one sign, each a
        product of positive or non-negative parameters (or of even powers), one of them of
        positive parameters only."""
        terms = f.to_dict()
        if len({c > 0 for c in terms.values()}) > 1:
            return None
        signed = self.positive | self.nonnegative
        strict = False
        for monom in terms:
            if any(e % 2 and s not in signed for s, e in zip(self.symbols, monom)):
                return None
            strict = strict or all(e == 0 or s in self.positive for s, e in zip(self.symbols, monom))
        return "never 0 for masses > 0, inertias >= 0, gravity > 0" if strict else None


def _divides(f, p) -> bool:
    try:
        p / f
    except DomainError:
        return False
    return True


def _conditions(decision, coefficients, singular, ring) -> list[Condition]:
    """The components of the zero set of ``coefficients`` that change the decision (module docstring)."""
    basis = _linear_basis(coefficients, ring)
    if not basis:
        return []  # the decision holds for every parameter value
    at_file = all(ring.at_file(b) for b in basis)
    if all(b.total_degree() == 0 for b in basis):
        return []  # a nonzero constant: the decision fails for every parameter value
    components, excluded, method = _components(basis, singular, ring)
    if at_file:
        components = [c for c in components if all(ring.at_file(f) for f in c)]
    effect = (
        f"the file's values lie on it; off it, {decision.when_nonzero}" if at_file else f"on it, {decision.when_zero}"
    )
    return [
        Condition(
            decision.id,
            decision.statement,
            " and ".join(ring.text(f) for f in component),
            effect,
            at_file,
            method,
            tuple(f"{ring.text(f)}: {why}" for f, why in excluded),
        )
        for component in components
    ]


def _linear_basis(polys, ring) -> list:
    """A basis of the rational span of ``polys``, in reduced row echelon form over their monomials."""
    monomials = sorted({m for p in polys for m in p.to_dict()}, reverse=True)
    if not monomials:
        return []
    column = {m: i for i, m in enumerate(monomials)}
    rows = [[0] * len(monomials) for _ in polys]
    for row, p in zip(rows, polys):
        for m, c in p.to_dict().items():
            row[column[m]] = c
    reduced, rank = flint.fmpq_mat(rows).rref()
    return [ring.ctx.from_dict({m: x for m, x in zip(monomials, reduced.table()[i]) if x}) for i in range(rank)]


#: Most branches of the splitting of a system by the factors of its equations (`_split`); past it
#: the system is reported as it is.
MAX_BRANCHES = 64


def _components(basis, singular, ring) -> tuple[list[tuple], list[tuple], str]:
    """The components of V(basis) that a physical robot can reach, as tuples of irreducible
    polynomials; the factors dropped with the reason; how they were found.

    V(basis) = V(g) and V(basis / g), g the gcd: the hypersurfaces of g's factors, and the
    components of the cofactors, split by the factors of their equations (`_split`)."""
    g = functools.reduce(lambda a, b: a.gcd(b), basis)
    components, excluded = [], []

    def reachable(f):
        why = ring.never_zero(f) or (_SINGULAR if singular and all(_divides(f, c) for c in singular) else None)
        if why:
            excluded.append((f, why))
        return why is None

    factors = [_monic(f) for f, _ in g.factor()[1]] if g.total_degree() > 0 else []
    components = [(f,) for f in factors if reachable(f)]
    cofactors = [b / g for b in basis]
    method = "exact: the gcd of the Fourier coefficients, factored"
    if all(c.total_degree() > 0 for c in cofactors):
        split = _split(cofactors, reachable, [0])
        if split is None:
            components.append(tuple(cofactors))
            method += f"; the other equations not split (over {MAX_BRANCHES} branches): all must hold"
        else:
            known = {str(f) for f in factors}
            components += [c for c in split if not {str(f) for f in c} & known and _consistent(c, ring)]
            method += (
                "; the other components by the factors of their equations, each of at most "
                f"{MAX_GROEBNER_TERMS} terms checked for a common zero by a Groebner basis"
            )
    return components, list({str(f): (f, why) for f, why in excluded}.values()), method


_SINGULAR = "det (5) = 0 identically there: not admissible"


def _split(gens, reachable, spent) -> list[tuple] | None:
    """The components of V(gens) as tuples of monic irreducible polynomials sorted by their text:
    a reducible equation branches on its factors (those a robot can reach); None past
    MAX_BRANCHES."""
    spent[0] += 1
    if spent[0] > MAX_BRANCHES:
        return None
    gens = list(_unique(_monic(g) for g in gens if g != 0))
    if any(g.total_degree() == 0 for g in gens):
        return []
    for i, g in enumerate(gens):
        factors = [_monic(f) for f, _ in g.factor()[1]]
        if len(factors) == 1 and factors[0] == g:
            if not reachable(g):
                return []
            continue
        out = []
        for f in factors:
            if not reachable(f):
                continue
            rest = [h for j, h in enumerate(gens) if j != i and not _divides(f, h)]
            found = _split([f, *rest], reachable, spent)
            if found is None:
                return None
            out += found
        return _minimal(out)
    return [tuple(sorted(gens, key=str))]


def _monic(f):
    return f / f.leading_coefficient()


def _unique(polys):
    return {str(f): f for f in polys}.values()


def _minimal(components) -> list[tuple]:
    """The components, each once, without those that contain another's equations (a subset)."""
    keyed = {tuple(map(str, c)): c for c in components}
    return [c for k, c in keyed.items() if not any(set(d) < set(k) for d in keyed)]


#: Largest system (terms of all its equations) whose consistency `_consistent` checks.
MAX_GROEBNER_TERMS = 200


def _consistent(component, ring) -> bool:
    """Whether the equations have a common complex zero (their reduced Groebner basis is not
    [1]); a single equation always has, and a system of more than MAX_GROEBNER_TERMS terms is
    kept unchecked."""
    if len(component) == 1 or sum(len(f) for f in component) > MAX_GROEBNER_TERMS:
        return True
    exprs = [ring.expr(f) for f in component]
    return list(sympy.groebner(exprs, *ring.symbols, order="grevlex", domain=QQ).exprs) != [1]


def _signs(robot) -> tuple[set, set]:
    """The parameters that are positive (a link's mass, gravity) and non-negative (an inertia),
    as the robot file's checks make them."""
    positive, nonnegative = set(), set()
    for joint in robot.joints or ():
        mass, inertia = sympy.sympify(joint.link.mass), sympy.sympify(joint.link.inertia)
        positive |= {mass} if mass.is_Symbol else set()
        nonnegative |= {inertia} if inertia.is_Symbol else set()
    gravity = sympy.sympify(robot.gravity)
    if robot.plane == "vertical" and gravity.is_Symbol:
        positive.add(gravity)
    return positive, nonnegative
