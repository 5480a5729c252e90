"""The implicit batched method (Rodas4): its coefficients, its exact Jacobian, its kernel against scipy's
Radau, and the method choice (docs/solvers.md)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import fricctl.physics.friction as fr
from fricctl.errors import UserError
from fricctl.experiment.batching import design_for
from fricctl.experiment.build import build_problem, controller_block
from fricctl.experiment.config import set_dotted, validate
from fricctl.sim.batch import BatchLoop, run_batch
from fricctl.sim.batch.compiled import rodas_tableau as T
from fricctl.sim.batch.stiffness import RHO_STIFF, choose, spectral_radius

BASE = {
    "plant": {"kind": "cartpole", "friction": {"model": "lugre"}, "initial": {"theta": 0.2}},
    "controller": {"kind": "lqr", "design": {"model": "viscous"}},
    "simulation": {"t_final": 3.0, "dt_save": 0.01},
}


def _problem(extra=None, theta=0.2):
    d = set_dotted(BASE, "plant.initial.theta", theta)
    for k, v in (extra or {}).items():
        d = set_dotted(d, k, v)
    cfg = validate(d)
    return build_problem(cfg, controller_block(cfg, design_for(cfg)))


def _stiff(sigma0):
    """LuGre with bristle stiffness sigma0 and sigma1 at the paper's damping ratio (70 at 121: sigma1 ∝ √sigma0)."""
    return {"plant.friction.sigma0": sigma0, "plant.friction.sigma1": 70.0 * np.sqrt(sigma0 / 121.0)}


# -- the coefficients: a reference step in plain numpy, written from the formulas of rodas_tableau -------------

def _ref_step(f, jac, x, h):
    """One Rodas4 step of x' = f(x) (numpy, dense solves): (x_new, error estimate k6, stages)."""
    n = x.size
    W = np.eye(n) / (h * T.GAMMA) - jac(x)
    K = np.zeros((6, n), dtype=np.result_type(x, W))
    for s in range(6):
        arg = x + (T.A[s, :s] @ K[:s] if s < 5 else T.A[4, :4] @ K[:4] + K[4])
        K[s] = np.linalg.solve(W, f(arg) + (T.C[s, :s] @ K[:s]) / h)
    x5 = x + T.A[4, :4] @ K[:4] + K[4]
    return x5 + K[5], K[5], K


def _R(z):
    """Stability function R(z) = x_1 / x_0 of the method on x' = λx (h = 1, λ = z)."""
    x1, _, _ = _ref_step(lambda x: z * x, lambda x: np.array([[z]]), np.array([1.0 + 0j]), 1.0)
    return x1[0]


def test_stability_function_is_fourth_order_and_l_stable():
    # local error |R(z) - e^z| = O(z^5): halving z divides it by 32 (order 4)
    e1, e2 = abs(_R(-0.02) - np.exp(-0.02)), abs(_R(-0.01) - np.exp(-0.01))
    assert 25 < e1 / e2 < 40
    assert abs(_R(-1e8)) < 1e-6  # L-stable: R(-∞) = 0
    assert all(abs(_R(1j * y)) <= 1 + 1e-12 for y in np.logspace(-2, 4, 25))  # A-stable on the imaginary axis
    assert all(abs(_R(z)) < 1 for z in -np.logspace(-1, 6, 30))


def test_nonlinear_convergence_order_four():
    # x' = (-x1^2, x0 - x1) from (1, 0.5) to t = 1: the global error falls as h^4
    f = lambda x: np.array([-x[0] ** 2, x[0] - x[1]])  # noqa: E731
    J = lambda x: np.array([[-2 * x[0], 0.0], [1.0, -1.0]])  # noqa: E731
    from scipy.integrate import solve_ivp

    ref = solve_ivp(lambda t, x: f(x), (0, 1), [1.0, 0.5], rtol=1e-13, atol=1e-14, method="DOP853").y[:, -1]
    errs = []
    for n in (20, 40):
        x = np.array([1.0, 0.5])
        for _ in range(n):
            x = _ref_step(f, J, x, 1.0 / n)[0]
        errs.append(np.max(np.abs(x - ref)))
    assert 12 < errs[0] / errs[1] < 22


