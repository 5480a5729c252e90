"""Cart-pole and block physics: known limits, energy, Gymnasium equations, design model."""

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

import fricctl.physics.friction as fr
from fricctl.design.models import cartpole_design_model, example_lugre_augmented
from fricctl.errors import DesignError
from fricctl.physics.plant import CartPoleParams, cartpole_accel, cartpole_energy


def gym_accel(theta, theta_dot, force, M, m, half_length, g):
    """Gymnasium CartPole-v1 equations (Florian 2007), pole inertia m(2l)²/12 about its centre."""
    total = M + m
    pml = m * half_length
    temp = (force + pml * theta_dot**2 * np.sin(theta)) / total
    thacc = (g * np.sin(theta) - np.cos(theta) * temp) / (half_length * (4.0 / 3.0 - m * np.cos(theta) ** 2 / total))
    xacc = temp - pml * thacc * np.cos(theta) / total
    return xacc, thacc


def test_matches_gymnasium_cartpole():
    M, m, l, g = 1.0, 0.1, 0.5, 9.8
    P = CartPoleParams(M=M, m=m, l=l, J=m * (2 * l) ** 2 / 12, g=g, b_p=0.0)
    rng = np.random.default_rng(0)
    th, om, u = rng.uniform(-1, 1, (3, 50))
    a_ours = cartpole_accel(th, om, 10 * u, 0.0, P)
    a_gym = gym_accel(th, om, 10 * u, M, m, l, g)
    np.testing.assert_allclose(a_ours[0], a_gym[0], rtol=1e-12)
    np.testing.assert_allclose(a_ours[1], a_gym[1], rtol=1e-12)


def test_point_mass_pendulum_with_fixed_cart():
    """J = 0, cart held (M → ∞): θ̈ = g sin θ / l."""
    P = CartPoleParams(M=1e12, m=0.2, l=0.4, J=0.0)
    _, thdd = cartpole_accel(0.3, 0.0, 0.0, 0.0, P)
    assert thdd == pytest.approx(9.81 * np.sin(0.3) / 0.4, rel=1e-9)


def test_energy_conserved_uncontrolled_frictionless():
    P = CartPoleParams()

    def f(t, x):
        pdd, thdd = cartpole_accel(x[1], x[3], 0.0, 0.0, P)
        return [x[2], x[3], pdd, thdd]

    x0 = [0.0, 2.5, 0.3, -1.0]  # large swing through the bottom
    sol = solve_ivp(f, (0, 10), x0, method="DOP853", rtol=1e-11, atol=1e-12, dense_output=True)
    E = cartpole_energy(sol.sol(np.linspace(0, 10, 500)), P)
    E0 = cartpole_energy(np.array(x0), P)
    assert np.max(np.abs(E - E0)) < 1e-8 * max(1.0, abs(E0))
    # and horizontal momentum (M+m)v + m l ω cos θ is conserved too (no horizontal force)
    X = sol.sol(np.linspace(0, 10, 500))
    mom = (P.M + P.m) * X[2] + P.m * P.l * X[3] * np.cos(X[1])
    assert np.ptp(mom) < 1e-8


def test_friction_enters_as_minus_force():
    """F acts exactly like −u (same channel, opposite sign)."""
    P = CartPoleParams()
    a1 = cartpole_accel(0.2, 0.1, 1.0, 0.3, P)
    a2 = cartpole_accel(0.2, 0.1, 0.7, 0.0, P)
    np.testing.assert_allclose(a1, a2, rtol=1e-14)


@pytest.mark.parametrize("friction,kind,sm", [
    ("none", "nominal", fr.Smoothing()),
    ("lugre", "viscous", fr.Smoothing()),
    ("coulomb", "augmented", fr.Smoothing(sign="sigmoid", a=50.0)),
    ("exponential", "augmented", fr.Smoothing(sign="dirac", a=0.02)),
    ("lugre", "augmented", fr.Smoothing(abs="sqrt", eps=1e-3)),
])
def test_design_model_equals_numeric_plant(friction, kind, sm):
    """The sympy design model reproduces the numeric plant with the same (smoothed) friction."""
    P = CartPoleParams()
    fp = fr.FrictionParams(model=friction)
    dm = cartpole_design_model(P, fp, kind, sm)
    fnum = dm.numeric()
    rng = np.random.default_rng(1)
    for _ in range(10):
        x = rng.uniform(-0.5, 0.5, dm.n)
        if dm.n == 5:
            x[4] *= 1e-2
        u = rng.uniform(-2, 2)
        v = x[2]
        if kind == "nominal":
            F = 0.0
        elif kind == "viscous":
            F = fp.F_v * v
        elif friction == "lugre":
            F = fr.lugre_force(v, x[4], fp, fr.NUMPY, sm)
        else:
            F = fr.static_friction(v, fp, fr.NUMPY, sm)
        pdd, thdd = cartpole_accel(x[1], x[3], u, F, P)
        expect = [x[2], x[3], pdd, thdd] + ([fr.lugre_zdot(v, x[4], fp, fr.NUMPY, sm)] if dm.n == 5 else [])
        np.testing.assert_allclose(fnum(x, [u]), expect, rtol=1e-11, atol=1e-12)


def test_linearisation_matches_finite_differences():
    dm = example_lugre_augmented(eps=1e-3)
    A, B = dm.linearize()
    f = dm.numeric()
    h = 1e-7
    n = dm.n
    Afd = np.column_stack([(f(h * np.eye(n)[i], [0.0]) - f(-h * np.eye(n)[i], [0.0])) / (2 * h) for i in range(n)])
    Bfd = (f(np.zeros(n), [h]) - f(np.zeros(n), [-h])) / (2 * h)
    np.testing.assert_allclose(A, Afd, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(B[:, 0], Bfd, rtol=1e-6, atol=1e-8)


def test_augmented_hard_sign_needs_smoothing():
    with pytest.raises(DesignError, match="sigmoid or dirac"):
        cartpole_design_model(CartPoleParams(), fr.FrictionParams(model="coulomb"), "augmented", fr.Smoothing())
    with pytest.raises(DesignError, match="sqrt"):
        cartpole_design_model(CartPoleParams(), fr.FrictionParams(model="lugre"), "augmented", fr.Smoothing())
