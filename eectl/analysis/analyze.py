"""`eectl analyze`: robot -> dynamics -> every partition -> forms -> controllability.

The result is the JSON document ``analysis.json`` of the spec: plain strings,
numbers and lists, built once and never changed afterwards, so that it can be
cached and read back without sympy.
"""

from __future__ import annotations

import contextlib
from dataclasses import asdict, dataclass

import numpy as np
import sympy

from eectl.analysis import forked
from eectl.analysis.accessibility import accessibility_over_grid, accessibility_rank, model_of
from eectl.analysis.conditions import parameter_names, partition_conditions, symbolic_dynamics
from eectl.analysis.controllability import (
    brockett,
    condition_label,
    psi_matrix,
    psi_quotients,
    psi_vectors,
    search_psi,
    sweep_condition26,
    sweep_input_change,
    sweep_nonzero,
)
from eectl.analysis.forms import classify, in_range_of_JT
from eectl.analysis.linearization import linearize, minors_of, passive_choices, singular_set
from eectl.analysis.verdicts import NO_EQUILIBRIUM, VERDICTS, condition26, condition26_general, equilibria, input_change
from eectl.defaults import GRID
from eectl.model.dynamics import derive
from eectl.model.factoring import expression_size, short_numbers, worth_factoring
from eectl.model.memo import per_object
from eectl.model.numeric import lambdify, ring_on_grid
from eectl.model.robot import Robot
from eectl.model.trigform import SMALL_TERMS, Quotient, decision_method, flint_form, simple_factors, tidy
from eectl.model.trigring import NotTrigonometricPolynomial
from eectl.version import __version__

#: Fractions of each joint range at which the accessibility rank is sampled.
SAMPLE_FRACTIONS = (0.31, 0.57, 0.83)


@dataclass(frozen=True)
class AnalysisOptions:
    """The options of `eectl analyze` that change its result."""

    grid: int = GRID
    passive: tuple[str, ...] | None = None
    symbolic: bool = False
    conditions: bool = False  # the parameter conditions of every decision (`eectl.analysis.conditions`)

    def as_dict(self) -> dict:
        """The options as the document records them (``conditions`` only when asked for)."""
        d = asdict(self)
        d["passive"] = list(self.passive) if self.passive else None
        if not self.conditions:
            del d["conditions"]
        return d


def analyze(robot: Robot, options: AnalysisOptions, progress=lambda message, done=None: None) -> dict:
    """Run the whole analysis and return the ``analysis.json`` document.

    ``progress(message)`` names each step as it starts, ``progress(message, done)`` tells the
    fraction done of a long one (the partitions, the sweeps of the grid).
    """
    choices = _choices(robot, options.passive)
    progress(f"deriving the dynamics of {robot.name}")
    dyn = derive(robot, symbolic=options.symbolic)
    every = f"the {len(choices)} choices of q_b"
    processes, in_workers = forked.workers(len(choices)), False

    def one(number):
        names = [robot.coordinates[i] for i in choices[number - 1]]
        label = f"partition {number} of {len(choices)}: q_b = ({', '.join(names)})"

        def step(message, done=None):  # a worker tells its steps, not their fractions
            if not in_workers or done is None:
                progress(f"{label}: {message}", done)

        entry = _partition(robot, dyn, choices[number - 1], options, step)
        if options.conditions:
            step("the parameter conditions of its decisions")
            entry["parameter_conditions"] = [c.as_dict() for c in partition_conditions(robot, choices[number - 1])]
        return entry

    def model():  # B, c, e, J as the document prints them
        return {name: _matrix(M) for name, M in (("B", dyn.B), ("c", dyn.c), ("e", dyn.e), ("J", dyn.J))}

    numbers = range(1, len(choices) + 1)
    if options.conditions:
        progress("deriving the dynamics with the parameters as symbols (--conditions)")
        with contextlib.suppress(NotTrigonometricPolynomial):  # said per partition
            minors_of(symbolic_dynamics(robot))
    if processes > 1:
        _before_fork(dyn)
        in_workers = True
        progress(f"{every} in {processes} processes")
        partitions, printed = forked.forked_map(one, numbers, processes, meanwhile=model)
    else:
        progress(every, 0.0)
        partitions = []
        for number in numbers:
            partitions.append(one(number))
            progress(every, number / len(choices))
        printed = model()
    return {
        "eectl_version": __version__,
        "robot": robot.name,
        "title": robot.title,
        "source": robot.source,
        "robot_file": robot.path,
        "content_hash": robot.content_hash,
        "options": options.as_dict(),
        "n": dyn.n,
        "m": dyn.m,
        "inputs": list(robot.inputs),
        "coordinates": list(robot.coordinates),
        "velocities": [str(d) for d in dyn.dq],
        "parameters": {name: str(value) for name, value in robot.parameters},
        **({"condition_parameters": parameter_names(robot)} if options.conditions else {}),
        "plane": robot.plane,
        **printed,
        "partitions": partitions,
    }


