"""Friction compensators (fricctl/control/compensators, docs/compensators.md): physics of each block.

Every test compares with an analytic prediction or with the loop without the block, so it fails if
the block is wrong: the LuGre observer's error decays as exp(−∫|v|/g dt); exact Coulomb feedforward
removes the flat spots of a block tracking a slow sine; LQI removes a constant-load offset (and its
output converges to the load); σ-modification bounds the AAD parameters under a constant
disturbance (the seed's law winds them up); zero-amplitude dither is the uncompensated loop.
"""

from dataclasses import dataclass, replace

import numpy as np
import pytest

import fricctl.physics.friction as fr
from fricctl.control.compensators import AdaptiveCoulomb, LuGreObserver, ModelFeedforward
from fricctl.control.open_loop import OpenLoop
from fricctl.experiment.aad import run_with_aad
from fricctl.experiment.build import build_controller, build_problem
from fricctl.experiment.compensate import build_blocks, plant_acceleration
from fricctl.experiment.config import validate
from fricctl.physics.plant import BlockParams
from fricctl.sim.problem import Horizon, Plant, Problem
from fricctl.sim.result import SolverOptions
from fricctl.sim.scipy_engine import simulate


@dataclass
class SineTracker:
    """Test-local PD tracking x_r = A sin(2π f t) on the block: u = k_p (x_r − x) + k_d (ẋ_r − v)."""

    A: float = 0.1
    f: float = 0.1
    kp: float = 20.0
    kd: float = 5.0
    n_states: int = 0
    state_names: tuple = ()
    kind: str = "test_tracker"

    def reference(self, t):
        w = 2 * np.pi * self.f
        return self.A * np.sin(w * t), self.A * w * np.cos(w * t)

    def initial_state(self):
        return np.zeros(0)

    def output(self, t, xp, xc):
        xr, vr = self.reference(t)
        return self.kp * (xr - xp[0]) + self.kd * (vr - xp[1])

    def derivative(self, t, xp, xc, u):
        return np.zeros(0)


def _block_problem(friction, controller, compensators=(), x0=(0.0, 0.0), T=20.0):
    plant = Plant("block", BlockParams(), friction, np.array(x0))
    solver = SolverOptions(method="LSODA" if friction.model == "lugre" else "DOP853", rtol=1e-10, atol=1e-12)
    return Problem(plant=plant, controller=controller, compensators=compensators, horizon=Horizon(T, 0.001),
                   solver=solver)


def test_lugre_observer_converges_to_the_true_bristle_state_at_the_predicted_rate():
    p = fr.FrictionParams(model="lugre")
    z0 = 0.004  # the plant's bristle starts deflected; the observer starts at ẑ = 0
    obs = LuGreObserver(estimate=p, gain=0.0, vel_index=1, pos_index=0)
    prob = _block_problem(p, OpenLoop(signal="sine", amplitude=2.0, frequency_hz=0.5), (obs,), x0=(0.0, 0.0, z0),
                          T=6.0)
    sim = simulate(prob)
    assert sim.success
    z, zh, v = sim.x[:, 2], sim.x[:, 3], sim.x[:, 1]
    err = z - zh
    assert abs(err[-1]) < 1e-4 * z0  # converged (persistent motion: the sine breaks the contact away)
    # z̃' = −|v| z̃ / g(v) exactly (k = 0, exact parameters): the decay is exp(−∫|v|/g dt)
    rate = np.abs(v) / fr.lugre_g(v, p)
    decay = np.exp(-np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(sim.t))]))
    k = int(np.argmax(decay < 0.05))  # where the error has fallen to 5 % (still far above the solver's floor)
    assert k > 0
    assert err[k] / err[0] == pytest.approx(decay[k], rel=2e-2)
    # a wrong σ0 leaves an error the exact observer does not have
    wrong = LuGreObserver(estimate=replace(p, sigma0=1.3 * p.sigma0), vel_index=1)
    sim_w = simulate(_block_problem(p, OpenLoop(signal="sine", amplitude=2.0, frequency_hz=0.5), (wrong,),
                                    x0=(0.0, 0.0, z0), T=6.0))
    assert np.max(np.abs(sim_w.x[-500:, 2] - sim_w.x[-500:, 3])) > 1e3 * abs(err[-1])


def _tracking_error(sim, ctrl):
    t = sim.t
    tail = t >= t[-1] - 1.0 / ctrl.f  # the last period
    xr, _ = ctrl.reference(t[tail])
    return np.max(np.abs(sim.x[tail, 0] - xr)), np.mean(sim.stuck[tail])


