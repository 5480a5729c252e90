"""Metrics of a finished run, from the config's metric settings (docs/physics.md § Metrics)."""

from __future__ import annotations

import numpy as np

from fricctl.analysis.metrics import compute_metrics, compute_metrics_batch
from fricctl.experiment.build import ControllerInfo
from fricctl.experiment.config import Config
from fricctl.sim.scipy_engine import SimResult


def _weights(cfg: Config, info: ControllerInfo):
    """(Q, R) of the cost metric: the design's, else the controller's Q for LQR/NOC."""
    Q = info.arrays.get("Q")
    R = info.arrays.get("R")
    if Q is None and cfg.controller.kind in ("lqr", "noc"):
        Q = cfg.controller.Q_matrix(4)
    return Q, R


def metrics_for(cfg: Config, sim: SimResult, u: np.ndarray, info: ControllerInfo) -> dict:
    m = cfg.metrics
    Q, R = _weights(cfg, info)
    met = compute_metrics(
        sim.t, sim.x, u, Q=Q, R=R, p_ref=m.p_ref, tail_fraction=m.tail_fraction, ball_theta=m.ball_theta,
        ball_p=m.ball_p, converged_tol=m.converged_tol, reached_end=sim.success, kind=cfg.plant.kind,
    )
    return _run_metrics(cfg, sim, u, info, met)


#: Rows stacked at a time by :func:`metrics_for_rows`.
BLOCK = 64


def metrics_for_rows(cfgs: list, sims: list, us: list, infos: list) -> list[dict]:
    """:func:`metrics_for` of many runs (a batch), the trajectory metrics computed over the batch.

    Runs that reached t_final on one common grid (every sample finite) and share their metric
    settings and controller design are stacked and measured by
    :func:`fricctl.analysis.metrics.compute_metrics_batch` (equal, number for number, to
    :func:`metrics_for` of each: the reductions run row by row); the others one by one."""
    out: list = [None] * len(cfgs)
    groups: dict = {}
    for b, (cfg, sim, info) in enumerate(zip(cfgs, sims, infos)):
        if (sim.success and sim.t.size >= 2 and not getattr(sim, "sampled", None)
                and np.all(np.isfinite(sim.x[:, :2]))):
            key = (id(info), sim.t.size, float(sim.t[-1]), cfg.plant.kind, cfg.controller.kind,
                   cfg.metrics.model_dump_json(), cfg.controller.model_dump_json() if info.arrays.get("Q") is None else "")
            groups.setdefault(key, []).append(b)
        else:
            out[b] = metrics_for(cfg, sim, us[b], infos[b])
    # stacked BLOCK rows at a time: the copies of their trajectories stay small
    for idx in (g[s:s + BLOCK] for g in groups.values() for s in range(0, len(g), BLOCK)):
        b0 = idx[0]
        cfg, info, t = cfgs[b0], infos[b0], sims[b0].t
        if any(not np.array_equal(sims[b].t, t) for b in idx):  # not one grid after all: one by one
            for b in idx:
                out[b] = metrics_for(cfgs[b], sims[b], us[b], infos[b])
            continue
        m = cfg.metrics
        Q, R = _weights(cfg, info)
        mets = compute_metrics_batch(
            t, np.stack([sims[b].x for b in idx]), np.stack([np.asarray(us[b], float) for b in idx]), Q=Q, R=R,
            p_ref=m.p_ref, tail_fraction=m.tail_fraction, ball_theta=m.ball_theta, ball_p=m.ball_p,
            converged_tol=m.converged_tol, kind=cfg.plant.kind)
        for b, met in zip(idx, mets):
            out[b] = _run_metrics(cfgs[b], sims[b], us[b], infos[b], met)
    return out


def _run_metrics(cfg: Config, sim: SimResult, u: np.ndarray, info: ControllerInfo, met: dict) -> dict:
    """``met`` (the trajectory metrics) with the run's status, stuck fraction, rig metrics and the
    design's predicted cost."""
    m = cfg.metrics
    met["status"] = str(sim.status)  # the stored value (result files hold plain strings)
    if getattr(sim, "sampled", None):
        met.update(sampled_metrics(sim, u))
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
        if "K_i" in info.arrays:  # LQI: P is over [x, ξ], ξ(0) = 0
            x0 = np.append(sim.x[0, : n - 1], 0.0)
        x0[0] -= m.p_ref
        met["predicted_cost"] = float(x0 @ info.arrays["P"] @ x0)
    return met


def sampled_metrics(sim: SimResult, u: np.ndarray) -> dict:
    """Rig metrics of a sampled-data run (docs/rig.md § Results): saturation, peaks, estimation errors."""
    sm = sim.sampled
    out = {"max_abs_position": float(np.max(np.abs(sim.x[:, 0]))) if sim.x.size else float("nan"),
           "peak_force": float(np.max(np.abs(u))) if np.size(u) else float("nan")}
    if sm["t"].size == 0:
        return out
    out["saturated_fraction"] = float(np.mean(sm["cmd"] != sm["cmd_sat"]))
    out["peak_command"] = float(np.max(np.abs(sm["cmd"])))
    if sm["voltage"]:
        out["peak_voltage"] = float(np.max(np.abs(sm["applied"])))
    err = sm["xhat"] - sm["x"][:, :4]
    for i, k in enumerate(("p", "theta", "v", "omega")):
        out[f"est_error_{k}"] = float(np.sqrt(np.mean(err[:, i] ** 2)))
    return out


__all__ = ["metrics_for", "metrics_for_rows", "sampled_metrics"]