def _before_fork(dyn) -> None:
    """Build what every partition uses before the workers fork, so that they inherit it instead of
    each building it again (0.4 s of a 3-joint chain's first partition): the minors of
    G = [J^T | B | h] for Cramer's rule on (4), the range tests of c and e (Sect. 3), the zero
    tests' method and the compiled model of the grid tests."""
    with contextlib.suppress(NotTrigonometricPolynomial):
        minors_of(dyn)
    in_range_of_JT(dyn.J, dyn.c)
    in_range_of_JT(dyn.J, dyn.e)
    _ring_method(dyn)
    model_of(dyn).ready()


def _choices(robot, passive):
    return passive_choices(robot.n, robot.m) if passive is None else [robot.passive_indices(passive)]


def _matrix(M) -> dict:
    shown = M.applyfunc(tidy)
    return {"str": _strings(shown), "latex": _latex(shown)}


def _expr(x) -> dict:
    return {"str": _str(x), "latex": _latex(x)}


#: Expressions of more nodes than this are written with their terms in sympy's internal order
#: (the printer's sorting of every sum takes minutes for f~ of a 5-joint chain) and are not
#: typeset: the str form in analysis.json is the full expression.
MAX_TYPESET_SIZE = 3000


def _large(x) -> bool:
    return expression_size(x) > MAX_TYPESET_SIZE


def _unsorted(x) -> bool:
    """Whether x is printed with its terms in sympy's internal order: when it is large, or has
    measured numbers (0.1181 -> 1181/10000, multiplied through a chain), where sorting the terms
    of every sum is most of the printing time and no help to a reader."""
    return _large(x) or not short_numbers(sympy.Tuple(*x) if isinstance(x, list) else x)


def _str(x) -> str:
    return sympy.sstr(x, order="none") if _unsorted(x) else str(x)


def _strings(M) -> list:
    return [[_str(x) for x in M.row(i)] for i in range(M.rows)]


def _latex(x) -> str:
    """LaTeX of an expression or matrix, an entry too large to typeset named by its size."""
    order = {"order": "none"} if _unsorted(x) else {}
    if not isinstance(x, sympy.MatrixBase):
        return sympy.latex(_typesettable(x), **order)
    return sympy.latex(x.applyfunc(_typesettable), **order)


def _typesettable(x):
    if not _large(x):
        return x
    return sympy.Symbol(rf"\text{{(an expression of {expression_size(x)} nodes: see its str form)}}")


