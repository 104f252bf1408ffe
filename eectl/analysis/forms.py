"""Special second-order forms, Sect. 3.

The form is decided from the dependencies of f~ and G~ themselves:
triangular (11)-(12) when f~ depends on (q_a, q_a') only and G~ on q_a only,
Caplygin (16)-(17) when moreover f~ = 0.  Assumption 1, Props. 1-2 and
Cases 1-2 are reported as reasons; they are sufficient, so a model can
reach a form without them.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from itertools import combinations

import sympy

from eectl.analysis.linearization import Linearization
from eectl.model.memo import per_object
from eectl.model.trigform import depends_on, determinant_is_zero, is_zero
from eectl.store.results import Reason


@dataclass(frozen=True)
class FormResult:
    """Form of the reduced model (8)-(9) for one partition."""

    form: str  # "caplygin", "triangular" or "general"
    assumption1: bool
    assumption1_detail: str
    reasons: tuple[Reason, ...]
    summary: str


@functools.lru_cache(maxsize=256)
def in_range_of_JT(J: sympy.ImmutableMatrix, v: sympy.ImmutableMatrix) -> bool:
    """Whether v(q, q') lies in R(J^T) identically: every (m+1)-minor of [J^T v] vanishes
    (remembered: c and e are tested once per robot, not once per partition)."""
    A = sympy.Matrix.hstack(J.T, v)
    n, m = J.shape[1], J.shape[0]
    return all(determinant_is_zero(A.extract(list(rows), list(range(m + 1)))) for rows in combinations(range(n), m + 1))


def assumption1(lin: Linearization) -> tuple[bool, str]:
    """Assumption 1: L and J independent of q_b, using Remark 1 when it applies."""
    dyn = lin.dynamics
    q_b = lin.q_b
    if depends_on(dyn.B, q_b) or depends_on(dyn.e, q_b):
        return False, "B or e depends on q_b (q_b is not cyclic)"
    relaxed = (
        (
            f"{RELAXED}: the potential U depends on q_b (so the Lagrangian does), its gradient e does not; "
            "Props. 1-2 use c and e only"
        )
        if depends_on(sympy.Matrix([dyn.potential]), q_b)
        else None
    )
    if not depends_on(dyn.J, q_b):
        return True, relaxed or "B, e and J do not depend on q_b"
    theta = dyn.first_joint_angle
    if theta is not None and dyn.m == 2 and q_b == (dyn.q[0],):
        # Remark 1: end-effector velocities in a frame rotated with link 1.
        R_T = sympy.Matrix([[sympy.cos(theta), sympy.sin(theta)], [-sympy.sin(theta), sympy.cos(theta)]])
        if not depends_on(R_T * dyn.J, q_b):
            remark = "J depends on q_b, but the rotated J^ = R1(q1)^T J of Remark 1 does not"
            return True, f"{relaxed}; {remark}" if relaxed else f"B and e do not depend on q_b; {remark}"
    return False, "J depends on q_b"


#: How the detail of Assumption 1 starts when it holds only for e, not for the potential U: the
#: paper asks the Lagrangian L = T - U to be free of q_b (a vertical slider as q_b: U is linear in it).
RELAXED = "relaxed: B, e and J, not U, are free of q_b"


@per_object(maxsize=64)
def _symmetric_derivatives(dyn, k: int) -> bool:
    """(15) for the column k of B: db_ik/dq_j = db_jk/dq_i for all i < j (remembered per robot:
    the partitions share the columns)."""
    B, q = dyn.B, dyn.q
    return all(is_zero(B[i, k].diff(q[j]) - B[j, k].diff(q[i])) for i in range(dyn.n) for j in range(i + 1, dyn.n))


def classify(lin: Linearization) -> FormResult:
    """Decide the form of (8)-(9) and the conditions of Props. 1-2 for a partition."""
    dyn = lin.dynamics
    q_b, dq_b = lin.q_b, lin.dq_b
    f, G = lin.f_entries, lin.G_entries  # decided in the ring, without their sympy forms
    a1, a1_detail = assumption1(lin)
    c_second = sympy.ImmutableMatrix(dyn.c - dyn.c.xreplace({d: 0 for d in dq_b}))  # c'' of Sect. 3
    eq15 = all(_symmetric_derivatives(dyn, k) for k in lin.passive)
    c_in_range = in_range_of_JT(dyn.J, dyn.c)
    e_in_range = in_range_of_JT(dyn.J, dyn.e)
    G_on_qa = not depends_on(G, q_b)
    f_on_qa = not depends_on(f, q_b + dq_b)
    f_zero = all(is_zero(x) for x in f)
    JT = dyn.input_map
    reasons = (
        Reason(
            "assumption1",
            "Assumption 1, relaxed: B, e and J (not the potential U) do not depend on q_b"
            if a1_detail.startswith(RELAXED)
            else "Assumption 1: the Lagrangian and J do not depend on q_b",
            a1,
        ),
        Reason("prop1.13", f"Prop. 1, condition (13): c'' is in the range of {JT}", in_range_of_JT(dyn.J, c_second)),
        Reason("case1.15", "Case 1, condition (15): db_ik/dq_j = db_jk/dq_i for q_k in q_b", eq15),
        Reason("case1.c''=0", "Case 1: c does not depend on dq_b (c'' = 0)", all(is_zero(x) for x in c_second)),
        Reason("case2", f"Case 2: c is in the range of {JT}", c_in_range),
        Reason("prop2.18", f"Prop. 2, conditions (18): c and e are in the range of {JT}", c_in_range and e_in_range),
        Reason("def.11-12", "f~ depends on (q_a, dq_a) only and G~ on q_a only, as in (11)-(12)", f_on_qa and G_on_qa),
        Reason("def.16-17", "f~ = 0 and G~ depends on q_a only, as in (16)-(17)", f_zero and G_on_qa),
    )
    if f_zero and G_on_qa:
        form = "caplygin"
    elif f_on_qa and G_on_qa:
        form = "triangular"
    else:
        form = "general"
    if form == "general":
        culprits = [
            name
            for name, bad in [("f~ depends on q_b or dq_b", not f_on_qa), ("G~ depends on q_b", not G_on_qa)]
            if bad
        ]
        summary = "general: " + " and ".join(culprits)
    else:
        summary = _summary(form, {r.id: r.holds for r in reasons})
    return FormResult(form, a1, a1_detail, reasons, summary)


def _summary(form, holds):
    """One sentence naming the result that decides a special form."""
    if holds["assumption1"]:
        if form == "caplygin" and holds["prop2.18"]:
            return "Caplygin: Assumption 1 and Prop. 2 (18) hold"
        if form == "triangular" and holds["prop1.13"]:
            case = "Case 1" if holds["case1.15"] else ("Case 2" if holds["case2"] else "(13)")
            return f"triangular: Assumption 1 and Prop. 1 (13) hold, by {case}; f~ is not zero"
    name = "Caplygin" if form == "caplygin" else "triangular"
    return (
        f"{name}: read off f~ and G~ (definition (16)-(17) or (11)-(12)); "
        "Assumption 1 does not hold, so Props. 1-2 do not apply"
    )
