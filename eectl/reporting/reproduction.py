"""The paper's printed values beside what eectl computes now (the report's Reproduction section).

``eectl/data/paper_reference.toml`` holds every value the paper prints for the
PPR (Sect. 3.2, 4.2, 6, 6.1) and the PRR (Sect. 3.1, 4.1), each beside an
independent derivation made outside eectl, with the recorded cause of each
difference.  Here every one of those values is computed again with eectl's own
API and documents -- `derive`, `linearize`, `psi_matrix`, the partitions of
``analysis.json``, the cycles of ``steer.json`` -- and compared with the
printed one *exactly* (sympy, Fourier normal form), or within the file's
tolerance for the numbers of Sect. 6.1.

The file is trusted data shipped with eectl, so its strings are parsed with
``sympy.sympify`` (with real symbols); robot files never are.

Which robot files are used (all from the folder of the reported robot file):

- ``ppr.toml`` (numeric, the Sect. 6.1 values) for the ``.num`` entries, the
  forms, verdicts and singular sets (its ``analysis.json``) and Sect. 6.1
  (its ``steer.json``);
- ``ppr_explicit.toml`` with ``symbolic=True`` for B, c, J, alpha, beta, g~
  and psi in a1..a4, l;
- the chain of ``ppr.toml`` with its link masses, the centre of mass and the
  central inertia of link 3 made symbols (m1, m2, m3, d3, I3) for the a_i of
  Sect. 3.2 in terms of masses;
- ``ppr_sect61_variant.toml`` for the variant column of Sect. 6.1;
- ``prr.toml`` numeric (Sect. 3.1 values) and symbolic (its parameters m_i,
  l_i, d_i, I_i) for the PRR.
"""

from __future__ import annotations

import tomllib
from dataclasses import replace
from importlib.resources import files
from pathlib import Path

import numpy as np
import sympy

from eectl.analysis.controllability import psi_matrix
from eectl.analysis.forms import classify
from eectl.analysis.linearization import linearize
from eectl.defaults import GRID
from eectl.errors import BadInputError
from eectl.model.dynamics import derive
from eectl.model.expressions import parse_expression
from eectl.model.robot import load_robot
from eectl.model.trigform import is_zero
from eectl.pipeline import cached_analysis, cached_steer
from eectl.store.cache import Cache
from eectl.store.results import SteerResult
from eectl.store.schema import REPRODUCTION

#: The robot files each paper robot's reproduction needs (in the reported file's folder).
FILES = {"ppr": ("ppr.toml", "ppr_explicit.toml", "ppr_sect61_variant.toml"), "prr": ("prr.toml",)}
#: The joint types (or, for an explicit model, None) those files must have: the paper's robots.
SHAPES = {
    "ppr.toml": ("prismatic", "prismatic", "revolute"),
    "ppr_explicit.toml": None,
    "ppr_sect61_variant.toml": ("prismatic", "prismatic", "revolute"),
    "prr.toml": ("prismatic", "revolute", "revolute"),
}


def paper_robot(path) -> str | None:
    """The robot of the paper (``"ppr"`` or ``"prr"``) whose reproduction a robot file's report carries:
    the file must be one of the files that reproduction reads (by name; their content is checked there)."""
    return next((paper for paper, names in FILES.items() if Path(path).name in names), None)


def _mismatch(folder: Path, paper: str) -> str | None:
    """Why the files of ``paper`` in ``folder`` are not the paper's robots (coordinates q1, q2, q3 and
    the joint types of Sect. 3.1 / 3.2), or None if they are."""
    for name in FILES[paper]:
        try:
            robot = load_robot(folder / name)
        except BadInputError as error:
            return str(error)
        types = None if robot.joints is None else tuple(j.type for j in robot.joints)
        if robot.coordinates != ("q1", "q2", "q3") or types != SHAPES[name]:
            return f"{name} is not the paper's {paper.upper()}: it needs the coordinates q1, q2, q3" + (
                f" and {', '.join(SHAPES[name])} joints" if SHAPES[name] else " (an explicit model)"
            )
    return None