def _partition(robot, dyn, passive, options, progress) -> dict:
    progress("partial feedback linearization (5)-(9)")
    lin = linearize(dyn, passive)
    entry = {
        "passive": list(lin.passive_names),
        "active": list(lin.active_names),
        "admissible": lin.admissible,
        "rank_condition": {
            "determinant": _expr(tidy(lin.rank_det)),
            **singular_set(lin, robot.ranges),
        },
    }
    if not lin.admissible:
        entry["note"] = "the rank condition (5) fails everywhere: no feedback (7) exists for this choice"
        return entry
    progress("forms, Sect. 3")
    form = classify(lin)
    # written over powers of the singular-set function, where that is their denominator
    base = lin.rank_det.as_independent(*dyn.q, as_Add=False)[1].as_content_primitive()[1]
    f_forms = [_reduced_entry(x, base, dyn.q) for x in lin.f_entries]
    G_forms = [[_reduced_entry(x, base, dyn.q) for x in row] for row in lin.G_entries]
    entry.update(
        {
            "assumption1": form.assumption1,
            "assumption1_detail": form.assumption1_detail,
            "form": form.form,
            "form_summary": form.summary,
            "reasons": [asdict(r) for r in form.reasons],
            "f_tilde": [text for text, _, _ in f_forms],
            "G_tilde": [[text for text, _, _ in row] for row in G_forms],
            "f_tilde_latex": _latex(sympy.ImmutableMatrix([[typeset] for _, typeset, _ in f_forms])),
            "G_tilde_latex": _latex(sympy.ImmutableMatrix([[typeset for _, typeset, _ in row] for row in G_forms])),
            "G_tilde_factors": [[factor for _, _, factor in row] for row in G_forms],
        }
    )
    input_change_method, psi_entries = None, {}
    r = dyn.n - dyn.m
    if r > 1:
        entry["stlc_input_change"] = _unavailable("the input change is worked out for n - m = 1 only")
    if dyn.m == 1 or (r > 1 and dyn.m < r + 1):
        entry["psi"] = None
        progress("controllability: the accessibility rank over a fixed grid")
        why = (
            "condition (26) pairs an input u_j with another u_k, and this robot has one input"
            if dyn.m == 1
            else f"Prop. 3 is stated for n - m = 1, and its generalization (README) needs m >= n - m + 1 inputs to "
            f"span the {r} passive directions besides u_j; this partition has m = {dyn.m}, n - m = {r}"
        )
        entry["stlc"] = {**_unavailable(why), "accessibility": _accessibility(lin, robot)}
        if r == 1:
            entry["stlc_input_change"] = _unavailable("an input change u = T v needs two inputs or more")
    elif r > 1:
        sweep = "psi~ (27) and the generalized condition (26) over the grid"
        progress(sweep)
        vectors = psi_vectors(lin)
        psi_entries = {f"{j + 1}{k + 1},{c + 1}": v[c] for (j, k), v in vectors.items() for c in range(r)}
        entry["psi"] = {f"{j + 1},{k + 1}": _str(list(v)) for (j, k), v in vectors.items()}
        done = lambda fraction: progress(sweep, fraction)  # noqa: E731
        entry["stlc"] = _stlc_general(robot, lin, vectors, options.grid, _structure(lin, robot), done)
    else:
        sweep = f"psi (27) and condition {condition_label(form.form)} over the grid"
        progress(sweep)
        psi = psi_matrix(lin, form.form)
        in_ring = psi_quotients(lin, form.form) or {}
        upper = {
            (j, k): in_ring[j, k][0] if (j, k) in in_ring else psi[j, k] for j in range(dyn.m) for k in range(j, dyn.m)
        }
        shown = {jk: _shown(x, base) for jk, x in upper.items()}
        entry["psi"] = {f"{j + 1},{k + 1}": text for (j, k), (text, _, _) in shown.items()}
        entry["psi_latex"] = {f"{j + 1},{k + 1}": _latex(typeset) for (j, k), (_, typeset, _) in shown.items()}
        psi_entries = {f"{j + 1}{k + 1}": x for (j, k), x in upper.items()}
        structure = _structure(lin, robot)
        entry["stlc"] = _stlc(robot, lin, psi, form.form, options.grid, structure, lambda f: progress(sweep, f))
        change = "(26) after an input change u = T v, over the grid"
        progress(change)
        entry["stlc_input_change"], input_change_method = _stlc_input_change(
            robot, lin, psi, options.grid, structure, lambda f: progress(change, f)
        )
    if large := _large_entries(lin, psi_entries, robot.ranges):
        entry["large_entries"] = large
    progress("Brockett's condition, Prop. 4")
    b = brockett(lin, form.form, robot.plane)
    entry["brockett"] = {"necessary_condition_holds": b.necessary_condition_holds, "verdict": b.verdict}
    entry["decisions"] = _decisions(dyn, lin, entry, b.method, input_change_method)
    return entry


def _decisions(dyn, lin, entry, brockett_method, input_change_method) -> dict:
    """Which method decided each kind of result of a partition (issue 10: every decision is exact
    or says how it was sampled)."""
    rank = entry["rank_condition"]
    if rank["equation"] is None:
        solutions = "exact: det (5) is a nonzero constant"
    elif rank["solutions"]:
        solutions = "numerical: the roots of det (5) by FFT and numpy.roots (about 1e-8 for a double root)"
    else:
        solutions = "not computed: det (5) depends on several coordinates (its equation is given)"
    return {
        # f~ and G~ are rational functions of these (Cramer's rule), in the same ring
        "zero_and_dependence_tests": _ring_method(dyn),
        "singular_set_solutions": solutions,
        "brockett": brockett_method,
        "stlc_verdict": "exact: psi_jj and psi_jk tested for identical zero in the Fourier ring; the exceptional set "
        "from the real factors of psi_jk (the grid gives the fractions only)"
        if entry["stlc"]["available"]
        else "not available (see stlc.explanation)",
        **({"stlc_input_change_verdict": input_change_method} if input_change_method else {}),
        **(
            {"accessibility": _accessibility_method(entry["stlc"]["accessibility"])}
            if "accessibility" in entry["stlc"]
            else {}
        ),
    }


