"""Sect. 4: psi_jk (27) against the Lie brackets of (23)-(25), and condition (26) on grids."""

import numpy as np
import pytest
import sympy

from eectl.controllability import (
    accessibility_rank,
    lie_bracket,
    psi_general,
    psi_matrix,
    state_space,
    sweep_condition26,
)
from eectl.forms import classify
from eectl.linearization import linearize, passive_choices
from eectl.trigform import is_zero

CASES = [("ppr", p) for p in [(0,), (1,), (2,)]] + [("prr", p) for p in [(0,), (1,), (2,)]]


@pytest.mark.parametrize("name,passive", CASES)
def test_psi_27_is_the_bracket_g_j_f_g_k(dynamics, name, passive):
    """[g_j, [f, g_k]] = (0, ..., 0, psi_jk) at equilibria, computed from the bracket definition."""
    lin = linearize(dynamics(name), passive)
    psi = psi_general(lin)
    x, f, gs = state_space(lin)
    rest = {d: 0 for d in lin.dynamics.dq}
    n = lin.dynamics.n
    for j in range(2):
        for k in range(2):
            bracket = lie_bracket(gs[j], lie_bracket(f, gs[k], x), x).subs(rest)
            assert all(is_zero(v) for v in bracket[: 2 * n - 1])
            assert is_zero(bracket[2 * n - 1] - psi[j, k])


@pytest.mark.parametrize("name,passive", CASES)
def test_simplified_28_29_agree_with_27(dynamics, name, passive):
    lin = linearize(dynamics(name), passive)
    form = classify(lin).form
    assert all(is_zero(v) for v in psi_matrix(lin, form) - psi_general(lin))


def test_ppr_condition_29_holds_wherever_model_20_is_defined(dynamics):
    """Sect. 4.2: with q_b = q2, psi_11 = 0 and psi_12 = alpha1 / cos^2 q3 != 0 (alpha1 = 5/3)."""
    dyn = dynamics("ppr")
    lin = linearize(dyn, (1,))
    psi = psi_matrix(lin, "caplygin")
    q3 = dyn.q[2]
    assert psi[0, 0] == 0
    assert is_zero(psi[0, 1] - sympy.Rational(5, 3) / sympy.cos(q3) ** 2)
    ranges = [(-np.pi, np.pi)] * 3
    (r12, r21) = sweep_condition26(lin, psi, 201, ranges)
    assert (r12.j, r12.k) == (1, 2)
    # the grid of 201 points on [-pi, pi] contains q3 = +-pi/2, where (20) is undefined
    assert r12.fraction_singular == pytest.approx(2 / 201)
    assert r12.fraction_holds == pytest.approx(199 / 201)
    assert r12.verdict == "holds"
    assert r21.verdict == "inconclusive"


def test_prr_condition_28_is_inconclusive_in_the_papers_input_coordinates(dynamics):
    """Derived with the stated parameters, psi_11 and psi_22 are both generically nonzero,
    so (26) holds only on a thin set (the paper's Sect. 4.1 conclusion rests on its misprinted c)."""
    lin = linearize(dynamics("prr"), (0,))
    psi = psi_matrix(lin, "triangular")
    assert not is_zero(psi[0, 0]) and not is_zero(psi[1, 1])
    results = sweep_condition26(lin, psi, 101, [(-np.pi, np.pi)] * 3)
    assert all(r.verdict == "inconclusive" for r in results)
    # psi_22 vanishes on the lines q2 = +-pi/2 (2 of the 101 grid lines), psi_11 only on curves
    r12, r21 = results
    assert r21.fraction_holds == pytest.approx(2 / 101, abs=1e-3)
    assert r12.fraction_holds < 1e-3


@pytest.mark.parametrize("name", ["ppr", "prr"])
def test_accessibility_rank_is_full_at_sample_equilibria(dynamics, name):
    dyn = dynamics(name)
    for passive in passive_choices(dyn.n, dyn.m):
        lin = linearize(dyn, passive)
        ranks = accessibility_rank(lin, np.array([[0.1, 0.4, 0.7], [-0.3, 1.0, -1.2]]))
        assert ranks == [2 * dyn.n, 2 * dyn.n]