NAMES = "q1 q2 q3 dq1 dq2 dq3 a1 a2 a3 a4 a5 l l2 l3 m1 m2 m3 d2 d3 I2 I3".split()
SYMBOLS = {name: sympy.Symbol(name, real=True) for name in NAMES}
S = SYMBOLS


def reference_path():
    return files("eectl") / "data" / "paper_reference.toml"


def load_reference() -> dict:
    """The reference file: ``entry``, ``partition`` and ``sect61`` tables."""
    return tomllib.loads(reference_path().read_text(encoding="utf-8"))


def parse(text):
    """A value of the reference file: an expression, a (nested) list, or a claim."""
    if text in ("True", "False"):
        return text == "True"
    return sympy.sympify(text, locals=SYMBOLS)


def same(a, b) -> bool:
    """Exact equality of two values (expressions, vectors, matrices or claims)."""
    if isinstance(a, bool) or isinstance(b, bool):
        return a is b
    a = sympy.Matrix(a) if isinstance(a, list) else sympy.sympify(a)
    b = sympy.Matrix(b) if isinstance(b, list) else sympy.sympify(b)
    if isinstance(a, sympy.MatrixBase) or isinstance(b, sympy.MatrixBase):
        if not (isinstance(a, sympy.MatrixBase) and isinstance(b, sympy.MatrixBase)) or a.shape != b.shape:
            return False
        return all(is_zero(x) for x in a - b)
    return is_zero(a - b)


def same_zero_set(a, b) -> bool:
    """Whether two expressions have the same zero set because their ratio is a nonzero constant."""
    ratio = sympy.simplify(sympy.sympify(a) / sympy.sympify(b))
    return ratio.free_symbols == set() and ratio != 0


def shown(value) -> str:
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, sympy.MatrixBase):
        value = value.tolist() if value.cols > 1 else list(value)
    if isinstance(value, list):
        return "[" + ", ".join(shown(v) for v in value) + "]"
    return str(value)


class _Sources:
    """The dynamics, linearizations and documents the computed values come from (built lazily)."""

    def __init__(self, folder: Path, use_cache: bool):
        self.folder = Path(folder)
        self.use_cache = use_cache

    def path(self, name):
        return self.folder / f"{name}.toml"

    def robot(self, name):
        return load_robot(self.path(name))

    def analysis(self, name):
        return cached_analysis(self.path(name), grid=GRID, passive=None, symbolic=False, use_cache=self.use_cache)

    def steer(self, name):
        return cached_steer(self.path(name), use_cache=self.use_cache)

    def partition(self, name, qb):
        return self.analysis(name).partition(qb)

    def get_dyn(self, key):
        cache = self.__dict__.setdefault("_dyn", {})
        if key not in cache:
            base, symbolic = {
                "ppr": ("ppr", False),
                "ppr_explicit": ("ppr_explicit", True),
                "ppr_masses": ("ppr", True),
                "prr": ("prr", False),
                "prr_symbolic": ("prr", True),
            }[key]
            robot = self.robot(base)
            if key == "ppr_masses":
                robot = _with_symbolic_links(robot)
            cache[key] = derive(robot, symbolic=symbolic)
        return cache[key]

    def lin(self, key, qb):
        cache = self.__dict__.setdefault("_lin", {})
        if (key, qb) not in cache:
            dyn = self.get_dyn(key)
            cache[key, qb] = linearize(dyn, (dyn.q.index(S[qb]),))
        return cache[key, qb]

    def psi(self, key, qb):
        lin = self.lin(key, qb)
        return psi_matrix(lin, classify(lin).form)