def _accessibility_method(access) -> str:
    """How the accessibility verdict was decided (`accessibility.accessibility_over_grid`)."""
    if access.get("reason", "").startswith("exact"):
        return "exact: a conserved momentum, from the structure of B, U and J (accessibility.reason)"
    if "reason" in access:
        return (
            "sampled: numerical rank (singular values above 1e-7 of the terms' size) at the equilibria found by "
            "Newton's method on f~(q, 0) = 0, with the linearization's ad_f^k g (accessibility.reason)"
        )
    return (
        "sampled: numerical rank (singular values above 1e-7 of the size of the terms making psi~ up) of psi~ from "
        "solves of (4) and central differences, on a fixed grid of about 4096 configurations; 'not accessible' only "
        "for a linear model or a conserved momentum (exact)"
    )


#: Points of the grid on which the numerator of a large entry is sampled for its sign (per entry).
SIGN_POINTS = 40_000


def _large_entries(lin, psi, ranges) -> list[dict]:
    """The entries of f~, G~ and psi too large to read (more than SMALL_TERMS numerator terms),
    each with the simple factors of its numerator (`trigform.simple_factors`) and its sign over a
    grid of the ranges (`_numerator_sign`): where it vanishes (issue 10, part 4)."""
    entries = {f"f~_{i + 1}": x for i, x in enumerate(lin.f_entries)}
    entries |= {f"G~_{i + 1}{j + 1}": x for i, row in enumerate(lin.G_entries) for j, x in enumerate(row)}
    entries |= {f"psi_{jk}": x for jk, x in psi.items()}
    out = []
    for name, x in entries.items():
        ring, num = _in_ring(x)
        if num <= SMALL_TERMS:
            continue
        R, num = ring
        found, left = simple_factors(R, num)
        sign, points = _numerator_sign(lin.dynamics, R, num, ranges)
        out.append(
            {
                "entry": name,
                "terms": len(num),
                "factors": [_str(f if k == 1 else f**k) for f, k in found],
                "remaining_terms": left,
                "numerator_on_grid": sign,
                "grid_points": points,
            }
        )
    return out


def _in_ring(x) -> tuple[tuple | None, int]:
    """((FLINT ring, numerator), its number of terms) of a `Quotient` or of an expression a FLINT
    ring built; (None, 0) for any other."""
    known = (x.R, x.num) if isinstance(x, Quotient) else flint_form(x)
    return (None, 0) if known is None else (known[:2], len(known[1]))


def _numerator_sign(dyn, R, num, ranges) -> tuple[str, int]:
    """The sign of a numerator of the FLINT ring R over a grid of about SIGN_POINTS points of the
    ranges of the coordinates it depends on, and the points.  A change of sign between two grid
    points shows a zero inside the ranges (the numerator is continuous); one sign everywhere shows
    none at the grid points only.  A numerator with velocities (f~) is not sampled."""
    used = R.symbols_in(num)
    if used & set(dyn.dq):
        return "not sampled: it depends on the velocities", 0
    index = [i for i, q in enumerate(dyn.q) if q in used]
    per_axis = max(3, int(SIGN_POINTS ** (1 / len(index))))
    values, scale = ring_on_grid(R, num, [dyn.q[i] for i in index], [ranges[i] for i in index], per_axis)
    tolerance = 1e-9 * scale
    positive, negative = bool((values > tolerance).any()), bool((values < -tolerance).any())
    if positive and negative:
        sign = "changes sign: it vanishes inside the ranges"
    elif positive or negative:
        near = bool((abs(values) <= tolerance).any())
        sign = f"{'positive' if positive else 'negative'} at every grid point" + (
            " but some, where it is 0" if near else ""
        )
    else:
        sign = "0 at every grid point"
    return sign, values.size


def _reduced_entry(x, base, q) -> tuple[str, sympy.Expr, dict]:
    """An entry of f~ or G~ as (str form, what is typeset, its factors for (20)-(21))."""
    text, shown, parts = _shown(x, base)
    if parts is not None:
        return text, shown, {"coefficient": parts[0], "function": parts[1]}
    return text, shown, _factor(shown, q)


