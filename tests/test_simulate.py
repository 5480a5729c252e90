"""Simulator: exact stick/slip, analytic cases, stick-slip benchmark, closed loop, failures."""

import numpy as np
import pytest
from scipy.signal import find_peaks

import fricctl.physics.friction as fr
from fricctl.control.open_loop import OpenLoop
from fricctl.sim.loop import ClosedLoop
from fricctl.sim.problem import Horizon, Plant, Problem
from fricctl.experiment.config import validate
from fricctl.experiment.run import run_experiment
from fricctl.physics.plant import BlockParams
from fricctl.sim.scipy_engine import SetValuedFriction, SolverOptions, simulate


def block_run(force, model="exponential", t_final=3.0, **fp):
    cfg = validate({
        "plant": {"kind": "block", "mass": 1.0, "friction": {"model": model, **fp}},
        "controller": {"kind": "open_loop", "signal": "constant", "amplitude": force},
        "simulation": {"t_final": t_final, "dt_save": 0.01},
    })
    return run_experiment(cfg)


def test_force_below_breakaway_leaves_block_exactly_at_rest():
    res = block_run(0.8)  # < F_s = 0.844 N
    assert res.sim.success
    assert np.all(res.sim.x[:, 0] == 0.0) and np.all(res.sim.x[:, 1] == 0.0)  # no creep at all
    assert np.all(res.sim.stuck)
    np.testing.assert_allclose(res.sim.friction, 0.8)  # static friction balances the force


def test_force_above_breakaway_moves_block():
    res = block_run(0.9)  # > F_s
    assert res.sim.success
    assert res.sim.x[-1, 0] > 0.05 and res.sim.x[-1, 1] > 0
    assert not res.sim.stuck[1:].any()


def test_coulomb_viscous_analytic_velocity():
    """m v̇ = u − F_c − F_v v from rest: v = (u−F_c)/F_v (1 − e^{−F_v t/m})."""
    u, Fc, Fv = 2.0, 0.431, 3.0
    res = block_run(u, model="coulomb", F_v=Fv, F_c=Fc)
    t, v = res.sim.t, res.sim.x[:, 1]
    np.testing.assert_allclose(v, (u - Fc) / Fv * (1 - np.exp(-Fv * t)), atol=1e-8)


def test_coulomb_spring_oscillator_analytic():
    """Mass–spring with Coulomb friction released from x0: each half swing loses 2F_c/k of
    amplitude, half period π√(m/k), and it sticks for good once |x| ≤ F_c/k."""
    m, k, Fc, x0 = 1.0, 4.0, 0.5, 1.0
    P = BlockParams(mass=m, spring_k=k)
    T = 8.0
    problem = Problem(Plant("block", P, fr.FrictionParams(model="coulomb", F_c=Fc, F_v=0.0), [x0, 0.0]), OpenLoop(),
                      horizon=Horizon(T, T / 8000), solver=SolverOptions(rtol=1e-10, atol=1e-12))
    assert isinstance(ClosedLoop(problem).friction_spec(), SetValuedFriction)
    sim = simulate(problem)
    assert sim.success
    d = Fc / k  # 0.125
    # amplitudes: 1 → −0.75 → 0.5 → −0.25 → 0 (|0| ≤ 0.125: stuck at x = 0.0)
    half = np.pi * np.sqrt(m / k)
    for j, xe in enumerate([-0.75, 0.5, -0.25, 0.0], start=1):
        i = np.searchsorted(sim.t, j * half)
        assert sim.x[i, 0] == pytest.approx(xe, abs=1e-6)
    assert np.all(sim.stuck[sim.t > 4 * half + 1e-3])
    assert sim.n_switches == 4


def _peaks(res):
    t, x = res.sim.t, res.sim.x[:, 0]
    Fs = 2.0 * (0.1 * t - x)
    pk, _ = find_peaks(Fs, prominence=0.2)
    return t[pk], Fs[pk]


@pytest.mark.parametrize("name", ["stick_slip", "stick_slip_exponential"])
def test_stick_slip_benchmark_periodic_with_peak_near_Fs(name):
    from fricctl.experiment.config import load_config

    cfg, _ = load_config(f"configs/benchmarks/{name}.yaml")
    res = run_experiment(cfg)
    assert res.sim.success
    tp, Fp = _peaks(res)
    assert len(tp) >= 3
    periods = np.diff(tp)
    assert np.ptp(periods) < 0.02 * periods.mean()  # periodic
    assert np.all(np.abs(Fp - 1.5) < 0.06)  # peaks at about F_s = 1.5 N
    assert np.ptp(Fp) < 1e-3
    # first slip when the spring force first reaches ≈ F_s: t ≈ 1.5 / (k·0.1) = 7.5 s
    assert 7.3 < tp[0] < 8.0


def test_exponential_and_lugre_benchmarks_agree_on_period():
    from fricctl.experiment.config import load_config

    p = []
    for name in ("stick_slip", "stick_slip_exponential"):
        cfg, _ = load_config(f"configs/benchmarks/{name}.yaml")
        tp, _ = _peaks(run_experiment(cfg))
        p.append(np.diff(tp).mean())
    assert p[0] == pytest.approx(p[1], rel=0.05)


def _cartpole(model, theta0=0.2325, **kw):
    cfg = validate({
        "plant": {"kind": "cartpole", "friction": {"model": model}, "initial": {"theta": theta0}},
        "controller": {"kind": "lqr", **kw},
        "simulation": {"t_final": 15.0, "dt_save": 0.01},
    })
    return run_experiment(cfg)


def test_frictionless_lqr_converges_to_origin():
    res = _cartpole("none")
    assert res.sim.success and res.metrics["stabilized"] and res.metrics["converged"]
    assert np.abs(res.sim.x[-1, :4]).max() < 1e-4


def test_lqr_predicted_cost_matches_measured_for_small_angle():
    """For a small initial angle the linear closed loop is exact to O(θ0³): J ≈ x0ᵀPx0."""
    cfg = validate({"plant": {"friction": {"model": "none"}, "initial": {"theta": 0.01}},
                    "controller": {"kind": "lqr", "design": {"model": "nominal"}},
                    "simulation": {"t_final": 30.0, "dt_save": 0.005}})
    res = run_experiment(cfg)
    assert res.metrics["cost"] == pytest.approx(res.metrics["predicted_cost"], rel=2e-3)


@pytest.mark.parametrize("model", ["coulomb", "exponential"])
def test_hard_friction_stick_holds_exactly(model):
    """Whenever the cart is stuck, v and p are exactly constant and |F| ≤ break-away."""
    res = _cartpole(model)
    st = res.sim.stuck
    if st.any():
        assert np.all(res.sim.x[st, 2] == 0.0)
        lvl = fr.FrictionParams(model=model).breakaway
        assert np.all(np.abs(res.sim.friction[st]) <= lvl * (1 + 1e-6))


def test_divergence_is_recorded_not_raised():
    # the pole starts beyond what a tiny actuator can hold: it falls
    res = _cartpole("none", theta0=0.6, u_max=0.5)
    assert res.sim.status == "diverged"
    assert "theta" in res.sim.message
    assert res.metrics["stabilized"] is False


def test_wall_clock_budget_ends_run():
    cfg = validate({"plant": {"friction": {"model": "lugre"}},
                    "simulation": {"t_final": 20.0, "max_wall_time": 0.05, "rtol": 1e-12, "atol": 1e-14,
                                   "method": "RK45"}})
    res = run_experiment(cfg)
    assert res.sim.status == "timeout" and res.metrics["stabilized"] is False
