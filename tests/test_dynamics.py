"""Invariants of the derived model (3) for every robot in robots/."""

import numpy as np
import pytest
import sympy
from conftest import ROBOTS
from scipy.integrate import solve_ivp

from eectl.model.dynamics import derive
from eectl.model.numeric import lambdify
from eectl.model.robot import load_robot
from eectl.model.trigform import is_zero


def _random_states(dyn, count, seed=1):
    rng = np.random.default_rng(seed)
    return rng.uniform(-2, 2, (count, dyn.n)), rng.uniform(-1, 1, (count, dyn.n))


@pytest.fixture(scope="module", params=ROBOTS, ids=lambda p: p.stem)
def dyn(request):
    return derive(load_robot(request.param))


def test_inertia_symmetric_positive_definite(dyn):
    B = lambdify([dyn.B], dyn.q)
    for q in _random_states(dyn, 50)[0]:
        (Bq,) = B(*q)
        assert np.allclose(Bq, Bq.T, atol=0)
        assert np.linalg.eigvalsh(Bq).min() > 0


def test_Bdot_minus_2C_is_skew_symmetric(dyn):
    C = dyn.christoffel_matrix()
    Bdot = sum((dyn.B.diff(qi) * dqi for qi, dqi in zip(dyn.q, dyn.dq)), sympy.zeros(dyn.n, dyn.n))
    N = Bdot - 2 * C
    assert all(is_zero(x) for x in N + N.T)
    assert all(is_zero(x) for x in C * sympy.Matrix(dyn.dq) - dyn.c)


def test_energy_is_conserved_with_zero_force(dyn):
    """With F = 0 the energy q'^T B q' / 2 + U(q) is constant along (3)."""
    B_U = lambdify([dyn.B, dyn.potential], dyn.q)
    h = lambdify([dyn.c + dyn.e], dyn.q + dyn.dq)
    n = dyn.n

    def rhs(t, x):
        Bq, _ = B_U(*x[:n])
        (hq,) = h(*x)
        return np.concatenate([x[n:], np.linalg.solve(Bq, -hq.ravel())])

    def energy(x):
        Bq, U = B_U(*x[:n])
        return 0.5 * x[n:] @ Bq @ x[n:] + U

    q0, dq0 = _random_states(dyn, 1, seed=7)
    x0 = np.concatenate([q0[0], dq0[0]])
    sol = solve_ivp(rhs, (0, 5), x0, rtol=1e-11, atol=1e-12, dense_output=True)
    energies = [energy(sol.sol(t)) for t in np.linspace(0, 5, 11)]
    assert sol.success
    assert np.ptp(energies) < 1e-8 * energies[0]


def test_ppr_chain_and_explicit_models_agree(dynamics):
    chain, explicit = dynamics("ppr"), dynamics("ppr_explicit")
    for M1, M2 in [(chain.B, explicit.B), (chain.c, explicit.c), (chain.J, explicit.J), (chain.p, explicit.p)]:
        assert all(is_zero(x) for x in M1 - M2)


def test_ppr_model_of_sect_3_2(dynamics):
    """B, c, J of Sect. 3.2 with a1 = 3, a2 = 2, a3 = 4/3, a4 = 1, l = 2 (Sect. 6.1 values)."""
    dyn = dynamics("ppr")
    q3, dq3 = dyn.q[2], dyn.dq[2]
    s3, c3 = sympy.sin(q3), sympy.cos(q3)
    R = sympy.Rational
    assert dyn.B == sympy.Matrix([[3, 0, -s3], [0, 2, c3], [-s3, c3, R(4, 3)]])
    assert dyn.c == sympy.Matrix([-c3 * dq3**2, -s3 * dq3**2, 0])
    assert dyn.J == sympy.Matrix([[1, 0, -2 * s3], [0, 1, 2 * c3]])
