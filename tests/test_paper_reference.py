"""eectl's derivation against eectl/data/paper_reference.toml.

That file holds, for every value the paper prints in Sect. 3.1-4.2, the printed
value and an independent derivation (sympy from the Lagrangian, outside eectl),
with section, equation and the cause of each difference.  These tests check that
(a) eectl derives the independently derived values, exactly, and (b) the
file's own "reproduced" flags agree with an exact comparison.
"""

import tomllib
from pathlib import Path

import pytest
import sympy

from eectl.analysis.controllability import psi_matrix
from eectl.analysis.forms import classify
from eectl.analysis.linearization import linearize
from eectl.model.trigform import is_zero

DATA = tomllib.loads((Path(__file__).resolve().parent.parent / "eectl" / "data" / "paper_reference.toml").read_text())
NAMES = "q1 q2 q3 dq1 dq2 dq3 a1 a2 a3 a4 a5 l l2 l3 m1 m2 m3 d2 d3 I2 I3".split()
SYMBOLS = {name: sympy.Symbol(name, real=True) for name in NAMES}
# Numeric parameter sets named in the file (Sect. 6.1 for the PPR, Sect. 3.1 for the PRR)
VALUES = {
    "ppr": {"a1": 3, "a2": 2, "a3": sympy.Rational(4, 3), "a4": 1, "l": 2},
    "prr": {
        "a1": 3,
        "a2": sympy.Rational(9, 4),
        "a3": sympy.Rational(5, 4),
        "a4": sympy.Rational(1, 2),
        "a5": sympy.Rational(3, 2),
        "l2": 1,
        "l3": 1,
    },
}


def parse(text):
    """A value of the data file (expression, or nested list of expressions)."""
    return sympy.sympify(text, locals=SYMBOLS)


def numeric(robot, expr):
    subs = {SYMBOLS[k]: v for k, v in VALUES[robot].items()}
    if isinstance(expr, list):
        return [numeric(robot, x) for x in expr]
    return sympy.sympify(expr).subs(subs)


def same(a, b):
    a, b = sympy.Matrix(a) if isinstance(a, list) else a, sympy.Matrix(b) if isinstance(b, list) else b
    if isinstance(a, sympy.MatrixBase):
        return a.shape == b.shape and all(is_zero(x) for x in a - b)
    return is_zero(a - b)


EXPRESSIONS = [e for e in DATA["entry"] if e["printed"] not in ("True", "False")]


@pytest.mark.parametrize("entry", EXPRESSIONS, ids=lambda e: e["id"])
def test_reproduced_flags_agree_with_an_exact_comparison(entry):
    if entry["id"].startswith("ppr.singular_set") or entry["id"] == "prr.singular_surface":
        # sets are given by an expression whose zero set they are: compare zero sets via the ratio
        printed, derived = parse(entry["printed"]), parse(entry["derived"])
        ratio = sympy.simplify(printed / derived)
        assert (ratio.free_symbols == set()) == entry["reproduced"]
        return
    assert same(parse(entry["printed"]), parse(entry["derived"])) == entry["reproduced"]
    if not entry["reproduced"]:
        assert entry["note"], "every difference must record its cause"


PARTITIONS = DATA["partition"]


@pytest.mark.parametrize("ref", PARTITIONS, ids=lambda p: f"{p['robot']}-qb={p['qb']}")
def test_eectl_derives_the_independent_reference(dynamics, ref):
    dyn = dynamics(ref["robot"])
    passive = (int(ref["qb"][1]) - 1,)
    lin = linearize(dyn, passive)
    form = classify(lin)
    assert form.assumption1 == ref["assumption1"]
    expected_form = ref["form"].split()[0].lower().replace("č", "c")
    assert form.form == expected_form
    suffix = "_num" if ref["robot"] == "ppr" else ""
    get = (lambda key: parse(ref[key + suffix])) if suffix else (lambda key: numeric("prr", parse(ref[key])))
    assert same(lin.rank_det, get("det5"))
    assert same(lin.f_tilde[0], numeric(ref["robot"], parse(ref["f"])))
    assert same(lin.G_tilde[0, 0], get("g1"))
    assert same(lin.G_tilde[0, 1], get("g2"))
    psi = psi_matrix(lin, form.form)
    for (j, k), key in {(0, 0): "psi11", (0, 1): "psi12", (1, 1): "psi22"}.items():
        assert same(psi[j, k], get(key)), key


def test_ppr_alpha_beta_as_printed_formulas(dynamics):
    """Sect. 3.2, eqs. (20)-(21): G~ = (alpha1 tan q3, beta1 sec q3) for q_b = q2 and
    (alpha2 cot q3, beta2 csc q3) for q_b = q1, in a1..a4, l (explicit model, symbolic)."""
    dyn = dynamics("ppr_explicit", symbolic=True)
    entries = {e["id"]: parse(e["printed"]) for e in DATA["entry"]}
    q3 = SYMBOLS["q3"]
    g20 = linearize(dyn, (1,)).G_tilde
    g21 = linearize(dyn, (0,)).G_tilde
    assert same(g20[0, 0], entries["ppr.alpha1"] * sympy.tan(q3))
    assert same(g20[0, 1], entries["ppr.beta1"] / sympy.cos(q3))
    assert same(g21[0, 0], entries["ppr.alpha2"] / sympy.tan(q3))
    assert same(g21[0, 1], entries["ppr.beta2"] / sympy.sin(q3))


def test_ppr_alpha_beta_exact_rationals(dynamics):
    """With the Sect. 6.1 values alpha1, beta1, alpha2, beta2 = 5/3, -2/9, 3/5, 2/15 exactly."""
    dyn = dynamics("ppr")
    q3 = SYMBOLS["q3"]
    expected = {e["id"]: parse(e["derived"]) for e in DATA["entry"] if e["id"].endswith(".num")}
    g20 = linearize(dyn, (1,)).G_tilde
    g21 = linearize(dyn, (0,)).G_tilde
    s3, c3 = sympy.sin(q3), sympy.cos(q3)
    coefficients = {
        "ppr.alpha1.num": sympy.cancel(g20[0, 0] * c3 / s3),
        "ppr.beta1.num": sympy.cancel(g20[0, 1] * c3),
        "ppr.alpha2.num": sympy.cancel(g21[0, 0] * s3 / c3),
        "ppr.beta2.num": sympy.cancel(g21[0, 1] * s3),
    }
    for key, value in coefficients.items():
        assert value.is_Rational and value == expected[key], key


def test_prr_coriolis_vector_is_the_derived_one_not_the_printed_one(dynamics):
    entry = next(e for e in DATA["entry"] if e["id"] == "prr.c")
    dyn = dynamics("prr")
    assert same(list(dyn.c), numeric("prr", parse(entry["derived"])))
    assert not same(list(dyn.c), numeric("prr", parse(entry["printed"])))