def _with_symbolic_links(robot):
    """The PPR chain with m1, m2, m3 and link 3's d3 (centre of mass), I3 (central inertia) as symbols.

    Their values stay those of the file, so that the numeric model is unchanged.
    """
    joints, extra = [], []
    for i, joint in enumerate(robot.joints):
        link = replace(joint.link, mass=S[f"m{i + 1}"])
        extra.append((f"m{i + 1}", joint.link.mass.xreplace(robot.parameter_values)))
        if i == 2:
            link = replace(link, com=S["d3"], inertia=S["I3"])
            extra += [
                ("d3", joint.link.com.xreplace(robot.parameter_values)),
                ("I3", joint.link.inertia.xreplace(robot.parameter_values)),
            ]
        joints.append(replace(joint, link=link))
    return replace(robot, joints=tuple(joints), parameters=tuple(robot.parameters) + tuple(extra))


# ---------------------------------------------------------------------------- the computed values


def _g(src, key, qb, i):
    return src.lin(key, qb).G_tilde[0, i]


def _strip(expr, factor):
    """The constant coefficient of ``expr`` over ``factor`` (alpha, beta of (20)-(21))."""
    return sympy.cancel(sympy.simplify(expr / factor))


def _prr_a(B, q2, q3, l2):
    """a1..a5 of Sect. 3.1 read off an inertia matrix of the PRR's shape."""
    a3 = B[2, 2]
    a4 = (B[1, 2] - B[2, 2]) / (l2 * sympy.cos(q3))
    return {
        "a1": B[0, 0],
        "a2": B[1, 1] - 2 * B[1, 2] + B[2, 2],
        "a3": a3,
        "a4": a4,
        "a5": -(B[0, 1] - B[0, 2]) / sympy.sin(q2),
    }


def _equation(partition):
    """The singular-set function of a partition's rank condition (``"expr = 0"``).

    The text comes from analysis.json (possibly from the cache): it is read by the
    robot-file grammar, never by sympify.
    """
    return parse_expression(partition.singular_set.removesuffix(" = 0"), SYMBOLS)


def _printed_prr_c_numeric(src, entries):
    """The printed c of Sect. 3.1 with the printed a_i and the file's parameter values."""
    robot = src.robot("prr")
    a = {S[k]: parse(entries[f"prr.{k}"]["printed"]) for k in ("a1", "a2", "a3", "a4", "a5")}
    c = sympy.Matrix(parse(entries["prr.c"]["printed"])).xreplace(a)
    return sympy.ImmutableMatrix(c.xreplace(robot.parameter_values))


def _from_printed_fg(src, entries):
    """psi of (28) from the printed f~, g~1 and g~2 = 0 of Sect. 4.1 (eectl's psi_matrix on them)."""
    lin = src.lin("prr", "q1")
    printed = replace(
        lin,
        f_entries=(parse(entries["prr.4.1.f"]["printed"]),),
        G_entries=((parse(entries["prr.4.1.g1"]["printed"]), parse(entries["prr.4.1.g2"]["printed"])),),
    )
    return psi_matrix(printed, "triangular")


def _verdict_holds(partition, j, k, generic=True):
    return partition.stlc.pair(j, k).verdict in (("holds", "holds generically") if generic else ("holds",))


def _reason(partition, rid):
    return partition.reason(rid).holds


