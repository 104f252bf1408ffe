"""Sect. 4: psi_jk (27) against the Lie brackets of (23)-(25), and condition (26) on grids."""

import numpy as np
import pytest
import sympy

from eectl.analysis.accessibility import accessibility_rank
from eectl.analysis.controllability import (
    lie_bracket,
    psi_general,
    psi_matrix,
    state_space,
    sweep_condition26,
)
from eectl.analysis.forms import classify
from eectl.analysis.linearization import linearize, passive_choices
from eectl.analysis.verdicts import condition26, input_change
from eectl.model.trigform import is_zero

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
    det, coords, ranges_by_q = lin.rank_det, list(dyn.q), dict(zip(dyn.q, ranges))
    # psi_12's zeros (none) lie inside the singular set cos q3 = 0: (26) holds wherever (20) is defined
    assert condition26(psi, 0, 1, det, coords, ranges_by_q).verdict == "holds"
    assert condition26(psi, 1, 0, det, coords, ranges_by_q).verdict == "inconclusive"


def test_prr_condition_28_is_inconclusive_in_the_papers_input_coordinates(dynamics):
    """Derived with the stated parameters, psi_11 and psi_22 are both generically nonzero,
    so (26) holds only on a thin set (the paper's Sect. 4.1 conclusion rests on its misprinted c)."""
    lin = linearize(dynamics("prr"), (0,))
    psi = psi_matrix(lin, "triangular")
    assert not is_zero(psi[0, 0]) and not is_zero(psi[1, 1])
    results = sweep_condition26(lin, psi, 101, [(-np.pi, np.pi)] * 3)
    ranges_by_q = dict(zip(lin.dynamics.q, [(-np.pi, np.pi)] * 3))
    for j, k in [(0, 1), (1, 0)]:
        verdict = condition26(psi, j, k, lin.rank_det, list(lin.dynamics.q), ranges_by_q)
        assert verdict.verdict == "inconclusive" and "thin set" in verdict.reason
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


# ----------------------------------------------------------------------------
# The input-change test (beyond Prop. 3): Psi indefinite <=> (26) holds for some u = T v

from pathlib import Path  # noqa: E402

from eectl.analysis.controllability import input_change_matrix, search_psi, sweep_input_change  # noqa: E402
from eectl.model.robot import load_robot  # noqa: E402

TEST_ROBOTS = Path(__file__).parent / "data" / "robots"


@pytest.mark.parametrize("name,passive", [("prr", (0,)), ("prr", (1,)), ("ppr", (2,))])
def test_T_puts_the_system_in_the_form_of_26(dynamics, name, passive):
    """T invertible, (T^T Psi T)_11 = 0 and (T^T Psi T)_12 != 0 at the sample point."""
    lin = linearize(dynamics(name), passive)
    psi = psi_matrix(lin, classify(lin).form)
    result = sweep_input_change(lin, psi, 61, [(-np.pi, np.pi)] * 3)
    T, P = np.array(result.T), np.array(result.psi_at_sample)
    # Psi at the sample point, recomputed from the symbolic psi
    point = dict(zip(lin.dynamics.q, result.sample_q))
    assert np.allclose(P, np.array(psi.subs(point).evalf(), dtype=float))
    assert abs(np.linalg.det(T)) > 1e-6
    P_new = T.T @ P @ T
    assert abs(P_new[0, 0]) <= 1e-12 * np.abs(P).max()
    assert abs(P_new[0, 1]) > 1e-3 * np.abs(P).max()


def test_prr_psi_is_indefinite_almost_everywhere_and_definite_on_an_open_part(dynamics):
    """Where (28) is inconclusive in the paper's inputs, a constant input change gives (26) on
    99.6 % of the grid; Psi is definite on a small open set, so the verdict is "holds on part",
    with a configuration where Psi is definite."""
    lin = linearize(dynamics("prr"), (0,))
    psi = psi_matrix(lin, "triangular")
    ranges = [(-np.pi, np.pi)] * 3
    result = sweep_input_change(lin, psi, 101, ranges)
    assert result.grid.fraction_holds > 0.99
    verdict = input_change(
        psi, lin.rank_det, list(lin.dynamics.q), dict(zip(lin.dynamics.q, ranges)), lambda: search_psi(lin, psi, ranges)
    )
    assert verdict.verdict == "holds on part"
    indefinite, witness = search_psi(lin, psi, ranges)
    P = np.array(psi.subs(dict(zip(lin.dynamics.q, witness))).evalf(), dtype=float)
    eig = np.linalg.eigvalsh(P)
    assert indefinite and ((eig > 0).all() or (eig < 0).all())