def test_exact_coulomb_feedforward_removes_the_flat_spots_of_a_block_tracking_a_slow_sine():
    p = fr.FrictionParams(model="coulomb")
    ctrl = SineTracker()
    e0, stuck0 = _tracking_error(simulate(_block_problem(p, ctrl)), ctrl)
    e_free, _ = _tracking_error(simulate(_block_problem(fr.FrictionParams(model="none"), ctrl)), ctrl)
    # without compensation the block sticks at each reversal (flat spots) and lags far behind
    assert stuck0 > 0.3 and e0 > 10 * e_free
    empty = np.zeros(0)
    ff = ModelFeedforward(estimate=p, v_eps=1e-3, assist=True, demand=lambda t, xp: ctrl.output(t, xp, empty),
                          vel_index=1)
    e1, stuck1 = _tracking_error(simulate(_block_problem(p, ctrl, (ff,))), ctrl)
    # stated bound: within 1 mm of the frictionless loop's own tracking error, stuck < 5 % of the period
    assert e1 < e_free + 1e-3
    assert stuck1 < 0.05


def test_adaptive_coulomb_estimate_converges_to_the_true_level_on_a_sliding_block():
    p = fr.FrictionParams(model="coulomb", F_c=0.6)
    cfg = validate({"plant": {"kind": "block", "friction": {"model": "coulomb"}}, "controller": {"kind": "none"}}, "t")
    blk = AdaptiveCoulomb(gain=4.0, v_eps=1e-3, F_v=p.F_v, accel=plant_acceleration(cfg), vel_index=1)
    sim = simulate(_block_problem(p, OpenLoop(signal="sine", amplitude=3.0, frequency_hz=0.2), (blk,), T=15.0))
    Fc_hat = np.array([blk.estimate(x[:2], x[2:]) for x in sim.x])
    moving = np.abs(sim.x[:, 1]) > 0.05
    assert abs(Fc_hat[-1] - p.F_c) < 0.02 * p.F_c or abs(Fc_hat[moving][-1] - p.F_c) < 0.02 * p.F_c
    assert Fc_hat[0] == 0.0


def _cfg(comp, friction="none", theta=0.1, T=30.0, **ctrl):
    return validate({"plant": {"friction": {"model": friction}, "initial": {"theta": theta}},
                     "controller": {"kind": "lqr", **ctrl}, "compensator": comp,
                     "simulation": {"t_final": T, "dt_save": 0.01}}, "t")


def _run(cfg, disturbance=None):
    ctrl, info = build_controller(cfg)
    sim = simulate(build_problem(cfg, ctrl, build_blocks(cfg, ctrl, info), disturbance=disturbance))
    return sim, info


def test_integral_action_removes_a_constant_load_offset_on_a_frictionless_cart():
    load = 0.5  # N, acting on the cart like friction
    sim0, info0 = _run(_cfg({"kind": "none"}), lambda t: load)
    sim1, info1 = _run(_cfg({"kind": "integral", "q_i": 10.0}), lambda t: load)
    assert sim0.success and sim1.success
    # LQR alone: the load is balanced by the position gain at rest (θ = 0): u = K_p p = load (u = K x)
    assert sim0.x[-1, 0] == pytest.approx(load / info0.arrays["K"][0, 0], rel=1e-3)
    assert abs(sim1.x[-1, 0]) < 1e-4 * abs(sim0.x[-1, 0])
    # at the LQI's rest the integral's force carries the whole load
    assert sim1.u_compensator[-1] == pytest.approx(load, rel=1e-4)


def test_integral_anti_windup_stops_the_integrator_while_saturated():
    cfg = _cfg({"kind": "integral", "q_i": 10.0, "anti_windup": True}, theta=0.3, T=10.0, u_max=3.0)
    cfg_free = _cfg({"kind": "integral", "q_i": 10.0, "anti_windup": False}, theta=0.3, T=10.0, u_max=3.0)
    sim, _ = _run(cfg)
    sim_free, _ = _run(cfg_free)
    sat = np.abs(sim.u) >= 3.0 * (1 - 1e-9)
    assert sat.any()
    # the integral state stays smaller in magnitude with anti-windup than without
    assert np.max(np.abs(sim.x[:, 4])) < np.max(np.abs(sim_free.x[:, 4]))


