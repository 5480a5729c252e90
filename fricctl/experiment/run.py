"""From a validated Config to a finished run: design → closed loop → simulate → metrics.

``run_experiment(cfg)`` is the single entry point used by ``fricctl run`` and by sweeps. It never
raises for a numerical outcome: divergence, solver failure or a timeout is recorded in
``RunResult.sim.status`` and ``metrics['stabilized'] = False``.
"""

from __future__ import annotations

from fricctl.errors import DesignError  # noqa: F401  (re-exported)
import time
from dataclasses import dataclass, field, replace

import numpy as np

import fricctl.physics.friction as fr
from fricctl.sim.loop import ClosedLoop, OpenLoop, StateFeedback
from fricctl.experiment.config import BlockPlant, CartPolePlant, Config, resolved_yaml
from fricctl.design.lqr import lqr
from fricctl.design.models import DesignModel, cartpole_design_model
from fricctl.analysis.metrics import compute_metrics
from fricctl.sim.scipy_engine import SimResult, SolverOptions, simulate


@dataclass
class ControllerInfo:
    kind: str
    arrays: dict = field(default_factory=dict)  # A, B, K, P, Q, R, ...
    attrs: dict = field(default_factory=dict)  # order, design_model, smoothing, design_time, ...
    groups: dict = field(default_factory=dict)  # e.g. {"u_terms/3": {...}}
    policy: object = None
    design_model: DesignModel | None = None


@dataclass
class RunResult:
    config: Config
    sim: SimResult
    u: np.ndarray
    u_controller: np.ndarray
    u_compensator: np.ndarray
    metrics: dict
    controller: ControllerInfo
    state_names: tuple[str, ...]
    extra: dict = field(default_factory=dict)  # group name -> {"datasets": {}, "attrs": {}}
    wall_time: float = 0.0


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


def metrics_for(cfg: Config, sim: SimResult, u: np.ndarray, info: ControllerInfo) -> dict:
    m = cfg.metrics
    Q = info.arrays.get("Q")
    R = info.arrays.get("R")
    if Q is None and cfg.controller.kind in ("lqr", "noc"):
        Q = cfg.controller.Q_matrix(4)
    met = compute_metrics(
        sim.t, sim.x, u, Q=Q, R=R, p_ref=m.p_ref, tail_fraction=m.tail_fraction, ball_theta=m.ball_theta,
        ball_p=m.ball_p, converged_tol=m.converged_tol, reached_end=sim.success, kind=cfg.plant.kind,
    )
    met["status"] = sim.status
    met["stuck_fraction"] = float(np.mean(sim.stuck)) if sim.stuck.size else 0.0
    if cfg.plant.friction.model == "lugre" and sim.x.size:
        # LuGre has no stick phase in the solver (the bristles carry the load): count the time the
        # contact velocity is below 1e-4 m/s as stuck
        vi = 2 if cfg.plant.kind == "cartpole" else 1
        met["stuck_fraction"] = float(np.mean(np.abs(sim.x[:, vi]) < 1e-4))
    if info.policy is not None and hasattr(info.policy, "value") and sim.x.size:
        x0 = sim.x[0, : info.design_model.n].copy()
        x0[0] -= m.p_ref
        if info.design_model.n == 5 and cfg.controller.design.z_source == "observer":
            x0[4] = 0.0
        met["predicted_cost"] = float(np.asarray(info.policy.value(x0)).reshape(-1)[0])
    elif "P" in info.arrays and sim.x.size:
        n = info.arrays["P"].shape[0]
        x0 = sim.x[0, :n].copy()
        x0[0] -= m.p_ref
        met["predicted_cost"] = float(x0 @ info.arrays["P"] @ x0)
    return met


def run_experiment(cfg: Config) -> RunResult:
    """Run one experiment end to end (raises DesignError only if no controller can be built)."""
    t0 = time.perf_counter()
    ctrl, info = build_controller(cfg)
    extra: dict = {}
    if cfg.compensator.kind == "aad":
        from fricctl.control.aad import run_with_aad

        loop, sim, U, extra = run_with_aad(cfg, ctrl, info)
    else:
        loop = build_loop(cfg, ctrl)
        sim, U = simulate_loop(cfg, loop)
    met = metrics_for(cfg, sim, U[:, 0] if U.size else np.zeros(0), info)
    for grp in extra.values():
        for k, v in grp.get("metrics", {}).items():
            met[k] = v
    return RunResult(
        config=cfg, sim=sim, u=U[:, 0] if U.size else np.zeros(0), u_controller=U[:, 1] if U.size else np.zeros(0),
        u_compensator=U[:, 2] if U.size else np.zeros(0), metrics=met, controller=info, state_names=loop.names,
        extra=extra, wall_time=time.perf_counter() - t0,
    )


__all__ = ["run_experiment", "build_controller", "build_loop", "simulate_loop", "RunResult", "DesignError",
           "resolved_yaml", "BlockPlant", "fr"]