@pytest.mark.parametrize("passive", [(0,), (1,)])
def test_ppr_input_change_agrees_with_29(dynamics, passive):
    lin = linearize(dynamics("ppr"), passive)
    psi = psi_matrix(lin, "caplygin")
    ranges = [(-np.pi, np.pi)] * 3
    (r12, _) = sweep_condition26(lin, psi, 201, ranges)
    change = sweep_input_change(lin, psi, 201, ranges)
    ranges_by_q = dict(zip(lin.dynamics.q, ranges))
    verdict = input_change(psi, lin.rank_det, list(lin.dynamics.q), ranges_by_q, lambda: search_psi(lin, psi, ranges))
    assert verdict.verdict == condition26(psi, 0, 1, lin.rank_det, list(lin.dynamics.q), ranges_by_q).verdict == "holds"
    assert change.grid.fraction_holds == pytest.approx(r12.fraction_holds)


def test_definite_psi_is_inconclusive():
    robot = load_robot(TEST_ROBOTS / "definite_psi.toml")
    from eectl.model.dynamics import derive

    lin = linearize(derive(robot), (2,))
    psi = psi_matrix(lin, classify(lin).form)
    result = sweep_input_change(lin, psi, 21, robot.ranges)
    assert result.grid.fraction_holds == 0.0
    verdict = input_change(
        psi,
        lin.rank_det,
        list(lin.dynamics.q),
        dict(zip(lin.dynamics.q, robot.ranges)),
        lambda: search_psi(lin, psi, robot.ranges),
    )
    assert verdict.verdict == "inconclusive"
    assert result.T is None


def test_input_change_matrix_refuses_a_definite_psi():
    with pytest.raises(ValueError):
        input_change_matrix(np.array([[2.0, 0.5], [0.5, 1.0]]))
    T = input_change_matrix(np.array([[1.0, 0.0, 0.0], [0.0, -2.0, 0.0], [0.0, 0.0, 3.0]]))
    assert abs(np.linalg.det(T)) > 1e-9
    P = T.T @ np.diag([1.0, -2.0, 3.0]) @ T
    assert abs(P[0, 0]) < 1e-12 and abs(P[0, 1]) > 1e-6


def test_the_sampled_generic_rank_sees_full_rank_and_drops():
    """Brockett's rank test (Prop. 4) samples df/dq at random configurations: full rank where the
    rows are independent, the drop where they are proportional everywhere."""
    from types import SimpleNamespace

    from eectl.analysis.controllability import _generic_jacobian_rank

    q1, q2, q3 = sympy.symbols("q1 q2 q3", real=True)
    dyn = SimpleNamespace(q=(q1, q2, q3), n=3, parameters={})
    s = sympy.sin(q1 + q2)
    assert _generic_jacobian_rank(sympy.Matrix([s, sympy.cos(q3) * q1]), dyn) == 2
    assert _generic_jacobian_rank(sympy.Matrix([s, 2 * s + 0 * q3]), dyn) == 1
    assert _generic_jacobian_rank(sympy.Matrix([sympy.Integer(0), sympy.Integer(0)]), dyn) == 0


@pytest.mark.parametrize("seed,plane", [(0, "horizontal"), (1, "vertical"), (2, "horizontal"), (3, "vertical")])
def test_psi_formed_in_the_ring_is_the_sympy_derivation_and_the_numeric_solves(seed, plane, tmp_path, monkeypatch):
    """psi of (27)-(29) formed from the ring quotients f~, G~ (measured chains, axis offsets, both
    planes) equals the sympy derivative path exactly, and psi~ at rest from solves of (4) with
    central differences (accessibility.psi_numeric, an independent numeric route)."""
    from chains import random_chain

    import eectl.analysis.controllability as controllability
    from eectl.analysis.accessibility import psi_numeric
    from eectl.model.dynamics import derive
    from eectl.model.robot import load_robot

    text, _ = random_chain(np.random.default_rng(seed), 3, plane)
    (tmp_path / "chain.toml").write_text(text)
    dyn = derive(load_robot(tmp_path / "chain.toml"))
    q = np.random.default_rng(seed + 10).uniform(-1, 1, (dyn.n, 3))
    for passive in passive_choices(dyn.n, dyn.m):
        lin = linearize(dyn, passive)
        if not lin.admissible:
            continue
        form = classify(lin).form
        assert controllability.psi_quotients(lin, form) is not None  # the ring path is the one taken
        psi = psi_matrix(lin, form)
        with monkeypatch.context() as patch:
            patch.setattr(controllability, "psi_quotients", lambda *args: None)
            by_sympy = psi_matrix(lin, form)
        assert all(is_zero(sympy.together(a - b)) for a, b in zip(psi, by_sympy)), (passive, form)
        values = sympy.lambdify(dyn.q, psi, "numpy")
        numeric = psi_numeric(lin, q)[0]  # (pairs j <= k, points)
        for p in range(q.shape[1]):
            exact = np.array(values(*q[:, p]), dtype=float)
            pairs = [exact[j, k] for j in range(dyn.m) for k in range(j, dyn.m)]
            # central differences of step 1e-5: about 1e-10 relative to the entries' size
            assert numeric[:, p] == pytest.approx(pairs, rel=1e-6, abs=1e-6 * max(1.0, np.abs(pairs).max()))


