"""Friction models: known limits, numeric/symbolic agreement, LuGre steady state."""

import numpy as np
import pytest
import sympy as sp
from dataclasses import replace
from scipy.integrate import solve_ivp

import fricctl.physics.friction as fr

V = np.linspace(-0.5, 0.5, 41)
V = V[V != 0]


@pytest.mark.parametrize("model", ["viscous", "coulomb", "exponential"])
@pytest.mark.parametrize(
    "sm", [fr.Smoothing(), fr.Smoothing(sign="sigmoid", a=37.0), fr.Smoothing(sign="dirac", a=0.03)]
)
def test_numeric_equals_symbolic_static(model, sm):
    p = fr.FrictionParams(model=model)
    v = sp.Symbol("v", real=True)
    expr = fr.static_friction(v, p, fr.SYMPY, sm)
    fn = sp.lambdify(v, expr, modules=["numpy", "scipy"])
    np.testing.assert_allclose(fn(V), fr.static_friction(V, p, fr.NUMPY, sm), rtol=1e-13, atol=1e-14)


def test_numeric_equals_symbolic_lugre():
    p = fr.FrictionParams(model="lugre")
    sm = fr.Smoothing(abs="sqrt", eps=1e-3)
    v, z = sp.symbols("v z", real=True)
    for s in (fr.EXACT, sm):
        fn = sp.lambdify((v, z), fr.lugre_force(v, z, p, fr.SYMPY, s), modules=["numpy", "scipy"])
        zz = np.linspace(-0.005, 0.005, V.size)
        np.testing.assert_allclose(fn(V, zz), fr.lugre_force(V, zz, p, fr.NUMPY, s), rtol=1e-12, atol=1e-12)


def test_lugre_steady_sliding_equals_exponential():
    """ż = 0 ⇒ z = g(v) sign(v) ⇒ F = (F_c + (F_s−F_c)e^{-(v/vs)^2}) sign(v) + σ2 v."""
    p = fr.FrictionParams(model="lugre")
    z_ss = fr.lugre_steady_state_z(V, p)
    np.testing.assert_allclose(fr.lugre_zdot(V, z_ss, p), 0.0, atol=1e-15)
    F_lugre = fr.lugre_force(V, z_ss, p)
    F_exp = fr.static_friction(V, replace(p, model="exponential"))
    np.testing.assert_allclose(F_lugre, F_exp, rtol=1e-12)


@pytest.mark.parametrize("v", [-0.3, -0.02, 0.01, 0.2])
def test_lugre_dynamic_converges_to_steady_state(v):
    """Integrating ż at constant v from z = 0 reaches the exponential model's force."""
    p = fr.FrictionParams(model="lugre")
    T = 30 * fr.lugre_g(v, p) / abs(v)  # 30 time constants of ż = v − |v| z / g
    sol = solve_ivp(lambda t, z: fr.lugre_zdot(v, z, p), (0, T), [0.0], method="LSODA", rtol=1e-10, atol=1e-14)
    F = fr.lugre_force(v, sol.y[0, -1], p)
    assert F == pytest.approx(fr.static_friction(v, replace(p, model="exponential")), rel=1e-6)


def test_smooth_sign_limits():
    x = np.array([-1.0, -0.1, 0.1, 1.0])
    # sigmoid sharpens as a → ∞, dirac/erf as a → 0; errors fall monotonically
    errs_sig = [np.abs(fr.smooth_sign(x, fr.Smoothing(sign="sigmoid", a=a)) - np.sign(x)).max() for a in (1, 10, 100)]
    errs_dir = [np.abs(fr.smooth_sign(x, fr.Smoothing(sign="dirac", a=a)) - np.sign(x)).max() for a in (1, 0.1, 0.01)]
    assert errs_sig[0] > errs_sig[1] > errs_sig[2] and errs_sig[2] < 1e-15 + 2 * np.exp(-5)
    assert errs_dir[0] > errs_dir[1] > errs_dir[2] and errs_dir[2] < 1e-12
    # sigmoid form of the seed: (1 − e^{−ax})/(1 + e^{−ax}) equals tanh(ax/2)
    a = 7.3
    np.testing.assert_allclose(fr.smooth_sign(x, fr.Smoothing(sign="sigmoid", a=a)),
                               (1 - np.exp(-a * x)) / (1 + np.exp(-a * x)), rtol=1e-14)


def test_dirac_is_derivative_of_erf_sign():
    """d/dx erf(x/a) = 2 δ_a(x), and ∫ δ_a = 1."""
    a = 0.05
    x = np.linspace(-0.3, 0.3, 20001)
    s = fr.smooth_sign(x, fr.Smoothing(sign="dirac", a=a))
    ds = np.gradient(s, x)
    np.testing.assert_allclose(ds, 2 * fr.dirac_delta(x, a), atol=1e-3)
    assert np.trapezoid(fr.dirac_delta(x, a), x) == pytest.approx(1.0, abs=1e-9)


def test_sqrt_abs_limit():
    x = np.linspace(-1, 1, 11)
    for eps in (1e-2, 1e-4, 1e-6):
        err = np.abs(fr.smooth_abs(x, fr.Smoothing(abs="sqrt", eps=eps)) - np.abs(x)).max()
        assert err == pytest.approx(np.sqrt(eps), rel=1e-12)  # worst case at x = 0


def test_breakaway_levels():
    assert fr.FrictionParams(model="exponential").breakaway == 0.844
    assert fr.FrictionParams(model="coulomb").breakaway == 0.431
    assert fr.stribeck_level(0.0, fr.FrictionParams(model="exponential")) == pytest.approx(0.844)
    assert fr.stribeck_level(10.0, fr.FrictionParams(model="exponential")) == pytest.approx(0.431)