def test_dense_output_reproduces_the_step_ends_and_is_third_order():
    f = lambda x: np.array([x[1], -x[0]])  # noqa: E731
    J = lambda x: np.array([[0.0, 1.0], [-1.0, 0.0]])  # noqa: E731
    errs = []
    for h in (0.2, 0.1):
        x0 = np.array([1.0, 0.0])
        x1, _, K = _ref_step(f, J, x0, h)
        D = T.H @ K[:5]
        dense = lambda th: (1 - th) * x0 + th * (x1 + (1 - th) * (D[0] + th * D[1]))  # noqa: E731
        np.testing.assert_allclose(dense(0.0), x0, atol=1e-15)
        np.testing.assert_allclose(dense(1.0), x1, atol=1e-15)
        errs.append(abs(dense(0.5)[0] - np.cos(0.5 * h)))
    assert errs[0] / errs[1] > 12  # local error O(h^4) of a third-order interpolant


# -- the exact Jacobian ------------------------------------------------------------------------------------

@pytest.mark.parametrize("model,smoothing,observer", [
    ("lugre", fr.Smoothing(), True),
    ("lugre", fr.Smoothing(abs="sqrt", eps=1e-4), False),
    ("dahl", fr.Smoothing(), False),
    ("coulomb", fr.Smoothing(sign="sigmoid", a=100.0), False),
])
def test_generated_jacobian_equals_finite_differences_of_the_generated_field(model, smoothing, observer):
    import fricctl.sim.batch.compiled.codegen as codegen

    deriv, _, _ = codegen.physics(model, smoothing, observer, False)
    jac = codegen.jacobian(model, smoothing, observer)
    names = codegen.PARAM_NAMES
    vals = {"M": 1.0, "m": 0.25, "l": 0.3, "J": 0.01, "g": 9.81, "b_p": 0.002, "F_c": 1.2, "F_s": 1.8, "v_s": 0.05,
            "F_v": 0.4, "sigma0": 1e4, "sigma1": 50.0, "a_p": 100.0, "eps_p": 1e-4, "p_ref": 0.1, "k_obs": 3.0}
    P = np.array([vals[k] for k in names])
    rng = np.random.default_rng(3)
    n = 4 + (model != "coulomb") + observer
    for _ in range(5):
        x = rng.uniform(-0.3, 0.3, n)
        u = float(rng.uniform(-2, 2))
        Jf = np.zeros((n, n + 1))
        jac(x, u, P, Jf)
        num = np.zeros((n, n + 1))
        for k in range(n + 1):
            hk = 1e-6 * max(1.0, abs(x[k]) if k < n else abs(u))
            out = np.zeros((2, n))
            for sgn, row in ((1, 0), (-1, 1)):
                xx, uu = x.copy(), u
                if k < n:
                    xx[k] += sgn * hk
                else:
                    uu += sgn * hk
                deriv(xx, uu, P, out, row)
            num[:, k] = (out[0] - out[1]) / (2 * hk)
        np.testing.assert_allclose(Jf, num, rtol=1e-5, atol=1e-5 * max(1.0, np.abs(num).max()))


def test_polynomial_law_gradient_equals_finite_differences():
    from fricctl.control.law import polynomial_law, polynomial_law_gradient

    rng = np.random.default_rng(0)
    exps = rng.integers(0, 4, (12, 5))
    coef = rng.normal(size=12)
    xd = rng.uniform(-0.5, 0.5, 5)
    g = polynomial_law_gradient(exps, coef, xd, np.zeros(5))
    for i in range(5):
        e = np.zeros(5)
        e[i] = 1e-6
        num = (polynomial_law(exps, coef, xd + e) - polynomial_law(exps, coef, xd - e)) / 2e-6
        assert g[i] == pytest.approx(num, rel=1e-6, abs=1e-9)