def test_sigma_modification_keeps_the_aad_parameters_bounded_under_a_constant_disturbance():
    d = 0.8
    amps = {}
    for sigma in (0.0, 1.0):
        cfg = _cfg({"kind": "aad", "source": "oracle", "frequencies_hz": [0.15], "gamma": 50, "sigma": sigma}, T=20.0)
        ctrl, info = build_controller(cfg)
        _, sim, _, extra = run_with_aad(cfg, ctrl, info, disturbance=lambda t: d)
        A = extra["aad"]["datasets"]["amplitude"][:, 0]
        amps[sigma] = A
    # the seed's law (σ = 0) winds up: a sinusoid cannot represent a constant, θ keeps growing (over 20 s to
    # 13.5 d, 3.1 d at 5 s, 7.9 d at 10 s; over 40 s it went on to 20 d: the claim needs no longer horizon)
    A0 = amps[0.0]
    assert A0[-1] > 10 * d and A0[-1] > A0[len(A0) // 2] > A0[len(A0) // 4]
    # σ-modification: |θ| ≤ |y| / (2σ − 1) for one oracle frequency (|φ|² = 1, ε = (y − θᵀφ)/2)
    assert np.max(amps[1.0]) <= d / (2 * 1.0 - 1) + 1e-9


def test_dither_of_zero_amplitude_is_the_uncompensated_loop_exactly():
    sim0, _ = _run(_cfg({"kind": "none"}, friction="lugre", theta=0.2325, T=5.0))
    sim1, _ = _run(_cfg({"kind": "dither", "amplitude": 0.0, "frequency_hz": 7.0}, friction="lugre", theta=0.2325,
                        T=5.0))
    assert np.array_equal(sim0.x, sim1.x) and np.array_equal(sim0.u, sim1.u)
    sim2, _ = _run(_cfg({"kind": "dither", "amplitude": 0.5, "frequency_hz": 7.0}, friction="lugre", theta=0.2325,
                        T=5.0))
    assert not np.allclose(sim0.x, sim2.x)


def test_stacked_blocks_add_their_forces_in_the_config_order():
    cfg = _cfg([{"kind": "integral"}, {"kind": "dither", "amplitude": 0.3, "frequency_hz": 2.0}], T=2.0)
    ctrl, info = build_controller(cfg)
    blocks = build_blocks(cfg, ctrl, info)
    prob = build_problem(cfg, ctrl, blocks)
    assert [b.name for b in blocks] == ["integral", "dither"]
    assert prob.state_names[-1] == "int_e"
    sim = simulate(prob)
    k = 37
    xs = sim.x[k, prob.layout["integral"]]
    assert sim.u_compensator[k] == pytest.approx(blocks[0].K_i * xs[0] + 0.3 * np.sin(2 * np.pi * 2.0 * sim.t[k]))


def test_ops_definitions_agree_between_numpy_and_sympy():
    import sympy as sp

    from fricctl.control.compensators.adaptive_coulomb import model_friction
    from fricctl.control.compensators.feedforward import feedforward_force
    from fricctl.control.compensators.lugre_observer import observer_force

    v, u, z, e = sp.symbols("v u z e")
    est = fr.FrictionParams(model="exponential")
    lug = fr.FrictionParams(model="lugre")
    cases = [
        (feedforward_force(v, u, est, 0.01, 0.05, True, 0.5, fr.SYMPY),
         lambda V, U, Z, E: feedforward_force(V, U, est, 0.01, 0.05, True, 0.5)),
        (observer_force(v, e, z, lug, 2.0, 0.0, fr.SYMPY), lambda V, U, Z, E: observer_force(V, E, Z, lug, 2.0, 0.0)),
        (model_friction(v, z, 3.0, 0.01, 1.0, fr.SYMPY), lambda V, U, Z, E: model_friction(V, Z, 3.0, 0.01, 1.0)),
    ]
    rng = np.random.default_rng(1)
    for expr, f in cases:
        fn = sp.lambdify((v, u, z, e), expr, "numpy")
        for V, U, Z, E in rng.normal(scale=[0.05, 1.0, 0.003, 0.1], size=(20, 4)):
            assert float(fn(V, U, Z, E)) == pytest.approx(float(f(V, U, Z, E)), rel=1e-12, abs=1e-14)


def test_aad_dead_zone_wider_than_the_error_freezes_the_parameters():
    # with δ0 above any normalised error the law never adapts: θ ≡ 0 and the loop is the uncompensated one
    base = {"kind": "aad", "source": "oracle", "frequencies_hz": [0.15], "gamma": 50}
    cfg = _cfg({**base, "dead_zone": 1e3}, friction="lugre", theta=0.2325, T=10.0)
    ctrl, info = build_controller(cfg)
    _, sim, _, extra = run_with_aad(cfg, ctrl, info)
    assert np.all(extra["aad"]["datasets"]["theta"] == 0.0)
    sim0, _ = _run(_cfg({"kind": "none"}, friction="lugre", theta=0.2325, T=10.0))
    # θ ≡ 0 makes the AAD's force exactly zero: the loop is the uncompensated one ...
    assert np.all(sim.u_compensator == 0.0)
    # ... up to the solver's path (LSODA sees more states, so it takes other steps). This sticking LuGre loop
    # amplifies a path difference (measured with scipy 1.17: 4e-8 of each state's range by 2 s, 3e-6 by
    # 4 s, 1e-4 by 10 s at rtol 1e-8), so the trajectories are compared before it has grown: the first 2 s
    early = sim0.t <= 2.0
    assert np.all(np.abs(sim.x[early, :5] - sim0.x[early]) <= 1e-6 * np.abs(sim0.x).max(axis=0))
    # a narrow dead zone still adapts
    cfg = _cfg({**base, "dead_zone": 1e-3}, friction="lugre", theta=0.2325, T=10.0)
    _, _, _, extra = run_with_aad(cfg, ctrl, info)
    assert np.max(np.abs(extra["aad"]["datasets"]["theta"])) > 1e-2
