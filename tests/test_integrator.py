"""The compiled Dormand–Prince integrator on its own (fricctl.sim.batch.compiled), on known ODEs.

The vector fields here are test problems (harmonic oscillator, falling body, a decelerating slider),
compiled with the same signatures as the generated cart-pole physics, so the integrator is tested
without any physics of fricctl.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

numba = pytest.importorskip("numba")

from fricctl.sim.batch.compiled import dopri, field, tableau
from fricctl.sim.batch.compiled import RowProblem
from fricctl.sim.batch.compiled.build import integrate
from fricctl.sim.batch.compiled.record import BASE
from fricctl.sim.batch.compiled.outcomes import BOUND_P, SUCCESS
from fricctl.sim.batch.compiled.stepper import dp5_step

#: the tests here call the stepper (``dp5_step``, ``field.rhs``) from Python on their own vector fields: numba
#: compiles that specialisation in each process (~20 s; not cacheable, the fields are typed by identity), so
#: under pytest-xdist the module runs on one worker (--dist loadgroup) and compiles it once, not once per worker
pytestmark = pytest.mark.xdist_group("compiled-stepper")

OMEGA2 = 4.0  # θ'' = −4 θ: the second oscillator of the test state


@numba.njit(field.DERIV_SIG)
def _oscillators(x, u, P, K, s):
    # p'' = −p, θ'' = −4 θ (state p, θ, v, ω)
    K[s, 0] = x[2]
    K[s, 1] = x[3]
    K[s, 2] = -x[0]
    K[s, 3] = -OMEGA2 * x[1]


def _oscillators_exact(t, x0=(1.0, 0.5, 0.0, 1.0)):
    p0, th0, v0, om0 = x0
    w = math.sqrt(OMEGA2)
    return np.array([p0 * math.cos(t) + v0 * math.sin(t), th0 * math.cos(w * t) + om0 / w * math.sin(w * t),
                     -p0 * math.sin(t) + v0 * math.cos(t), -th0 * w * math.sin(w * t) + om0 * math.cos(w * t)])


G = 9.81


@numba.njit(field.DERIV_SIG)
def _falling(x, u, P, K, s):
    # p'' = −g
    K[s, 0] = x[2]
    K[s, 1] = x[3]
    K[s, 2] = -G
    K[s, 3] = 0.0


L_SLIP = 2.0


@numba.njit(field.ACCEL_SIG)
def _slider_accel(th, om, u, F, P, out):
    # p'' = −F (1 + θ²), θ'' = F − L: in slip (F = L) ω is constant, in stick (F_st = 0) θ'' = −L
    out[0] = -F * (1.0 + th * th)
    out[1] = F - L_SLIP


@numba.njit(field.LEVEL_SIG)
def _slider_level(v, P):
    return L_SLIP


def _free_law():
    return (0, np.zeros(1), 1, 4, np.zeros((1, 1), np.int64), np.zeros(1), np.inf, 0.0, np.empty(1))


def _vf():
    return (_oscillators, field.no_accel, field.no_level, False, _free_law(), np.zeros(len(BASE)))


def _fixed_steps(x0, T, N):
    """N fixed DP5 steps of the oscillators; returns (x(T), max dense-output error at mid-steps)."""
    vf = _vf()
    x = np.array(x0, float)
    K, xt, xn, acc = dopri.workspace(4), np.empty(4), np.empty(4), np.empty(2)
    h = T / N
    field.rhs(vf, 1, x, acc, K, 0)
    dense_err = 0.0
    for k in range(N):
        dp5_step(vf, 1, x, K, h, xt, xn, acc, 1e-6, 1e-9)
        for th in (0.3, 0.7):
            dopri.dense(x, K, h, th, np.empty(7), xt)
            dense_err = max(dense_err, np.max(np.abs(xt - _oscillators_exact((k + th) * h, x0))))
        x[:] = xn
        K[0] = K[6]
    return x, dense_err


def test_tableau_is_scipys_and_satisfies_the_order_conditions():
    from scipy.integrate import RK45

    for name in "ABCEP":
        np.testing.assert_array_equal(getattr(tableau, name), getattr(RK45, name))
    A, B, C, E, P = tableau.A, tableau.B, tableau.C, tableau.E, tableau.P
    np.testing.assert_allclose(A.sum(axis=1), C, atol=1e-15)
    for q in range(1, 6):  # Σ b_s c_s^(q−1) = 1/q: order 5 (bushy-tree conditions)
        assert np.dot(B, C ** (q - 1)) == pytest.approx(1.0 / q, abs=1e-15)
    assert np.dot(B, A @ C[:5] ** 3) == pytest.approx(1.0 / 20.0, abs=1e-15)  # a tall tree of order 5
    assert E.sum() == pytest.approx(0.0, abs=1e-16)  # the two solutions agree on constants
    np.testing.assert_allclose(P.sum(axis=1), np.append(B, 0.0), atol=1e-15)  # extension at ϑ = 1 is x_{n+1}


def test_fixed_step_order_is_five_and_dense_output_order_is_four():
    x0 = (1.0, 0.5, 0.0, 1.0)
    T = 2.0
    errs, derrs = [], []
    for N in (10, 20, 40):
        x, de = _fixed_steps(x0, T, N)
        errs.append(np.max(np.abs(x - _oscillators_exact(T, x0))))
        derrs.append(de)
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all((orders > 4.7) & (orders < 5.4)), orders  # global error O(h^5)
    # the continuous extension is a 4th-order interpolant: its local error is O(h^5), so between
    # steps it dominates the (global, O(h^5)) step error by a constant, not an order
    dorders = np.log2(np.array(derrs[:-1]) / np.array(derrs[1:]))
    assert np.all((dorders > 3.7) & (dorders < 5.4)), dorders
    assert errs[-1] < 1e-8 and derrs[-1] < 1e-7


def test_error_estimate_is_that_of_the_embedded_fourth_order_solution():
    vf = _vf()
    x = np.array([1.0, 0.5, 0.0, 1.0])
    K, xt, xn, acc = dopri.workspace(4), np.empty(4), np.empty(4), np.empty(2)
    field.rhs(vf, 1, x, acc, K, 0)
    est, true = [], []
    for h in (0.2, 0.1, 0.05):
        est.append(dp5_step(vf, 1, x, K, h, xt, xn, acc, 0.0, 1.0))  # atol 1: the RMS of e
        true.append(np.max(np.abs(xn - _oscillators_exact(h))))
    est, true = np.array(est), np.array(true)
    assert np.all(np.abs(np.log2(est[:-1] / est[1:]) - 5.0) < 0.3)  # local error of order 4: O(h^5)
    assert np.all(np.abs(np.log2(true[:-1] / true[1:]) - 6.0) < 0.4)  # local error of order 5: O(h^6)
    assert np.all(true < est)  # local extrapolation: the propagated solution is the better one


def test_dense_output_ends_of_the_step():
    vf = _vf()
    x = np.array([1.0, 0.5, 0.0, 1.0])
    K, xt, xn, acc = dopri.workspace(4), np.empty(4), np.empty(4), np.empty(2)
    field.rhs(vf, 1, x, acc, K, 0)
    dp5_step(vf, 1, x, K, 0.1, xt, xn, acc, 1e-6, 1e-9)
    dopri.dense(x, K, 0.1, 0.0, np.empty(7), xt)
    np.testing.assert_array_equal(xt, x)
    dopri.dense(x, K, 0.1, 1.0, np.empty(7), xt)
    np.testing.assert_allclose(xt, xn, rtol=0, atol=1e-15)


def test_step_rejection_and_controller():
    assert dopri.step_factor(0.0) == 5.0
    assert dopri.step_factor(1e-12) == 5.0
    assert dopri.step_factor(1e12) == 0.2
    assert dopri.step_factor(1.0) == pytest.approx(0.9)
    vf = _vf()
    x = np.array([1.0, 0.5, 0.0, 1.0])
    K, xt, xn, acc = dopri.workspace(4), np.empty(4), np.empty(4), np.empty(2)
    field.rhs(vf, 1, x, acc, K, 0)
    h, tries, atol = 1.0, 0, 1e-10
    while True:
        err = dp5_step(vf, 1, x, K, h, xt, xn, acc, 0.0, atol)
        tries += 1
        if err <= 1.0:
            break
        assert h * 0.2 <= h * dopri.step_factor(err) < 0.9 * h  # a rejected step shrinks, at most by 5
        h *= dopri.step_factor(err)
    assert tries > 2 and 0.005 < h < 0.2
    assert np.max(np.abs(xn - _oscillators_exact(h))) < 2.0 * atol  # the accepted step meets atol


def _run(deriv, accel, level, hard, x0, T, dts, rtol=1e-9, atol=1e-12, pb=np.inf, hmax=0.1):
    B, n = 1, len(x0)
    n_save = round(T / dts) + 1
    i64 = np.int64
    out = (np.full((B, n_save, n), np.nan), np.full((B, n_save), np.nan), np.zeros((B, n_save), np.bool_),
           np.zeros(B, i64), np.zeros(B), np.zeros((B, n)), np.zeros(B, i64), np.zeros(B, i64), np.zeros(B, i64),
           np.zeros(B, i64))
    rows = (np.array([x0], float), np.zeros((B, len(BASE))), np.zeros((B, 1)), np.full(B, np.inf), np.full(B, np.inf),
            np.full(B, pb))
    ctl = (0, 1, 4, np.zeros((1, 1), np.int64), np.zeros(1))
    integrate(RowProblem(hard, False, "dopri5", (deriv, accel, level, field.no_comp), rows, ctl,
                         (rtol, atol, hmax, dts), (n_save, 100000, 100), out, BASE))
    out_x, _u, out_st, code, t_end, x_end, n_steps, n_sw, _, _ = out
    return {"x": out_x[0], "stuck": out_st[0], "code": int(code[0]), "t_end": float(t_end[0]), "x_end": x_end[0],
            "n_steps": int(n_steps[0]), "n_sw": int(n_sw[0]), "t": np.arange(n_save) * dts}


def test_adaptive_run_meets_the_tolerance_and_steps_scale_as_tol_to_the_minus_one_fifth():
    x0 = (1.0, 0.5, 0.0, 1.0)
    runs = {tol: _run(_oscillators, field.no_accel, field.no_level, False, x0, 10.0, 0.05, rtol=tol,
                      atol=tol * 1e-2) for tol in (1e-6, 1e-11)}
    for tol, r in runs.items():
        assert r["code"] == SUCCESS
        exact = np.array([_oscillators_exact(t, x0) for t in r["t"]])
        assert np.max(np.abs(r["x"] - exact)) < 1e3 * tol
    ratio = runs[1e-11]["n_steps"] / runs[1e-6]["n_steps"]
    assert 6.0 < ratio < 14.0  # (1e5)^(1/5) = 10


def test_bound_crossing_of_a_falling_body_is_located_to_1e_10():
    # p = −g t²/2 reaches |p| = 1 at t = sqrt(2/g); the extension is exact for a quadratic
    r = _run(_falling, field.no_accel, field.no_level, False, (0.0, 0.0, 0.0, 0.0), 2.0, 0.01, pb=1.0)
    assert r["code"] == BOUND_P
    assert abs(r["t_end"] - math.sqrt(2.0 / G)) < 1e-10
    assert np.isnan(r["x"][-1, 0]) and np.all(np.isfinite(r["x"][: int(r["t_end"] / 0.01), 0]))


def test_slip_end_is_located_to_1e_10_and_the_row_sticks():
    # slip (v > 0): v' = −L (1 + t²) (θ = t) ⇒ v = v0 − L (t + t³/3), the slip ends at the real root t*;
    # stick: F_st = 0 ≤ F_break = L, v ≡ 0, p frozen, ω' = −L ⇒ ω(T) = 1 − L (T − t*)
    v0, T = 1.0, 1.0
    roots = np.roots([L_SLIP / 3.0, 0.0, L_SLIP, -v0])
    ts = float(roots[np.abs(roots.imag) < 1e-12].real[0])
    ts -= (v0 - L_SLIP * (ts + ts**3 / 3)) / -(L_SLIP * (1 + ts**2))  # one Newton step to full precision
    r = _run(field.no_deriv, _slider_accel, _slider_level, True, (0.0, 0.0, v0, 1.0), T, 0.01)
    assert r["code"] == SUCCESS and r["n_sw"] == 1
    t_event = T - (1.0 - r["x_end"][3]) / L_SLIP
    assert abs(t_event - ts) < 1e-10
    p_stop = v0 * ts - L_SLIP * (ts**2 / 2 + ts**4 / 12)
    assert abs(r["x_end"][0] - p_stop) < 1e-12 and r["x_end"][2] == 0.0
    np.testing.assert_array_equal(r["stuck"], r["t"] > ts)


def test_compiled_cache_is_keyed_by_the_content_of_the_sources(tmp_path, monkeypatch):
    """numba's cache of this package lives in $FRICCTL_CACHE/numba/<digest of the sources>: the same code
    in another clone or venv shares it, an edit of any module (or of control/law.py) gets a new folder."""
    from numba.core import caching

    from fricctl.sim.batch.compiled import cache

    monkeypatch.setenv("FRICCTL_CACHE", str(tmp_path))
    locator = cache._locator_class(caching)
    loc = locator.from_function(dopri.step_factor.py_func, dopri.__file__)
    assert loc.get_cache_path() == str(tmp_path / "numba" / cache.source_digest())
    assert loc.get_source_stamp() == cache.source_digest()

    def outside():
        pass

    assert locator.from_function(outside, __file__) is None  # other code keeps numba's own locators
    impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl
    assert impl._locator_classes[0] is locator
