"""From a validated Config to a closed loop: controller design and loop assembly.

``build_controller(cfg)`` designs the configured controller (its declaration in
:mod:`fricctl.experiment.controllers`: LQR on the design model's linearisation, the NOC polynomial
policy, ...) and returns the controller block with the data to store; ``build_loop`` assembles the
truth plant, controller and compensator; ``simulate_loop`` runs it with the scipy event engine on the
config's save grid and bounds.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Callable

import numpy as np

from fricctl.errors import DesignError
from fricctl.experiment.config import CartPolePlant, Config
from fricctl.experiment.controllers import registry as controllers
from fricctl.experiment.controllers.base import ControllerInfo
from fricctl.experiment.controllers.design import (discretized_lqr, design_params, make_design_model,  # noqa: F401
                                                   motor_design_model)  # (re-exported: their home before the registry)
from fricctl.sim.problem import Actuator, Bounds, Horizon, Plant, Problem
from fricctl.sim.result import SimResult, SolverOptions
from fricctl.sim.sampled.driver import simulate_sampled
from fricctl.sim.sampled.spec import SampledSpec, Sensors
from fricctl.sim.scipy_engine import simulate


def design_controller(cfg: Config) -> ControllerInfo:
    """Design the configured controller (data to store, no block): its declaration's
    :meth:`fricctl.experiment.controllers.base.Controller.design` (LQR / NOC on the design model)."""
    return controllers.of(cfg).design(cfg)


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
    """The controller block of a designed controller (StateFeedback, OpenLoop, VelocityPI or None): its
    declaration's :meth:`fricctl.experiment.controllers.base.Controller.block`.

    Per-run numbers (p_ref, the plant friction of the observer) come from ``cfg``, so one design
    (``info``) can serve configs that differ only in those.
    """
    return controllers.of(cfg).block(cfg, info)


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
    if (s.method == "auto" and problem.sampled is None and kind == "cartpole" and not problem.compensators
            and plant.friction.law.stiff):  # a stiff friction state: Radau, by the batched engine's rule (docs/solvers.md)
        from fricctl.errors import NotBatchable
        from fricctl.sim.batch import BatchLoop
        from fricctl.sim.batch.stiffness import scipy_method

        try:
            stiff = scipy_method(BatchLoop([problem]))
        except NotBatchable:
            stiff = None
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