def test_small_lu_solves_and_reports_a_singular_matrix():
    from fricctl.sim.batch.compiled import rodas

    rng = np.random.default_rng(1)
    for n in (4, 6):
        J = rng.normal(size=(n, n)) * 50
        h = 0.01
        W, piv = np.zeros((n, n)), np.zeros(n, np.int64)
        assert rodas.lu_factor(J, h, W, piv)
        b = rng.normal(size=n)
        y = b.copy()
        rodas.lu_solve(W, piv, y)
        np.testing.assert_allclose((np.eye(n) / (h * T.GAMMA) - J) @ y, b, rtol=1e-10, atol=1e-10)
    J = np.eye(3) / (0.01 * T.GAMMA)  # W = 0
    assert not rodas.lu_factor(J, 0.01, np.zeros((3, 3)), np.zeros(3, np.int64))


# -- the kernel ----------------------------------------------------------------------------------------------

def test_rodas4_kernel_matches_scipy_radau_on_stiff_lugre():
    """sigma0 = 1e5 (Canudas de Wit's bristles): the batched Rodas4 at rtol 1e-6 against scipy's Radau at 1e-10;
    the issue's accuracy target is 100 × rtol × the state scale."""
    from fricctl.sim.scipy_engine import simulate

    pbs = [_problem({**_stiff(1e5), "simulation.t_final": 0.8}, theta=-0.25)]  # the reference costs ~5 s a simulated second
    res = run_batch(pbs, method="rodas4", rtol=1e-6, atol=1e-8)
    assert res.options["method"] == "rodas4(3)-numba"
    for b, pb in enumerate(pbs):
        ref = simulate(replace(pb, solver=replace(pb.solver, method="Radau", rtol=1e-10, atol=1e-12)))  # error ≪ 1e-4
        sim = res.sim_result(b)
        assert sim.status == ref.status
        np.testing.assert_allclose(sim.t, ref.t, atol=1e-12)
        scale = np.maximum(np.max(np.abs(ref.x[:, :4]), axis=0), 1e-3)
        err = np.max(np.abs(sim.x[:, :4] - ref.x[:, :4]) / scale)
        assert err <= 100 * 1e-6, err
        assert sim.options["n_jac"] >= 1 and sim.options["n_lu"] >= sim.options["n_jac"]
    # the step count does not grow with the stiffness the way the explicit method's does
    assert res.n_steps.max() < 2000


def test_a_diverging_row_keeps_its_saved_states_up_to_the_bound():
    """A row that falls (θ0 = 1, ω0 = 3) stops at |θ| = θ_b inside a step: the states saved in that step come
    from the step's extension (its end, not the crossing: a fault this test was written for) and the crossing
    time from the same extension; checked against dopri5 at a tight tolerance."""
    pbs = [_problem({**_stiff(1e5), "plant.initial.omega": 3.0}, theta=1.0)]
    a = run_batch(pbs, method="rodas4", rtol=1e-6, atol=1e-8).sim_result(0)
    b = run_batch(pbs, method="dopri5", rtol=1e-10, atol=1e-12).sim_result(0)
    assert a.status.name == b.status.name == "DIVERGED"
    assert a.t_end == pytest.approx(b.t_end, abs=1e-6)
    n = a.t.size - 1  # the last sample is the crossing itself
    scale = np.max(np.abs(b.x[:n, :4]), axis=0)
    assert np.max(np.abs(a.x[:n, :4] - b.x[:n, :4]) / scale) < 100 * 1e-6  # (4.4e-4 with the fault)
    assert np.max(np.abs(a.x[-1, :4] - b.x[-1, :4]) / scale) < 1e-3


def test_rodas4_and_dopri5_agree_on_the_paper_lugre_loop():
    pbs = [_problem(theta=0.2)]
    a = run_batch(pbs, method="rodas4", rtol=1e-8, atol=1e-10).sim_result(0)
    b = run_batch(pbs, method="dopri5", rtol=1e-8, atol=1e-10).sim_result(0)
    assert np.max(np.abs(a.x[:, :4] - b.x[:, :4])) < 1e-5


