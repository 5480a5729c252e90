"""Metrics of a finished run, from the config's metric settings (docs/physics.md § Metrics)."""

from __future__ import annotations

import numpy as np

from fricctl.analysis.metrics import compute_metrics, compute_metrics_rows, stick_metrics
from fricctl.experiment.build import ControllerInfo
from fricctl.experiment.config import Config
from fricctl.experiment.controllers import registry as controllers
from fricctl.sim.scipy_engine import SimResult


def _weights(cfg: Config, info: ControllerInfo):
    """(Q, R) of the cost metric: the design's, else the controller's Q for LQR/NOC."""
    Q = info.arrays.get("Q")
    R = info.arrays.get("R")
    if Q is None and controllers.get(cfg.controller.kind).feedback:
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


#: Rows measured by one call of :func:`fricctl.analysis.metrics.compute_metrics_rows` (the limit-cycle
#: spectra of rows with tails of one length are one FFT call)
BLOCK = 512


def metrics_for_rows(cfgs: list, sims: list, us: list, infos: list) -> list[dict]:
    """:func:`metrics_for` of many runs (a batch), the trajectory metrics computed over the batch.

    Runs that share the arguments of :func:`fricctl.analysis.metrics.compute_metrics_rows` (metric
    settings, cost weights, plant kind) are measured by it together, each on its own time grid (runs on
    equal grids pass one array, whose tail is then found once), their trajectories as they are (no
    copies); sampled-data runs one by one. Either way each row's numbers are those of
    :func:`metrics_for` of it, bit for bit."""
    out: list = [None] * len(cfgs)
    groups: dict = {}
    grids: dict = {}  # (size, first, last time) → the first grid seen with them
    controllers: dict = {}  # id of a controller section → its JSON (read only when the design has no Q)
    for b, (cfg, sim, info) in enumerate(zip(cfgs, sims, infos)):
        if sim.sampled:
            out[b] = metrics_for(cfg, sim, us[b], info)
            continue
        t = sim.t
        if t.size:
            g = grids.setdefault((t.size, float(t[0]), float(t[-1])), t)
            t = g if g is t or np.array_equal(g, t) else t
        m = cfg.metrics
        Q, R = info.arrays.get("Q"), info.arrays.get("R")  # the cost's weights (_weights): these arrays
        qkey = id(Q)
        if Q is None:  # or the controller section's Q
            c = cfg.controller
            qkey = controllers.get(id(c)) or controllers.setdefault(id(c), c.model_dump_json())
        key = (qkey, id(R), cfg.plant.kind, _slow(cfg), m.p_ref, m.tail_fraction, m.ball_theta, m.ball_p,
               m.converged_tol)
        groups.setdefault(key, []).append((b, t))
    for part in (g[s:s + BLOCK] for g in groups.values() for s in range(0, len(g), BLOCK)):
        b0 = part[0][0]
        cfg, info = cfgs[b0], infos[b0]
        m = cfg.metrics
        Q, R = _weights(cfg, info)
        mets = compute_metrics_rows(
            [t for _, t in part], [sims[b].x for b, _ in part], [us[b] for b, _ in part], Q=Q, R=R,
            p_ref=m.p_ref, tail_fraction=m.tail_fraction, ball_theta=m.ball_theta, ball_p=m.ball_p,
            converged_tol=m.converged_tol, reached_end=[sims[b].success for b, _ in part], kind=cfg.plant.kind,
            slow=_slow(cfg))
        for (b, _), met in zip(part, mets):
            out[b] = _run_metrics(cfgs[b], sims[b], us[b], infos[b], met)
    return out


def _slow(cfg: Config):
    """(column, speed) of the stuck samples of a plant whose friction has a state: contact velocity below
    1e-4 m/s (else None).

    A model with a presliding state (LuGre) has no stick phase in the solver (the bristles carry the load):
    the time the contact velocity is below 1e-4 m/s counts as stuck."""
    if not cfg.plant.friction.law.n_states:
        return None
    return (2 if cfg.plant.kind == "cartpole" else 1, 1e-4)


def _fraction(mask: np.ndarray) -> float:
    """``float(np.mean(mask))`` of a boolean array: its count / size (numpy's float sum of 0s and 1s is
    that integer exactly, and both divisions are correctly rounded)."""
    return int(np.count_nonzero(mask)) / mask.size


def _run_metrics(cfg: Config, sim: SimResult, u: np.ndarray, info: ControllerInfo, met: dict) -> dict:
    """``met`` (the trajectory metrics) with the run's status, stuck fraction, rig metrics and the
    design's predicted cost."""
    m = cfg.metrics
    n_slow = met.pop("n_slow", None)  # counted in the metrics' pass (metrics_for_rows)
    met["status"] = str(sim.status)  # the stored value (result files hold plain strings)
    if sim.sampled:
        met.update(sampled_metrics(sim, u))
    slow = _slow(cfg)
    if slow is not None and sim.x.size:
        if n_slow is None:
            n_slow = int(np.count_nonzero(np.abs(sim.x[:, slow[0]]) < slow[1]))
        met["stuck_fraction"] = n_slow / sim.x.shape[0]  # = float(np.mean(mask)): count / size
    elif sim.stuck.size:
        met["stuck_fraction"] = _fraction(sim.stuck) if sim.stuck.dtype == bool else float(np.mean(sim.stuck))
    else:
        met["stuck_fraction"] = 0.0
    if sim.x.size:  # one definition of stuck for every model: |v| < 1e-4 m/s (docs/physics.md § Metrics)
        sm = stick_metrics(sim.t, sim.x[:, 2 if cfg.plant.kind == "cartpole" else 1])
        del sm["breakaway_times"]
        met.update(sm)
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