def _computations(src, entries):
    """id -> (function giving eectl's value now, where it comes from)."""
    q1, q2, q3, l2 = S["q1"], S["q2"], S["q3"], S["l2"]
    s3, c3 = sympy.sin(q3), sympy.cos(q3)
    dyn = src.get_dyn
    prr_a_sym = lambda: _prr_a(dyn("prr_symbolic").B, q2, q3, l2)  # noqa: E731
    prr_a_num = lambda: _prr_a(dyn("prr").B, q2, q3, 1)  # noqa: E731
    ppr_b = lambda: dyn("ppr_masses").B  # noqa: E731
    expl, num = "ppr_explicit.toml, symbolic", "ppr.toml"
    table = {
        "ppr.B": (lambda: dyn("ppr_explicit").B, f"derive({expl}).B"),
        "ppr.c": (lambda: list(dyn("ppr_explicit").c), f"derive({expl}).c"),
        "ppr.J": (lambda: dyn("ppr_explicit").J, f"derive({expl}).J"),
        "ppr.a1": (lambda: ppr_b()[0, 0], "B11 of the ppr.toml chain with symbolic m_i, d3, I3"),
        "ppr.a2": (lambda: ppr_b()[1, 1], "B22 of the ppr.toml chain with symbolic m_i, d3, I3"),
        "ppr.a3": (lambda: ppr_b()[2, 2], "B33 of the ppr.toml chain with symbolic m_i, d3, I3"),
        "ppr.a4": (lambda: sympy.cancel(ppr_b()[1, 2] / c3), "B23 / cos q3 of the same chain"),
        "ppr.c_in_range_JT": (
            lambda: _reason(src.partition("ppr", "q2"), "case2") and all(x == "0" for x in src.analysis("ppr").e),
            "analysis.json of ppr.toml: reason case2 (c in R(J^T)) and e = 0",
        ),
        "ppr.alpha1": (
            lambda: _strip(_g(src, "ppr_explicit", "q2", 0), sympy.tan(q3)),
            f"g~1 / tan q3, q_b = q2, {expl}",
        ),
        "ppr.beta1": (lambda: _strip(_g(src, "ppr_explicit", "q2", 1), 1 / c3), f"g~2 cos q3, q_b = q2, {expl}"),
        "ppr.alpha2": (
            lambda: _strip(_g(src, "ppr_explicit", "q1", 0), 1 / sympy.tan(q3)),
            f"g~1 tan q3, q_b = q1, {expl}",
        ),
        "ppr.beta2": (lambda: _strip(_g(src, "ppr_explicit", "q1", 1), 1 / s3), f"g~2 sin q3, q_b = q1, {expl}"),
        "ppr.alpha1.num": (lambda: _strip(_g(src, "ppr", "q2", 0), sympy.tan(q3)), f"g~1 / tan q3, q_b = q2, {num}"),
        "ppr.beta1.num": (lambda: _strip(_g(src, "ppr", "q2", 1), 1 / c3), f"g~2 cos q3, q_b = q2, {num}"),
        "ppr.alpha2.num": (lambda: _strip(_g(src, "ppr", "q1", 0), 1 / sympy.tan(q3)), f"g~1 tan q3, q_b = q1, {num}"),
        "ppr.beta2.num": (lambda: _strip(_g(src, "ppr", "q1", 1), 1 / s3), f"g~2 sin q3, q_b = q1, {num}"),
        "ppr.eq20.f": (lambda: src.lin("ppr_explicit", "q2").f_tilde[0], f"f~, q_b = q2, {expl}"),
        "ppr.eq20.g1": (lambda: _g(src, "ppr_explicit", "q2", 0), f"g~1, q_b = q2, {expl}"),
        "ppr.eq20.g2": (lambda: _g(src, "ppr_explicit", "q2", 1), f"g~2, q_b = q2, {expl}"),
        "ppr.eq21.f": (lambda: src.lin("ppr_explicit", "q1").f_tilde[0], f"f~, q_b = q1, {expl}"),
        "ppr.eq21.g1": (lambda: _g(src, "ppr_explicit", "q1", 0), f"g~1, q_b = q1, {expl}"),
        "ppr.eq21.g2": (lambda: _g(src, "ppr_explicit", "q1", 1), f"g~2, q_b = q1, {expl}"),
        "ppr.eq20.g1.num": (lambda: _g(src, "ppr", "q2", 0), f"g~1, q_b = q2, {num}"),
        "ppr.eq20.g2.num": (lambda: _g(src, "ppr", "q2", 1), f"g~2, q_b = q2, {num}"),
        "ppr.eq21.g1.num": (lambda: _g(src, "ppr", "q1", 0), f"g~1, q_b = q1, {num}"),
        "ppr.eq21.g2.num": (lambda: _g(src, "ppr", "q1", 1), f"g~2, q_b = q1, {num}"),
        "ppr.singular_set.qb=q1": (
            lambda: _equation(src.partition("ppr", "q1")),
            "analysis.json of ppr.toml, q_b = q1: rank_condition.equation",
        ),
        "ppr.singular_set.qb=q2": (
            lambda: _equation(src.partition("ppr", "q2")),
            "analysis.json of ppr.toml, q_b = q2: rank_condition.equation",
        ),
        "ppr.singular_set.eq20": (
            lambda: _equation(src.partition("ppr", "q2")),
            "analysis.json of ppr.toml, q_b = q2: rank_condition.equation",
        ),
        "ppr.singular_set.eq21": (
            lambda: _equation(src.partition("ppr", "q1")),
            "analysis.json of ppr.toml, q_b = q1: rank_condition.equation",
        ),
        "ppr.one_feedback_always_defined": (
            lambda: (
                not (
                    set(src.partition("ppr", "q1").rank_condition.solutions["q3"])
                    & set(src.partition("ppr", "q2").rank_condition.solutions["q3"])
                )
            ),
            "analysis.json of ppr.toml: the singular q3 of q_b = q1 and of q_b = q2 are disjoint",
        ),
        "ppr.assumption1.qb=q1": (
            lambda: src.partition("ppr", "q1").assumption1,
            "analysis.json of ppr.toml, q_b = q1: assumption1",
        ),
        "ppr.caplygin.qb=q1": (
            lambda: src.partition("ppr", "q1").form == "caplygin",
            "analysis.json of ppr.toml, q_b = q1: form",
        ),
        "ppr.assumption1.qb=q2": (
            lambda: src.partition("ppr", "q2").assumption1,
            "analysis.json of ppr.toml, q_b = q2: assumption1",
        ),
        "ppr.caplygin.qb=q2": (
            lambda: src.partition("ppr", "q2").form == "caplygin",
            "analysis.json of ppr.toml, q_b = q2: form",
        ),
        "ppr.4.2.cond1": (lambda: src.psi("ppr_explicit", "q2")[0, 1], f"psi_12 of (27), q_b = q2, {expl}"),
        "ppr.4.2.cond1.num": (lambda: src.psi("ppr", "q2")[0, 1], f"psi_12 of (27), q_b = q2, {num}"),
        "ppr.4.2.cond2": (lambda: sympy.diff(_g(src, "ppr_explicit", "q2", 0), q1), f"d g~1 / d q1, q_b = q2, {expl}"),
        "ppr.4.2.conclusion.eq20": (
            lambda: _verdict_holds(src.partition("ppr", "q2"), 1, 2, generic=False),
            "analysis.json of ppr.toml, q_b = q2: (29) with j = 1, k = 2 holds wherever defined",
        ),
        "ppr.4.2.conclusion.eq21": (
            lambda: _verdict_holds(src.partition("ppr", "q1"), 1, 2, generic=False),
            "analysis.json of ppr.toml, q_b = q1: (29) with j = 1, k = 2 holds wherever defined",
        ),
        "prr.B": (lambda: dyn("prr_symbolic").B, "derive(prr.toml, symbolic).B (in m_i, l_i, d_i, I_i)"),
        "prr.c": (lambda: list(dyn("prr_symbolic").c), "derive(prr.toml, symbolic).c"),
        "prr.c1": (lambda: dyn("prr_symbolic").c[0], "derive(prr.toml, symbolic).c[1]"),
        "prr.c2": (lambda: dyn("prr_symbolic").c[1], "derive(prr.toml, symbolic).c[2]"),
        "prr.c3": (lambda: dyn("prr_symbolic").c[2], "derive(prr.toml, symbolic).c[3]"),
        "prr.J": (lambda: dyn("prr_symbolic").J, "derive(prr.toml, symbolic).J"),
        **{
            f"prr.a{i}": (lambda i=i: sympy.simplify(prr_a_sym()[f"a{i}"]), "read off B of prr.toml, symbolic")
            for i in range(1, 6)
        },
        **{
            f"prr.a{i}.num": (lambda i=i: sympy.simplify(prr_a_num()[f"a{i}"]), "read off B of prr.toml")
            for i in range(1, 6)
        },
        "prr.eq15": (
            lambda: _reason(src.partition("prr", "q1"), "case1.15"),
            "analysis.json of prr.toml, q_b = q1: reason case1.15",
        ),
        "prr.c_indep_dq1": (
            lambda: _reason(src.partition("prr", "q1"), "case1.c''=0"),
            "analysis.json of prr.toml, q_b = q1: reason case1.c''=0",
        ),
        "prr.assumption1.qb=q1": (
            lambda: src.partition("prr", "q1").assumption1,
            "analysis.json of prr.toml, q_b = q1: assumption1",
        ),
        "prr.eq19.f": (lambda: src.lin("prr", "q1").f_tilde[0], "f~, q_b = q1, prr.toml"),
        "prr.eq19.f.from_printed_c": (
            lambda: linearize(replace(dyn("prr"), c=_printed_prr_c_numeric(src, entries)), (0,)).f_tilde[0],
            "f~ of linearize() on prr.toml's B, J with the printed c",
        ),
        "prr.eq19.g1": (lambda: _g(src, "prr", "q1", 0), "g~1, q_b = q1, prr.toml"),
        "prr.eq19.g2": (lambda: _g(src, "prr", "q1", 1), "g~2, q_b = q1, prr.toml"),
        "prr.singular_surface": (
            lambda: _equation(src.partition("prr", "q1")),
            "analysis.json of prr.toml, q_b = q1: rank_condition.equation",
        ),
        "prr.triangular.qb=q1": (
            lambda: src.partition("prr", "q1").form == "triangular",
            "analysis.json of prr.toml, q_b = q1: form",
        ),
        "prr.4.1.f": (lambda: src.lin("prr", "q1").f_tilde[0], "f~, q_b = q1, prr.toml"),
        "prr.4.1.g1": (lambda: _g(src, "prr", "q1", 0), "g~1, q_b = q1, prr.toml"),
        "prr.4.1.g2": (lambda: _g(src, "prr", "q1", 1), "g~2, q_b = q1, prr.toml"),
        "prr.4.1.cond1": (lambda: src.psi("prr", "q1")[0, 1], "psi_12 of (27), q_b = q1, prr.toml"),
        "prr.4.1.cond1.from_printed_fg": (
            lambda: _from_printed_fg(src, entries)[0, 1],
            "psi_12 of (28) from the printed f~, g~",
        ),
        "prr.4.1.cond2": (lambda: src.psi("prr", "q1")[1, 1], "psi_22 of (27), q_b = q1, prr.toml"),
        "prr.4.1.cond2.from_printed_fg": (
            lambda: _from_printed_fg(src, entries)[1, 1],
            "psi_22 of (28) from the printed f~, g~",
        ),
        "prr.4.1.equilibria": (
            lambda: all(is_zero(x.subs({d: 0 for d in dyn("prr").dq})) for x in src.lin("prr", "q1").f_tilde),
            "f~(q, 0) of prr.toml, q_b = q1",
        ),
        "prr.4.1.conclusion": (
            lambda: _verdict_holds(src.partition("prr", "q1"), 2, 1),
            "analysis.json of prr.toml, q_b = q1: (28) with j = 2, k = 1 holds (generically)",
        ),
    }
    return table