def _shown(x, base) -> tuple[str, sympy.Expr, tuple[str, str] | None]:
    """An entry of f~, G~ or psi as (str form, what is typeset, None).  A large ring quotient is
    written straight from the ring as content * (numerator)/(denominator) and is not typeset
    (issue 10: f~ of a 5-joint chain has thousands of terms); its (content, rest) come third."""
    if isinstance(x, Quotient) and x.large:
        content, rest = x.text()
        text = rest if content == "1" else f"{content}*{rest}"
        return text, sympy.Symbol(rf"\text{{(an expression of {x.terms} terms: see its str form)}}"), (content, rest)
    shown = tidy(x, base=base)
    return _str(shown), shown, None


@per_object(maxsize=8)
def _ring_method(dyn) -> str:
    """How the zero and dependence tests decide for this robot (the same for every partition)."""
    return decision_method(dyn.B, dyn.c, dyn.e, dyn.J)


def _factor(x, q) -> dict:
    """g~_i written as a constant coefficient times a function of q (for (20)-(21))."""
    coefficient, function = x.as_independent(*q, as_Add=False)
    return {"coefficient": _str(coefficient), "function": _str(function)}


def _stlc(robot, lin, psi, form, n_points, structure, done) -> dict:
    """Condition (26) for every ordered pair: the verdict from the structure of psi
    (`verdicts.condition26`), the fractions from the grid (``done(fraction)`` as it goes); the
    strongest pair is reported."""
    results = sweep_condition26(lin, psi, n_points, robot.ranges, done)
    det, coords, ranges, where, any_equilibrium = structure
    psi = psi.xreplace(lin.dynamics.parameters)
    rows = [
        (condition26(psi, r.j - 1, r.k - 1, det, coords, ranges) if any_equilibrium else NO_EQUILIBRIUM, r)
        for r in results
    ]
    return _stlc_entry(robot, lin, condition_label(form), rows, where)


def _stlc_general(robot, lin, vectors, n_points, structure, done) -> dict:
    """The generalized (26) for n - m > 1 (README): for each j, psi~_jj = 0 and the psi~_jk span
    R^(n - m); the verdict from the structure, the fraction from the grid (the first minor that
    is not identically zero; ``done(fraction)`` of the m sweeps as they go)."""
    dyn = lin.dynamics
    det, coords, ranges, where, any_equilibrium = structure
    vectors = {jk: v.xreplace(dyn.parameters) for jk, v in vectors.items()}
    rows = []
    for j in range(dyn.m):
        verdict, ks, minor = (
            condition26_general(vectors, j, dyn.m, det, coords, ranges)
            if any_equilibrium
            else (NO_EQUILIBRIUM, (), sympy.Integer(0))
        )
        k = ks[0] if ks else (j + 1) % dyn.m
        sweep = sweep_nonzero(lin, minor, j + 1, k + 1, n_points, robot.ranges, lambda f, j=j: done((j + f) / dyn.m))
        rows.append((verdict, sweep))
    r = dyn.n - dyn.m
    return _stlc_entry(
        robot, lin, f"(26) for n - m = {r}: psi~_jj = 0 and the psi~_jk (k != j) span R^{r}", rows, where
    )


def _stlc_entry(robot, lin, condition, rows, where) -> dict:
    """The ``stlc`` document from (verdict, grid result) per pair: the strongest verdict, then the
    largest fraction, then the smallest j."""
    verdict, best = min(rows, key=lambda row: (VERDICTS.index(row[0].verdict), -row[1].fraction_holds, row[1].j))
    samples = _sample_equilibria(robot, lin)
    ranks = accessibility_rank(lin, np.array(samples)) if samples else []
    return {
        "available": True,
        "condition": condition,
        "j": best.j,
        "k": best.k,
        "fraction_holds": best.fraction_holds,
        "fraction_singular": best.fraction_singular,
        "verdict": verdict.verdict,
        "exceptional_set": verdict.exceptional_set,
        "verdict_reason": verdict.reason,
        "equilibria": where,
        "grid": {
            "coordinates": list(best.coordinates),
            "points_per_coordinate": best.points_per_coordinate,
            "points": best.points,
        },
        "pairs": [
            {
                "j": g.j,
                "k": g.k,
                "fraction_holds": g.fraction_holds,
                "verdict": v.verdict,
                "exceptional_set": v.exceptional_set,
            }
            for v, g in rows
        ],
        "accessibility_rank": [
            {"q": [float(v) for v in point], "rank": rank, "state_dimension": 2 * lin.dynamics.n}
            for point, rank in zip(samples, ranks)
        ],
        "accessibility": _accessibility(lin, robot),
    }