def test_auto_picks_by_the_spectral_radius_and_stores_why():
    soft, stiff = BatchLoop([_problem()]), BatchLoop([_problem(_stiff(1e5))])
    assert spectral_radius(soft) < RHO_STIFF < spectral_radius(stiff)
    assert choose(soft, "auto", 1e-7)[0] == "dopri5"
    m, why = choose(stiff, "auto", 1e-7)
    assert m == "rodas4" and "stiff" in why.options()["method_choice"] and why.options()["stiffness_rho"] > RHO_STIFF
    res = run_batch([_problem(_stiff(1e5))], method="auto")
    assert res.options["method"].startswith("rodas4") and "stiff" in res.options["method_choice"]


def test_bad_methods_are_refused_in_one_line():
    loop = BatchLoop([_problem()])
    with pytest.raises(UserError, match="did you mean rodas4"):
        choose(loop, "rodsa4", 1e-7)
    hard = BatchLoop([_problem({"plant.friction.model": "coulomb"})])
    with pytest.raises(UserError, match="set-valued"):
        choose(hard, "rodas4", 1e-7)
    assert choose(hard, "auto", 1e-7)[0] == "dopri5"  # auto never picks what cannot run


def test_explicit_method_asked_for_stiff_bristles_warns_once(capsys):
    import fricctl.sim.batch.stiffness as stiffness

    stiffness._WARNED.clear()
    loop = BatchLoop([_problem(_stiff(1e6))])
    choose(loop, "dopri5", 1e-7)
    choose(loop, "dopri5", 1e-7)
    err = capsys.readouterr().err
    assert err.count("warning: the closed loop is stiff") == 1 and "batch.method: rodas4" in err
    choose(BatchLoop([_problem()]), "dopri5", 1e-7)
    assert "stiff" not in capsys.readouterr().err  # sigma0 = 121: no warning


def test_scipy_auto_takes_radau_for_stiff_bristles_only():
    assert _problem().solver.method == "LSODA"  # the paper's sigma0 = 121: as before
    assert _problem(_stiff(1e5)).solver.method == "Radau"
    assert _problem({**_stiff(1e5), "simulation.method": "LSODA"}).solver.method == "LSODA"  # a given method stands


def test_an_interrupt_stops_a_long_implicit_kernel(tmp_path):
    """SIGINT to a one-process sweep inside one long Rodas4 chunk (σ0 = 1e6, 32 × 80 000 s: 1.5 million steps a
    row, 30 s uninterrupted as a whole process on 2 cores at load ≈ 1): the implicit kernel checks the stop
    flag every 1024 steps, as the explicit one does, so the command ends promptly with exit 130 and no
    traceback."""
    import os
    import signal
    import subprocess
    import sys
    import textwrap
    import time

    from fricctl.sim.batch.compiled import build

    build.ensure(False, False, "rodas4")  # compiled before the clock starts
    sw = tmp_path / "stiff.yaml"
    sw.write_text(textwrap.dedent("""
        name: stiff_rodas
        base_config:
          plant: {kind: cartpole, friction: {model: lugre, sigma0: 1.0e6, sigma1: 6350.0}, initial: {theta: 0.2}}
          controller: {kind: lqr}
          simulation: {t_final: 80000, dt_save: 10.0}
        axes:
          plant.initial.theta: {linspace: [0.05, 0.25, 32]}
        batch: {method: rodas4}
        """))
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    p = subprocess.Popen([sys.executable, "-m", "fricctl", "sweep", str(sw), "-o", str(tmp_path / "s.h5"), "-j", "1",
                          "--chunk", "32"], stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env)
    time.sleep(6.0)  # imports, grid, kernel load: the chunk is integrating now
    assert p.poll() is None, p.communicate()
    t0 = time.perf_counter()
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=30)
    assert p.returncode == 130, (out, err)
    assert time.perf_counter() - t0 < 10.0
    assert "Traceback" not in err