def _in_eectl_symbols(entry, text, entries):
    """A value of the file, with the PRR's printed a_i definitions substituted where eectl's
    symbolic PRR is in m_i, l_i, d_i, I_i (B and c of Sect. 3.1)."""
    value = parse(text)
    if entry["id"] in ("prr.B", "prr.c", "prr.c1", "prr.c2", "prr.c3"):
        a = {S[k]: parse(entries[f"prr.{k}"]["printed"]) for k in ("a1", "a2", "a3", "a4", "a5")}
        value = sympy.Matrix(value).xreplace(a) if isinstance(value, list) else value.xreplace(a)
    return value


def _entry_rows(src, reference, robot):
    entries = {e["id"]: e for e in reference["entry"]}
    table = _computations(src, entries)
    rows = []
    for entry in reference["entry"]:
        if entry["robot"] != robot:
            continue
        compute, source = table[entry["id"]]
        value = compute()
        printed = _in_eectl_symbols(entry, entry["printed"], entries)
        derived = _in_eectl_symbols(entry, entry["derived"], entries)
        is_set = "singular_set" in entry["id"] or entry["id"] == "prr.singular_surface"
        compare = same_zero_set if is_set else same
        if isinstance(value, list) and not isinstance(printed, list):
            value = sympy.Matrix(value)
        rows.append(
            {
                "id": entry["id"],
                "section": entry["section"],
                "equation": entry["equation"],
                "quantity": entry["quantity"],
                "parameters": entry["parameters"],
                "printed": entry["printed"],
                "computed": shown(value),
                "source": source,
                "comparison": "same zero set (ratio a nonzero constant)" if is_set else "exact",
                "reproduced": bool(compare(printed, value)),
                "agrees_with_reference": bool(compare(derived, value)),
                "recorded_reproduced": entry["reproduced"],
                "note": entry["note"],
            }
        )
    return rows


