"""From a validated Config to a closed loop: controller design and loop assembly.

``build_controller(cfg)`` designs the configured controller (LQR on the design model's
linearisation, or the NOC polynomial policy) and returns the controller block with the data to
store; ``build_loop`` assembles the truth plant, controller and compensator; ``simulate_loop`` runs
it with the scipy event engine on the config's save grid and bounds.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from fricctl.design.lqr import lqr
from fricctl.design.models import DesignModel, cartpole_design_model
from fricctl.errors import DesignError
from fricctl.experiment.config import CartPolePlant, Config
from fricctl.sim.loop import ClosedLoop, OpenLoop, StateFeedback
from fricctl.sim.scipy_engine import SimResult, SolverOptions, simulate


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



def build_controller(cfg: Config) -> tuple[object | None, ControllerInfo]:
    """Design the configured controller; return (controller block, info to store)."""
    c = cfg.controller
    if c.kind == "none":
        return None, ControllerInfo("none")
    if c.kind == "open_loop":
        ctrl = OpenLoop(c.signal, c.amplitude, c.t_start, c.rate, c.frequency_hz, c.offset)
        return ctrl, ControllerInfo("open_loop", attrs={"signal": c.signal})
    t0 = time.perf_counter()
    dm = make_design_model(cfg)
    n = dm.n
    Q, R = c.Q_matrix(n), c.R_matrix()
    A, B = dm.linearize()
    try:
        K, P, E = lqr(A, B, Q, R)
    except DesignError as exc:  # name the config section the error is about
        raise DesignError(f"controller: {exc}") from None
    attrs = {
        "design_model": dm.kind,
        "smoothing": dm.smoothing,
        "design_friction_model": dm.friction_model,
        "design_states": list(dm.state_names),
        "order": 1,
    }
    groups: dict = {}
    if c.kind == "lqr":
        policy = lambda xd, K=K: float(K[0] @ xd)  # noqa: E731
        attrs["design_time"] = time.perf_counter() - t0
        pol_obj = None
    else:
        from fricctl.design.noc import design as noc_design

        try:
            pol_obj = noc_design(dm.f, dm.states, dm.inputs, Q, R, c.order)
        except DesignError as exc:
            raise DesignError(f"controller: {exc}") from None
        policy = lambda xd, pol=pol_obj: float(np.asarray(pol(xd)).reshape(-1)[0])  # noqa: E731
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
    z_source = c.design.z_source if n == 5 else None
    ctrl = StateFeedback(
        policy=policy, n_design=n, z_source=z_source, friction=cfg.plant.friction.to_params(),
        observer_gain=c.design.observer_gain, p_ref=cfg.metrics.p_ref, label=c.kind,
    )
    if z_source:
        attrs["z_source"] = z_source
    info = ControllerInfo(
        kind=c.kind,
        arrays={"A": A, "B": B, "K": K, "P": P, "Q": Q, "R": R, "closed_loop_eigenvalues": E},
        attrs=attrs, groups=groups, policy=pol_obj, design_model=dm,
    )
    return ctrl, info



def build_loop(cfg: Config, controller, compensator=None) -> ClosedLoop:
    kind = cfg.plant.kind
    u_max = getattr(cfg.controller, "u_max", None)
    return ClosedLoop(kind, cfg.plant.to_params(), cfg.plant.friction.to_params(), controller, compensator, u_max)



def plant_initial_state(cfg: Config, loop: ClosedLoop) -> np.ndarray:
    ic = cfg.plant.initial
    if isinstance(cfg.plant, CartPolePlant):
        x = [ic.p, ic.theta, ic.v, ic.omega]
    else:
        x = [ic.x, ic.v]
    if loop.friction.model == "lugre":
        x.append(ic.z)
    return np.array(x, dtype=float)



def solver_options(cfg: Config) -> SolverOptions:
    s = cfg.simulation
    method = s.method
    if method == "auto":
        method = "LSODA" if cfg.plant.friction.model == "lugre" else "DOP853"
    return SolverOptions(method=method, rtol=s.rtol, atol=s.atol, max_step=s.max_step,
                         max_events=s.max_events, max_wall_time=s.max_wall_time)



def simulate_loop(cfg: Config, loop: ClosedLoop, t_final: float | None = None) -> tuple[SimResult, np.ndarray]:
    """Simulate a closed loop; returns (SimResult, control samples (n_t, 3): u, u_ctrl, u_comp)."""
    T = cfg.simulation.t_final if t_final is None else t_final
    n_save = int(round(T / cfg.simulation.dt_save)) + 1
    t_save = np.linspace(0.0, T, n_save)
    x0 = loop.initial_state(plant_initial_state(cfg, loop))
    bounds = {}
    if loop.kind == "cartpole":
        bounds = {1: cfg.simulation.theta_bound, 0: cfg.simulation.position_bound}
    else:
        bounds = {0: cfg.simulation.position_bound}
    sim = simulate(loop.rhs, x0, T, loop.friction_spec(), vel_index=loop.vel_index, pos_index=loop.pos_index,
                   t_save=t_save, options=solver_options(cfg), bounds=bounds, names=loop.names)
    U = np.array([loop.control(t, x) for t, x in zip(sim.t, sim.x)]) if sim.t.size else np.zeros((0, 3))
    return sim, U



__all__ = ["ControllerInfo", "build_controller", "build_loop", "design_params", "make_design_model",
           "plant_initial_state", "solver_options", "simulate_loop", "DesignError"]