def _unavailable(why: str) -> dict:
    return {"available": False, "verdict": "inconclusive", "explanation": why}


def _accessibility(lin, robot) -> dict:
    access = accessibility_over_grid(lin, robot.ranges)
    return {
        "generic_rank": access.generic_rank,
        "state_dimension": access.state_dimension,
        "fraction_full_rank": access.fraction_full,
        "points": access.points,
        "verdict": access.verdict,
        **({"reason": access.reason} if access.reason else {}),
    }


def _structure(lin, robot):
    """What the verdicts of a partition share: det (5) with the parameters' values, the
    coordinates, their ranges by symbol, and the equilibria (in words, and whether there is one)."""
    dyn = lin.dynamics
    det, coords, ranges = lin.rank_det.xreplace(dyn.parameters), list(dyn.q), dict(zip(dyn.q, robot.ranges))
    at_rest = [x.expr if lin.in_coordinates else x for x in lin.f_at_rest]  # from the ring where f~ is
    f0 = [x.xreplace(dyn.parameters) for x in at_rest]
    return (det, coords, ranges, *equilibria(f0, coords, ranges, det))


def _stlc_input_change(robot, lin, psi, n_points, structure, done) -> dict:
    """Condition (26) in the inputs v of u = T v: Psi indefinite (the argument is in the README);
    ``done(fraction)`` of the grid as it goes."""
    result = sweep_input_change(lin, psi, n_points, robot.ranges, done)
    det, coords, ranges, _, any_equilibrium = structure
    verdict = (
        input_change(
            psi.xreplace(lin.dynamics.parameters), det, coords, ranges, lambda: search_psi(lin, psi, robot.ranges)
        )
        if any_equilibrium
        else NO_EQUILIBRIUM
    )
    g = result.grid
    definite = 1.0 - g.fraction_singular - g.fraction_holds
    entry = {
        "available": True,
        "condition": "(26) for v, u = T v: Psi(q) indefinite",
        "j": 1,
        "k": 2,
        "fraction_holds": g.fraction_holds,
        "fraction_singular": g.fraction_singular,
        "verdict": verdict.verdict,
        "exceptional_set": verdict.exceptional_set,
        "verdict_reason": verdict.reason,
        "grid": {
            "coordinates": list(g.coordinates),
            "points_per_coordinate": g.points_per_coordinate,
            "points": g.points,
        },
        "T": [list(row) for row in result.T] if result.T else None,
        "sample_q": list(result.sample_q) if result.sample_q else None,
        "psi_at_sample": [list(row) for row in result.psi_at_sample] if result.psi_at_sample else None,
        "explanation": (
            f"Psi is definite or semidefinite at {100 * definite:.1f} % of the grid points: there the sufficient "
            "condition (26) cannot hold in any input coordinates; this does not show that STLC fails"
            if definite > 0
            else "Psi is indefinite wherever the model is defined"
        ),
    }
    if psi.shape[0] == 2:
        entry.update(_det_psi(psi))
    return entry, verdict.method


def _det_psi(psi) -> dict:
    """det Psi = psi_11 psi_22 - psi_12^2 in normal form; written in the psi_jk, with a note, where
    they are too large to multiply out for display (the grid evaluates them numerically either way)."""
    if not all(worth_factoring(x) and _in_ring(x)[1] <= SMALL_TERMS for x in psi):
        return {
            "det_psi": "psi11*psi22 - psi12**2",
            "det_psi_note": "not multiplied out: the entries of psi are too large to show",
        }
    return {"det_psi": str(tidy(psi[0, 0] * psi[1, 1] - psi[0, 1] ** 2))}


def _sample_equilibria(robot, lin):
    """A few configurations inside the ranges where the feedback (7) is defined."""
    det = lambdify([lin.rank_det.xreplace(lin.dynamics.parameters)], lin.dynamics.q)
    points = []
    for fraction in SAMPLE_FRACTIONS:
        q = [lo + fraction * (hi - lo) for lo, hi in robot.ranges]
        if abs(float(det(*q)[0])) > 1e-9:
            points.append(q)
    return points