def _partition_rows(src, reference, robot):
    """The file's [[partition]] derivations (not printed in the paper) against eectl's, field by field."""
    groups = [("ppr_explicit", ""), ("ppr", "_num")] if robot == "ppr" else [("prr", "")]
    rows = []
    for ref in reference["partition"]:
        if ref["robot"] != robot:
            continue
        qb = ref["qb"]
        for key, suffix in groups:
            lin = src.lin(key, qb)
            psi = psi_matrix(lin, classify(lin).form)
            values = {
                "det5": lin.rank_det,
                "f": lin.f_tilde[0],
                "g1": lin.G_tilde[0, 0],
                "g2": lin.G_tilde[0, 1],
                "psi11": psi[0, 0],
                "psi12": psi[0, 1],
                "psi22": psi[1, 1],
            }
            source = f"{key}.toml" + (", symbolic" if key == "ppr_explicit" else "")
            for field, value in values.items():
                if field + suffix in ref:
                    rows.append(_partition_row(ref, field + suffix, value, source))
        partition = src.partition(robot, qb)
        for field, value, derived in [
            ("assumption1", partition.assumption1, ref["assumption1"]),
            ("form", partition.form, ref["form"].split()[0].lower()),
            ("cond26_generic", partition.stlc.verdict in ("holds", "holds generically"), ref["cond26_generic"]),
        ]:
            rows.append(
                {
                    "robot": robot,
                    "qb": qb,
                    "qa": ref["qa"],
                    "field": field,
                    "reference": str(ref[field]),
                    "computed": str(value),
                    "agrees": value == derived,
                    "source": f"analysis.json of {robot}.toml",
                }
            )
    return rows


