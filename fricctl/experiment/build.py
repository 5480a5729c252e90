"""From a validated Config to a closed loop: controller design and loop assembly.

``build_controller(cfg)`` designs the configured controller (LQR on the design model's
linearisation, or the NOC polynomial policy) and returns the controller block with the data to
store; ``build_loop`` assembles the truth plant, controller and compensator; ``simulate_loop`` runs
it with the scipy event engine on the config's save grid and bounds.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np

from fricctl.design.lqr import dlqr, lqi, lqr, zoh
from fricctl.design.models import DesignModel, cartpole_design_model
from fricctl.errors import DesignError
from fricctl.experiment.config import CartPolePlant, Config
from fricctl.control.feedback import StateFeedback
from fricctl.control.open_loop import OpenLoop
from fricctl.sim.problem import Actuator, Bounds, Horizon, Plant, Problem
from fricctl.sim.result import SimResult, SolverOptions
from fricctl.sim.sampled.driver import simulate_sampled
from fricctl.sim.sampled.spec import SampledSpec, Sensors
from fricctl.sim.scipy_engine import simulate


@dataclass
class ControllerInfo:
    kind: str
    arrays: dict = field(default_factory=dict)  # A, B, K, P, Q, R, ...
    attrs: dict = field(default_factory=dict)  # order, design_model, smoothing, design_time, ...
    groups: dict = field(default_factory=dict)  # e.g. {"u_terms/3": {...}}
    policy: object = None
    design_model: DesignModel | None = None


def design_params(cfg: Config):
    """Plant parameters the controller is designed on (nominal overrides for robustness)."""
    P = cfg.plant.to_params()
    ov = cfg.controller.design.nominal if hasattr(cfg.controller, "design") else None
    return replace(P, **ov) if ov else P


def make_design_model(cfg: Config) -> DesignModel:
    c = cfg.controller
    fp = cfg.plant.friction.to_params()
    return cartpole_design_model(design_params(cfg), fp, c.design.model, c.design.smoothing.to_smoothing())


def design_controller(cfg: Config) -> ControllerInfo:
    """Design the configured LQR or NOC controller on the design model (data to store, no block)."""
    c = cfg.controller
    if c.kind == "none":
        return ControllerInfo("none")
    if c.kind == "open_loop":
        return ControllerInfo("open_loop", attrs={"signal": c.signal})
    if c.kind == "velocity_pi":
        return ControllerInfo("velocity_pi", attrs={"kp": c.kp, "ki": c.ki})
    t0 = time.perf_counter()
    dm = make_design_model(cfg)
    n = dm.n
    Q, R = c.Q_matrix(n), c.R_matrix()
    A, B = dm.linearize()
    A, B = motor_design_model(cfg, A, B)
    integral = next((x for x in cfg.compensators if x.kind == "integral"), None)
    extra_arrays = {}
    disc: dict = {}
    try:
        if integral is None:
            K, P, E = lqr(A, B, Q, R)
            K, P, E, disc = discretized_lqr(cfg, A, B, Q, R, (K, P, E))
        else:  # LQI: ξ = ∫(p − p_ref) dt as an extra design state; the state part K_x is the controller's gain
            K, K_i, P, E = lqi(A, B, Q, R, integral.q_i, index=0)
            extra_arrays["K_i"] = K_i
    except DesignError as exc:  # name the config section the error is about
        raise DesignError(f"controller: {exc}") from None
    attrs = {
        "design_model": dm.kind,
        "smoothing": dm.smoothing,
        "design_friction_model": dm.friction_model,
        "design_states": list(dm.state_names),
        "order": 1,
    }
    attrs.update(disc)
    if integral is not None:
        attrs["integral"] = "LQI: u = K x + K_i ∫(p − p_ref) dt; P and the eigenvalues are the augmented design's"
    groups: dict = {}
    if c.kind == "lqr":
        attrs["design_time"] = time.perf_counter() - t0
        pol_obj = None
    else:
        from fricctl.design.noc import design as noc_design

        try:
            pol_obj = noc_design(dm.f, dm.states, dm.inputs, Q, R, c.order)
        except DesignError as exc:
            raise DesignError(f"controller: {exc}") from None
        attrs["order"] = int(c.order)
        attrs["design_time"] = time.perf_counter() - t0
        dt = getattr(pol_obj, "design_time", None)
        for k in ("expansion", "recursion", "total"):
            if hasattr(dt, k):
                attrs[f"design_time_{k}"] = float(getattr(dt, k))
        # homogeneous coefficients per degree: /controller/u_terms/<d>/{exponents,coeffs}, V_terms
        for key, val in pol_obj.to_arrays().items():
            parts = key.split("/")
            if len(parts) == 3:
                groups.setdefault(f"{parts[0]}_terms", {}).setdefault(parts[1], {})[parts[2]] = np.asarray(val)
    if n == 5 and c.design.z_source:
        attrs["z_source"] = c.design.z_source
    return ControllerInfo(
        kind=c.kind,
        arrays={"A": A, "B": B, "K": K, "P": P, "Q": Q, "R": R, "closed_loop_eigenvalues": E, **extra_arrays},
        attrs=attrs, groups=groups, policy=pol_obj, design_model=dm,
    )


def motor_design_model(cfg: Config, A, B):
    r"""(A, B) of the design, with the motor when the controller commands a voltage (docs/rig.md § Motor):
    u = a V − b v gives :math:`A_m = A - b\,B e_v^T`, :math:`B_m = a B` (e_v picks v)."""
    mo = cfg.rig.motor
    if not (cfg.rig.sampled and mo.enabled and mo.command == "voltage"):
        return A, B
    mp = mo.to_params()
    A = np.array(A, float)
    A[:, 2] -= mp.back_emf_damping * np.asarray(B, float)[:, 0]
    return A, mp.force_gain * np.asarray(B, float)


def discretized_lqr(cfg: Config, A, B, Q, R, continuous):
    r"""``rig.sampling.discretize: zoh``: the LQR of the ZOH model at T = 1/rate_hz (:func:`fricctl.design.lqr.dlqr`)
    with the weights Q T, R T (so S approximates the continuous P and x0ᵀSx0 the cost); else the continuous
    design. Returns (K, P, E, attrs)."""
    s = cfg.rig.sampling
    if not cfg.rig.sampled or s.discretize != "zoh":
        return (*continuous, {})
    T = 1.0 / s.rate_hz
    Phi, Gam = zoh(A, B, T)
    K, S, E = dlqr(Phi, Gam, Q * T, R * T)
    return K, S, E, {"discretize": "zoh", "sample_period": T, "continuous_K": np.asarray(continuous[0])[0].tolist()}


def sampled_spec(cfg: Config) -> SampledSpec | None:
    """The discrete side of the loop from ``rig`` (None: the continuous loop)."""
    r = cfg.rig
    if not r.sampled:
        return None
    se = r.sensors
    sensors = Sensors(resolution_p=se.resolution_p or 0.0, resolution_theta=se.resolution_theta or 0.0,
                      noise_p=se.noise_p, noise_theta=se.noise_theta, seed=se.seed, velocity=se.velocity,
                      cutoff_hz=se.cutoff_hz, process_noise=se.process_noise)
    A = B = None
    if se.velocity == "observer":  # the 4-state linear design model, force input
        A, B = make_design_model(cfg).linearize()
        A, B = A[:4, :4], B[:4]
    return SampledSpec(period=1.0 / r.sampling.rate_hz, delay=r.sampling.delay_samples, sensors=sensors,
                       motor=r.motor.to_params() if r.motor.enabled else None, command=r.motor.command,
                       design_A=A, design_B=B, slew=r.sampling.slew if r.sampling.slew is not None else np.inf)


def controller_block(cfg: Config, info: ControllerInfo):
    """The controller block of a designed controller: StateFeedback, OpenLoop or None.

    Per-run numbers (p_ref, the plant friction of the observer) come from ``cfg``, so one design
    (``info``) can serve configs that differ only in those.
    """
    c = cfg.controller
    if c.kind == "none":
        return None
    if c.kind == "open_loop":
        return OpenLoop(c.signal, c.amplitude, c.t_start, c.rate, c.frequency_hz, c.offset)
    if c.kind == "velocity_pi":
        from fricctl.control.velocity_pi import VelocityPI

        return VelocityPI(c.kp, c.ki, c.v_min, c.v_max, c.steps, c.dwell, c.alternate, c.travel,
                          vel_index=2 if isinstance(cfg.plant, CartPolePlant) else 1)
    n = info.design_model.n
    return StateFeedback(
        K=np.asarray(info.arrays["K"])[0], n_design=n, policy=info.policy,
        z_source=c.design.z_source if n == 5 else None, friction=cfg.plant.friction.to_params(),
        observer_gain=c.design.observer_gain, p_ref=cfg.metrics.p_ref, label=c.kind,
    )


def build_controller(cfg: Config) -> tuple[object | None, ControllerInfo]:
    """Design the configured controller; return (controller block, info to store)."""
    info = design_controller(cfg)
    return controller_block(cfg, info), info


def plant_initial_state(cfg: Config) -> np.ndarray:
    """[p, θ, v, ω] or [x, v], then the friction model's state z(0) (LuGre's z), from ``plant.initial``."""
    ic = cfg.plant.initial
    if isinstance(cfg.plant, CartPolePlant):
        x = [ic.p, ic.theta, ic.v, ic.omega]
    else:
        x = [ic.x, ic.v]
    x += cfg.plant.friction.law.initial_state(ic.z)
    return np.array(x, dtype=float)


def solver_options(cfg: Config) -> SolverOptions:
    s = cfg.simulation
    method = s.method
    if method == "auto":
        method = "LSODA" if cfg.plant.friction.law.stiff else "DOP853"  # a stiff friction state (LuGre's z)
    return SolverOptions(method=method, rtol=s.rtol, atol=s.atol, max_step=s.max_step,
                         max_events=s.max_events, max_wall_time=s.max_wall_time)


def build_problem(cfg: Config, controller, compensators=(), *, t_final: float | None = None,
                  disturbance: Callable[[float], float] | None = None) -> Problem:
    """The config's closed loop as a :class:`fricctl.sim.problem.Problem` (the engines' input).

    Parameters
    ----------
    controller :
        Block from :func:`build_controller` (or None).
    compensators : sequence of blocks
        E.g. an :class:`fricctl.control.aad.AADBlock`.
    t_final : float, optional
        Horizon instead of ``simulation.t_final`` (the AAD identification run).
    disturbance : callable, optional
        External force d_ext(t) on the contact, added to the friction force (tests).
    """
    s = cfg.simulation
    kind = "cartpole" if isinstance(cfg.plant, CartPolePlant) else "block"  # cartpole_locked: a block of mass M + m
    plant = Plant(kind, cfg.plant.to_params(), cfg.plant.friction.to_params(), plant_initial_state(cfg), disturbance)
    problem = Problem(
        plant=plant, controller=controller, compensators=tuple(compensators),
        actuator=Actuator(getattr(cfg.controller, "u_max", None)),
        horizon=Horizon(s.t_final if t_final is None else t_final, s.dt_save),
        bounds=Bounds(theta=s.theta_bound, position=s.position_bound,
                      track=cfg.rig.track.half_length if cfg.rig.track.half_length is not None else np.inf),
        solver=solver_options(cfg), sampled=sampled_spec(cfg),
    )
    if s.method == "auto" and problem.sampled is None:  # a stiff friction state: Radau, by the batched engine's rule
        from fricctl.sim.batch.stiffness import scipy_method

        stiff = scipy_method(problem)
        if stiff is not None:
            problem = replace(problem, solver=replace(problem.solver, method=stiff))
    return problem


def build_loop(cfg: Config, controller, compensator=None, disturbance=None) -> Problem:
    """:func:`build_problem` with at most one compensator (the call of earlier versions)."""
    return build_problem(cfg, controller, () if compensator is None else (compensator,), disturbance=disturbance)


def simulate_loop(cfg: Config, problem: Problem, t_final: float | None = None) -> tuple[SimResult, np.ndarray]:
    """Simulate with the scipy engine; returns (SimResult, control samples (n_t, 3): u, u_ctrl, u_comp)."""
    if t_final is not None:
        problem = replace(problem, horizon=Horizon(t_final, problem.horizon.dt_save))
    sim = simulate(problem) if problem.sampled is None else simulate_sampled(problem)
    return sim, np.column_stack([sim.u, sim.u_controller, sim.u_compensator]).reshape(-1, 3)


__all__ = ["ControllerInfo", "build_controller", "design_controller", "controller_block", "build_problem",
           "build_loop", "design_params", "make_design_model", "plant_initial_state", "solver_options",
           "simulate_loop", "DesignError"]
