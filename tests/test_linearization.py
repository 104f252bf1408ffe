"""Partial feedback linearization, Sect. 2: (5)-(9) on the full model."""

from pathlib import Path

import numpy as np
import pytest

from eectl.analysis.linearization import linearize, passive_choices, singular_set
from eectl.model.numeric import lambdify
from eectl.model.trigform import is_zero


def _full_model_accelerations(dyn, lin, q, dq, u):
    """q'' of the full model (3) under the feedback F of (7)."""
    B, h = lambdify([dyn.B, dyn.c + dyn.e], dyn.q + dyn.dq)(*q, *dq)
    J, F = lambdify([dyn.J, lin.F], dyn.q + dyn.dq + lin.u)(*q, *dq, *u)
    return np.linalg.solve(B, J.T @ F.ravel() - h.ravel())


@pytest.mark.parametrize("name", ["ppr", "prr", "ppr_explicit"])
def test_feedback_7_gives_qdd_a_equal_u(dynamics, name):
    dyn = dynamics(name)
    rng = np.random.default_rng(3)
    for passive in passive_choices(dyn.n, dyn.m):
        lin = linearize(dyn, passive)
        reduced = lambdify([lin.f_tilde, lin.G_tilde], dyn.q + dyn.dq)
        for _ in range(5):
            q, dq, u = rng.uniform(-1, 1, dyn.n), rng.uniform(-1, 1, dyn.n), rng.uniform(-1, 1, dyn.m)
            qdd = _full_model_accelerations(dyn, lin, q, dq, u)
            fq, Gq = reduced(*q, *dq)
            assert np.allclose(qdd[list(lin.active)], u, atol=1e-10)
            # and q_b'' is the f~ + G~ u of (9)
            assert np.allclose(qdd[list(lin.passive)], fq.ravel() + Gq @ u, atol=1e-10)


def test_tilde_matrices_of_6_give_the_same_f_and_G(dynamics):
    """f~ and G~ from T(q) of (6) and the formula (9) equal the direct solution of (4)."""
    dyn = dynamics("prr")
    lin = linearize(dyn, (0,))
    a, b = list(lin.active), list(lin.passive)
    order = a + b
    T = lin.T()
    B = dyn.B.extract(order, order)
    h = (dyn.c + dyn.e).extract(order, [0])
    JT = dyn.J.T.extract(order, list(range(dyn.m)))
    Bt, ht, JTt = T * B, T * h, T * JT
    m = dyn.m
    assert all(is_zero(x) for x in Bt[:m, m:])  # (6) block-diagonalizes B
    Baa, Bbb = Bt[:m, :m], Bt[m:, m:]
    Ja_T_inv = JTt[:m, :].inv()
    f9 = Bbb.inv() * (JTt[m:, :] * Ja_T_inv * ht[:m, :] - ht[m:, :])
    G9 = Bbb.inv() * JTt[m:, :] * Ja_T_inv * Baa
    point = {s: v for s, v in zip(dyn.q + dyn.dq, [0.3, -0.7, 1.1, 0.2, -0.4, 0.9])}
    for mine, paper in [(lin.f_tilde, f9), (lin.G_tilde, G9)]:
        assert np.allclose(
            np.array(mine.subs(point).evalf(), dtype=float), np.array(paper.subs(point).evalf(), dtype=float)
        )


def test_ppr_rank_condition_5(dynamics):
    """Sect. 3.2, derived: q_b = q1 fails where sin q3 = 0, q_b = q2 where cos q3 = 0.

    The paper prints these two sets the other way round (see tests/data/paper_reference.toml).
    """
    dyn = dynamics("ppr")
    ranges = [(-np.pi, np.pi)] * 3
    s1 = singular_set(linearize(dyn, (0,)), ranges)
    s2 = singular_set(linearize(dyn, (1,)), ranges)
    assert s1["equation"] == "sin(q3) = 0"
    assert np.allclose(s1["solutions"]["q3"], [-np.pi, 0, np.pi])
    assert s2["equation"] == "cos(q3) = 0"
    assert np.allclose(s2["solutions"]["q3"], [-np.pi / 2, np.pi / 2])
    # q_b = q3: (5) never fails (its determinant is the constant -(a3 - a4 l) ... here 2/3 up to sign)
    assert linearize(dyn, (2,)).rank_det.free_symbols == set()


def test_each_partition_is_linearized_once_per_process():
    """analyze, steer and report of one robot share one derivation and one linearization
    per partition (issue 10, part 3): equal robots give the same objects back."""
    from eectl.analysis.linearization import linearize
    from eectl.model.dynamics import derive
    from eectl.model.robot import load_robot

    path = Path(__file__).resolve().parent.parent / "robots" / "prr.toml"
    first, second = derive(load_robot(path)), derive(load_robot(path))
    assert first is second
    assert linearize(first, (0,)) is linearize(second, (0,))
    assert linearize(first, (0,)) is not linearize(first, (1,))
    assert derive(load_robot(path), symbolic=True) is not first