def _partition_row(ref, field, value, source):
    return {
        "robot": ref["robot"],
        "qb": ref["qb"],
        "qa": ref["qa"],
        "field": field,
        "reference": ref[field],
        "computed": shown(value),
        "agrees": bool(same(parse(ref[field]), value)),
        "source": source,
    }


def sect61_values(steer: SteerResult) -> dict:
    """U2*, U1*, the largest |change of q_b'| of Fig. 4 and qbar_b (change of q_b along BC and DA)."""
    cycle = steer.cycles[0]
    delta = cycle.delta
    columns = steer.trajectory()
    t, qb = columns["t"], columns[steer.passive[0]]
    at = lambda time: float(qb[int(np.argmin(np.abs(t - time)))])  # noqa: E731
    t0 = cycle.t0
    qbar = (at(t0 + 2 * delta) - at(t0 + delta)) + (at(t0 + 4 * delta) - at(t0 + 3 * delta))
    return {
        "ppr.6.1.U2_star": cycle.U[1],
        "ppr.6.1.U1_star": cycle.U[0],
        "ppr.fig4.max_velocity_change": max(abs(x) for x in steer.velocity_curve.velocity_change),
        "ppr.6.1.qbar2": qbar,
    }


def _sect61_rows(src, reference):
    stated = sect61_values(src.steer("ppr"))
    variant = sect61_values(src.steer("ppr_sect61_variant"))
    rows = []
    for entry in reference["sect61"]:
        key = entry["id"]
        rows.append(
            {
                "id": key,
                "section": entry["section"],
                "equation": entry["equation"],
                "quantity": entry["quantity"],
                "printed": entry["printed"],
                "tolerance": entry["tolerance"],
                "computed": stated[key],
                "variant": variant[key],
                "reproduced": abs(stated[key] - entry["printed"]) <= entry["tolerance"],
                "variant_reproduces": abs(variant[key] - entry["printed"]) <= entry["tolerance"],
                "agrees_with_reference": abs(stated[key] - entry["derived"]) <= 1e-9
                and abs(variant[key] - entry["variant"]) <= 1e-9,
                "recorded_reproduced": entry["reproduced"],
                "note": entry["note"],
            }
        )
    return rows