def test_psi_is_written_over_the_lowest_power_of_the_determinant():
    """Where the numerator of psi is divisible by det (5) the ring divides it out.  For
    chain3_horizontal with q_b = q3, det (5) is c sin(beta), beta the angle between its two
    sliders' axes (a constant of the file): the sympy path wrote every entry over det^2, that is
    over 1 - cos(2 beta); psi_12 is over sin(beta) and psi_22 has no denominator but a number."""
    import tomllib
    from pathlib import Path

    from eectl.model.dynamics import derive
    from eectl.model.robot import load_robot

    path = Path(__file__).parents[1] / "benchmarks" / "chains" / "chain3_horizontal.toml"
    first, second = (sympy.Rational(str(j["axis"])) for j in tomllib.loads(path.read_text())["joints"][:2])
    lin = linearize(derive(load_robot(path)), (2,))
    beta = second - first
    assert lin.rank_det.as_independent(sympy.sin(beta))[1] == sympy.sin(beta)
    psi = psi_matrix(lin, classify(lin).form)
    assert sympy.fraction(psi[0, 0])[1] == 1 - sympy.cos(2 * beta)  # not divisible: stays over det^2
    assert sympy.fraction(psi[0, 1])[1] == sympy.sin(beta)
    assert sympy.fraction(psi[1, 1])[1].is_Integer


def test_symbolic_parameters_keep_the_sympy_form_of_psi():
    """With the parameters kept as symbols the ring does not cancel their common factors, so psi
    takes the sympy path: psi_12 of the PPR with q_b = q2 stays over (a2 l - a4) cos^2 q3, as the
    report's reproduction prints it (the ring's form was over (a2 l - a4)^2 cos^2 q3)."""
    from pathlib import Path

    from eectl.model.dynamics import derive
    from eectl.model.robot import load_robot

    robot = load_robot(Path(__file__).parents[1] / "robots" / "ppr_explicit.toml")
    lin = linearize(derive(robot, symbolic=True), (1,))
    psi12 = psi_matrix(lin, "caplygin")[0, 1]
    assert str(psi12) == "(2*a1*l - 2*a4)/((a2*l - a4)*cos(2*q3) + (a2*l - a4))"


def _indefinite_by_eigenvalues(P):
    """The decision of `_indefinite` before its shortcut: every point's eigenvalues."""
    eig = np.linalg.eigvalsh(P)
    scale = np.abs(eig).max(axis=-1)
    return (eig[..., 0] < -1e-9 * scale) & (eig[..., -1] > 1e-9 * scale)


@pytest.mark.parametrize("m", [2, 3, 4, 6])
def test_indefinite_decides_as_the_eigenvalues_do_with_fewer_of_them(m):
    """`_indefinite` computes eigenvalues only where `_surely_indefinite` does not decide, and
    decides every point as the full eigenvalue test does: random symmetric matrices, definite
    ones, and matrices V diag(l) V^T whose smallest eigenvalue sits at the test's threshold
    (-1e-9 of the scale, either side) or at the shortcut's margin (1e-6 of it)."""
    from eectl.analysis.controllability import _indefinite, _surely_indefinite

    rng = np.random.default_rng(m)
    A = rng.normal(size=(400, m, m))
    V = np.linalg.qr(rng.normal(size=(400, m, m)))[0]
    low = np.repeat([-0.5e-9, -2e-9, -1e-6, -3e-6, 1e-3, -0.3], 400 // 6 + 1)[:400]
    lam = np.concatenate([low[:, None], rng.uniform(0.1, 1.0, (400, m - 1))], axis=1)
    P = np.concatenate(
        [A + np.swapaxes(A, 1, 2), A @ np.swapaxes(A, 1, 2), (V * lam[:, None, :]) @ np.swapaxes(V, 1, 2)]
    )
    vals = {(j, k): P[:, j, k] for j in range(m) for k in range(j, m)}
    _, eig, indefinite = _indefinite(vals, np.zeros(len(P), bool), m)
    expected = _indefinite_by_eigenvalues(P)
    assert np.array_equal(indefinite, expected)
    assert 0 < expected[800:].sum() < 400  # the constructed ones fall on both sides of the threshold
    sure = _surely_indefinite(P)
    assert sure[:400].mean() > 0.5  # the random symmetric ones: mostly decided without eigenvalues
    assert not sure[400:800].any()  # A A^T is semidefinite: never
    assert np.isnan(eig[sure]).all() and np.isfinite(eig[~sure]).all()
