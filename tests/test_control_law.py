"""Tests of the one control law and holding force (fricctl.control.law), in Python and compiled."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import fricctl.physics.friction as fr
from fricctl.control import law
from fricctl.design.noc import design
from fricctl.physics.plant import CartPoleParams, cartpole_accel


def _policy(order):
    """NOC policy of the 4-state cart-pole with viscous friction 3 N s/m (docs/physics.md § Plant)."""
    cp = CartPoleParams()
    p, th, v, om, u = sp.symbols("p theta v omega u", real=True)
    pdd, thdd = cartpole_accel(th, om, u, 3.0 * v, cp, fr.SYMPY)
    return design([v, om, pdd, thdd], [p, th, v, om], [u], np.diag([10.0, 100.0, 1.0, 1.0]),
                  np.array([[0.5]]), order)


@pytest.fixture(scope="module")
def policies():
    return {1: _policy(1), 3: _policy(3)}


def _states(n=9, dim=4):
    return np.random.default_rng(3).uniform(-0.4, 0.4, (n, dim))


def test_linear_law_is_K_at_x(policies):
    pol = policies[1]
    K = pol.K[0]
    X = _states()
    for x in X:
        assert law.linear_law(K, x) == pytest.approx(float(K @ x), rel=1e-14, abs=1e-15)
    np.testing.assert_allclose(law.linear_law(K, X.T), X @ K, rtol=1e-14)  # broadcasts over a batch axis


@pytest.mark.parametrize("order", [1, 3])
def test_polynomial_law_reproduces_the_policy(policies, order):
    pol = policies[order]
    exps, coef = law.monomial_table(pol)
    assert exps.shape == (coef.size, 4) and exps.sum(axis=1).max() == order
    X = _states()
    ref = pol(X)[:, 0]
    mine = np.array([law.polynomial_law(exps, coef, x) for x in X])
    np.testing.assert_allclose(mine, ref, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(law.polynomial_law(exps, coef, X.T), ref, rtol=1e-12, atol=1e-14)
    if order == 3:  # the cubic terms matter at these amplitudes
        lin = X @ pol.K[0]
        assert np.max(np.abs(ref - lin)) > 1e-3 * np.max(np.abs(lin))


def test_design_state_and_saturation():
    x = np.array([0.7, 0.1, -0.2, 0.3, 1e-4, 2e-4])
    out = np.empty(5)
    np.testing.assert_array_equal(law.design_state(x, 0.5, 5, 4, out), [x[0] - 0.5, 0.1, -0.2, 0.3, 1e-4])
    np.testing.assert_array_equal(law.design_state(x, 0.5, 5, 5, out), [x[0] - 0.5, 0.1, -0.2, 0.3, 2e-4])
    out4 = np.empty(4)
    np.testing.assert_array_equal(law.design_state(x, 0.0, 4, 4, out4), x[:4])
    assert law.saturate(3.0, 2.0) == 2.0 and law.saturate(-3.0, 2.0) == -2.0 and law.saturate(1.5, 2.0) == 1.5
    assert law.saturate(1e9, np.inf) == 1e9


def test_holding_force_stops_the_cart():
    cp = CartPoleParams()
    for th, om, u in [(0.1, 0.5, 1.0), (-0.3, -1.0, -2.0), (0.0, 0.0, 0.7)]:
        a0, _ = cartpole_accel(th, om, u, 0.0, cp)
        a1, _ = cartpole_accel(th, om, u, 1.0, cp)
        F = law.holding_force(a0, a1)
        assert abs(cartpole_accel(th, om, u, F, cp)[0]) < 1e-12
    # with θ = ω = 0 the holding force is the applied force itself
    a0, _ = cartpole_accel(0.0, 0.0, 0.7, 0.0, cp)
    a1, _ = cartpole_accel(0.0, 0.0, 0.7, 1.0, cp)
    assert law.holding_force(a0, a1) == pytest.approx(0.7, rel=1e-13)


def test_same_functions_compile_with_numba(policies):
    numba = pytest.importorskip("numba")
    exps, coef = law.monomial_table(policies[3])
    K = policies[1].K[0].copy()
    poly = numba.njit(law.polynomial_law)
    lin = numba.njit(law.linear_law)
    ds = numba.njit(law.design_state)
    sat = numba.njit(law.saturate)
    hf = numba.njit(law.holding_force)
    xd = np.empty(4)
    for x in _states(5, 6):
        d = ds(x, 0.1, 4, 4, xd)
        np.testing.assert_array_equal(d, law.design_state(x, 0.1, 4, 4, np.empty(4)))
        assert poly(exps, coef, d) == pytest.approx(law.polynomial_law(exps, coef, d), rel=1e-14, abs=1e-15)
        assert lin(K, d) == law.linear_law(K, d)
    assert sat(5.0, 1.0) == 1.0 and hf(2.0, 1.0) == 2.0