def reproduction(robot: str, folder, use_cache: bool = True) -> dict:
    """The Reproduction section's data for a robot of the paper (``"ppr"`` or ``"prr"``).

    Returns
    -------
    dict
        ``robot``, ``entries`` (one row per printed value), ``partitions``
        (the file's derivations of every partition against eectl's),
        ``sect61`` (PPR only), ``missing`` (robot files that were not found)
        and ``counts``; or, when files are missing or are not the paper's
        robots, only ``robot``, ``missing`` and ``mismatch`` (why).
    """
    folder = Path(folder)
    missing = [name for name in FILES[robot] if not (folder / name).exists()]
    if missing:
        return {"robot": robot, "missing": missing}
    mismatch = _mismatch(folder, robot)
    if mismatch:
        return {"robot": robot, "missing": [], "mismatch": mismatch}
    content = reference_path().read_bytes() + b"".join((folder / name).read_bytes() for name in FILES[robot])
    cache = Cache(enabled=use_cache)
    key = cache.key("reproduction", content, {"robot": robot})
    result = cache.get(key, REPRODUCTION)
    if result is None:
        result = _reproduce(robot, folder, use_cache)
        cache.put(key, result)
    return result


def _reproduce(robot, folder, use_cache):
    reference = load_reference()
    src = _Sources(folder, use_cache)
    entries = _entry_rows(src, reference, robot)
    partitions = _partition_rows(src, reference, robot)
    sect61 = _sect61_rows(src, reference) if robot == "ppr" else []
    return {
        "robot": robot,
        "missing": [],
        "entries": entries,
        "partitions": partitions,
        "sect61": sect61,
        "counts": {
            "printed": len(entries) + len(sect61),
            "reproduced": sum(r["reproduced"] for r in entries) + sum(r["reproduced"] for r in sect61),
            "agree_with_reference": sum(r["agrees_with_reference"] for r in entries + sect61),
            "partition_fields": len(partitions),
            "partition_fields_agree": sum(r["agrees"] for r in partitions),
        },
    }
