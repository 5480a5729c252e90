"""The two-run AAD protocol (docs/physics.md § AAD compensator): identify, then compensate.

1. **Identification run**: the configured closed loop without compensation (the momentum observer
   runs, θ is empty) over ``compensator.id_t_final``; the disturbance seen by the configured
   source (observer residual r or the oracle's d) over ``id_window`` gives the frequencies ω_j
   (:func:`fricctl.control.aad.identify`).
2. **Compensated run**: the same loop with the :class:`fricctl.control.aad.AADBlock` on ω_j.

The result is the compensated run plus ``extra["aad"]``: datasets, attrs, ``before_*``/``after_*``
metrics and the printed before/after table.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from fricctl.control.aad import (MIN_PEAK_AMPLITUDE, OBSERVER_LABEL, ORACLE_LABEL, AADBlock,
                                 design_friction, identify)
from fricctl.analysis import registry
from fricctl.errors import DesignError
from fricctl.experiment.build import build_problem, design_params
from fricctl.sim.sampled.compensation import true_friction
from fricctl.sim.sampled.driver import simulate_sampled
from fricctl.sim.scipy_engine import simulate
from fricctl.experiment.measure import metrics_for


def aad_config(cfg):
    """The run's AAD compensator config (one mapping, or the ``aad`` entry of a stack)."""
    for c in cfg.compensators:
        if c.kind == "aad":
            return c
    raise DesignError("compensator: the run has no aad compensator")


def make_block(cfg, info, omegas, gamma, source=None, bias="none", comp=None, robust: bool = True) -> AADBlock:
    """AADBlock for ``cfg`` (design parameters, F_design, P(0) from the initial state).

    ``robust``: take σ, the dead zone and the sign regressor from the config (False: the monitor of
    the identification run, which adapts nothing).
    """
    comp = comp if comp is not None else aad_config(cfg)
    from fricctl.experiment.controllers.design import design_friction as believed

    fp = believed(cfg)  # the plant's friction unless controller.design.friction
    f_design = design_friction(info, fp, cfg.controller.design.smoothing.to_smoothing())
    params = design_params(cfg)
    ic = cfg.plant.initial
    P0 = (params.M + params.m) * ic.v + params.m * params.l * ic.omega * np.cos(ic.theta)
    return AADBlock(omegas=np.asarray(omegas, dtype=float), gamma=np.asarray(gamma, dtype=float),
                    source=source or comp.source, bandwidth=comp.observer_bandwidth, params=params,
                    f_design=f_design, P0=float(P0), bias=bias,
                    sigma=comp.sigma if robust else 0.0, dead_zone=comp.dead_zone if robust else 0.0,
                    sign_regressor=comp.sign_regressor and robust, v_eps=comp.v_eps)


def _simulate(problem):
    return simulate(problem) if problem.sampled is None else simulate_sampled(problem)  # both runs sampled


def _signals(problem, sim, block: AADBlock, disturbance):
    """Observer r(t), true d(t) = F (+ d_ext) − F_design(v), d̂(t), θ(t) of a finished run."""
    sl = problem.layout[block.name]
    npl = len(problem.plant.state_names)
    xs = sim.x[:, sl]
    xp = sim.x[:, :npl]
    P = (block.params.M + block.params.m) * xp[:, 2] + block.params.m * block.params.l * xp[:, 3] * np.cos(xp[:, 1])
    r = block.bandwidth * (xs[:, -1] - P)
    fd = np.array([block.f_design(v) for v in xp[:, 2]])
    dext = np.array([disturbance(tt) for tt in sim.t]) if disturbance is not None else 0.0
    F = sim.friction
    if problem.sampled is not None:  # the sampled result stores no friction force: the plant's law at x(t)
        fp = problem.plant.friction
        F = true_friction(fp, xp[:, 2], problem.plant.friction_state(xp))
    d_true = F + dext - fd
    theta = xs[:, : block.n_theta]
    bias = xs[:, block.n_theta] if block.n_bias else np.zeros(sim.t.size)
    sign_term = (xs[:, block.n_theta + block.n_bias] * block.sign_of(xp[:, 2])) if block.n_sign else 0.0
    if block.n_theta:
        wt = np.outer(sim.t, block.omegas)
        psi = np.stack([np.sin(wt), np.cos(wt)], axis=-1).reshape(sim.t.size, -1)
        d_hat = np.sum(theta * psi, axis=1)
    else:
        d_hat = np.zeros(sim.t.size)
    if block.bias == "cancel":
        d_hat = d_hat + bias
    d_hat = d_hat + sign_term
    return r, d_true, d_hat, theta, bias


def tail_oscillation(cfg, sim) -> dict:
    """Separate oscillation from creep in the tail (the shared ``lc_amplitude`` counts both).

    ``p_drift`` = change of the least-squares line through p over the tail (m);
    ``lc_amplitude_detrended`` = half peak-to-peak of p minus that line (m).
    """
    t = sim.t
    if t.size < 4:
        return {}
    tail = t >= t[-1] - cfg.metrics.tail_fraction * (t[-1] - t[0])
    tt, pt = t[tail], sim.x[tail, 0]
    if tt.size < 4 or not np.all(np.isfinite(pt)):
        return {}
    c = np.polyfit(tt - tt[0], pt, 1)
    res = pt - np.polyval(c, tt - tt[0])
    return {"p_drift": float(c[0] * (tt[-1] - tt[0])), "lc_amplitude_detrended": float(0.5 * np.ptp(res))}


#: rows of the before/after table: (metric key, sub-row of the row above). Names and units are the
#: registry's (fricctl.analysis.registry); a sub-row is indented and names only what it adds.
TABLE_ROWS = [("lc_amplitude", False), ("lc_amplitude_detrended", True), ("p_drift", True),
              ("lc_amplitude_theta", False), ("lc_frequency_hz", False), ("steady_state_error", False),
              ("ise_position", False), ("ise_angle", False), ("control_energy", False), ("stabilized", False)]
#: what a sub-row adds to the row above it
_SUB_LABELS = {"lc_amplitude_detrended": "same, p detrended", "p_drift": "p drift over tail"}


def _row_label(key: str, sub: bool) -> str:
    if not sub:
        return registry.label(key)
    unit = registry.metric(key).unit
    return f"  {_SUB_LABELS[key]}" + (f" [{unit}]" if unit else "")


def before_after_table(before: dict, after: dict, header: str) -> str:
    """Plain-text table of the metrics before (identification run) and after compensation."""
    rows = [(key, _row_label(key, sub)) for key, sub in TABLE_ROWS]
    w = max(len(lbl) for _, lbl in rows)
    lines = [header, f"  {'':<{w}}  {'before (no AAD)':>16}  {'after (AAD)':>14}  {'after/before':>12}"]
    for key, lbl in rows:
        b, a = before.get(key), after.get(key)
        ratio = ""
        if isinstance(b, float) and isinstance(a, float) and key not in ("stabilized",) and abs(b) > 0:
            ratio = f"{a / b:.3g}"
        lines.append(f"  {lbl:<{w}}  {_fmt(b):>16}  {_fmt(a):>14}  {ratio:>12}")
    return "\n".join(lines)


def _fmt(v) -> str:
    # booleans as True/False, numbers to 4 significant digits
    return registry.fmt(v, "{:.4g}")


def oscillation_warning(comp, before: dict, id_status: str) -> str:
    """"" if the identification run oscillates in p by ≥ ``comp.min_oscillation`` (detrended tail), else why not."""
    amp = before.get("lc_amplitude_detrended")
    if amp is not None and np.isfinite(amp) and amp >= comp.min_oscillation:
        return ""
    amp_txt = "not measured" if amp is None else f"{amp:.3g} m"
    return (f"AAD: the identification run has no oscillation worth cancelling (tail oscillation of p {amp_txt} < "
            f"min_oscillation {comp.min_oscillation:g} m; {id_status}); compensating anyway may make the response "
            "worse (compensator.require_oscillation: true refuses instead)")


@dataclass
class AADProtocol:
    """The two-run protocol of one config between its steps (:func:`start`, :func:`adapt`, :func:`finish`):
    what the identification run gave and what the compensated run is built from."""

    cfg: object
    ctrl: object
    info: object
    comp: object
    stack: list | None
    disturbance: Callable[[float], float] | None
    mon: AADBlock
    T: float
    T_id: float
    win: tuple
    t_wall: float
    state: dict = field(default_factory=dict)


def controls(sim) -> np.ndarray:
    """(n_t, 3) u, u_controller, u_compensator of a run (NaN parts where the engine does not split u)."""
    if sim.u_controller.size == sim.u.size and sim.u_compensator.size == sim.u.size:
        return np.column_stack([sim.u, sim.u_controller, sim.u_compensator]).reshape(-1, 3)
    nan = np.full(sim.u.size, np.nan)
    return np.column_stack([sim.u, nan, nan]).reshape(-1, 3)


def start(cfg, ctrl, info, disturbance=None, *, comp=None, stack=None) -> tuple[AADProtocol, object]:
    """Step 1: the protocol and the identification run's problem (the loop without compensation: the
    momentum observer runs, θ is empty; the other blocks of the stack run too)."""
    comp = comp if comp is not None else aad_config(cfg)
    t_wall = time.perf_counter()
    mon = make_block(cfg, info, [], [], comp=comp, robust=False)
    T = cfg.simulation.t_final
    T_id = comp.id_t_final or T
    win = tuple(comp.id_window) if comp.id_window else (0.5 * T_id, T_id)
    if not (win[0] < win[1] <= T_id + 1e-9):
        raise DesignError(f"compensator.id_window: [{win[0]:g}, {win[1]:g}] must satisfy t0 < t1 ≤ the identification "
                          f"run length {T_id:g} s")
    run = AADProtocol(cfg, ctrl, info, comp, stack, disturbance, mon, T, T_id, win, t_wall)
    return run, _problem(run, mon, T_id)


def _problem(run: AADProtocol, block, t_final):
    stack = run.stack
    blocks = (block,) if not stack else tuple(block if b is None else b for b in stack)
    return build_problem(run.cfg, run.ctrl, blocks, t_final=t_final, disturbance=run.disturbance)


def adapt(run: AADProtocol, id_problem, id_sim, id_U):
    """Step 2: identify the frequencies from the identification run (its problem, SimResult and controls)
    and return the compensated run's problem (DesignError under ``require_oscillation`` without one)."""
    cfg, comp, info, mon, win = run.cfg, run.comp, run.info, run.mon, run.win
    r_id, d_id, _, _, _ = _signals(id_problem, id_sim, mon, run.disturbance)
    y_id = r_id if comp.source == "observer" else d_id
    ident = None
    id_status = "ok"
    if comp.frequencies_hz:
        f_hz = np.asarray(comp.frequencies_hz, dtype=float)
        id_status = "frequencies given in the config"
    elif not id_sim.success or id_sim.t[-1] < win[1] - 1e-9:
        f_hz = np.zeros(0)
        id_status = f"identification run ended early ({id_sim.status}: {id_sim.message}); no compensation"
    else:
        try:
            ident = identify(id_sim.t, y_id, win, comp.harmonics, comp.power_threshold,
                             lowpass=comp.observer_bandwidth if comp.source == "observer" else None)
            f_hz = ident.frequencies_hz
            peak = float(ident.spectrum_magnitude[1:].max()) if ident.spectrum_magnitude.size > 1 else 0.0
            if f_hz.size == 0:
                id_status = "no spectral peak found; no compensation"
            elif peak < MIN_PEAK_AMPLITUDE:
                f_hz = np.zeros(0)
                id_status = (f"no oscillation in the disturbance (largest spectral peak {peak:.2g} N < "
                             f"{MIN_PEAK_AMPLITUDE:g} N); no compensation")
        except ValueError as exc:
            f_hz = np.zeros(0)
            id_status = f"identification failed ({exc}); no compensation"
    omegas = 2 * np.pi * f_hz
    g = np.asarray(comp.gamma, dtype=float).reshape(-1)
    bias = comp.bias
    if omegas.size == 0 and bias == "none" and not comp.sign_regressor:
        g = np.zeros(0)
    before = metrics_for(cfg, id_sim, id_U[:, 0] if id_U.size else np.zeros(0), info)
    before.update(tail_oscillation(cfg, id_sim))
    warning = oscillation_warning(comp, before, id_status)
    if warning and comp.require_oscillation:
        raise DesignError(f"compensator.require_oscillation: {warning.split('; compensating')[0]}")
    block = make_block(cfg, info, omegas, g, bias=bias, comp=comp)
    run.state = dict(id_sim=id_sim, id_U=id_U, y_id=y_id, d_id=d_id, ident=ident, id_status=id_status, f_hz=f_hz,
                     omegas=omegas, before=before, warning=warning, block=block)
    return _problem(run, block, run.T)


def run_with_aad(cfg, ctrl, info, disturbance: Callable[[float], float] | None = None, *, comp=None, stack=None):
    """Identification run, then the compensated run (called by ``experiments.run_experiment``), on the
    scipy engine (the batched engine runs the same steps over many configs: :mod:`fricctl.experiment.batching`).

    Parameters
    ----------
    cfg : Config
        With ``compensator.kind == "aad"``.
    ctrl, info :
        Controller block and ControllerInfo from ``experiments.build_controller``.
    disturbance : callable, optional
        External force d_ext(t) added to the friction force (tests; not reachable from a config).
    comp : AADCompensator, optional
        The AAD's config (default: the run's ``aad`` compensator).
    stack : list, optional
        The other compensator blocks of the run in order, None where the AAD goes
        (:func:`fricctl.experiment.compensate.build_blocks`); they run in both runs.

    Returns
    -------
    problem, sim, U, extra
        The compensated problem, its SimResult and control samples, and ``{"aad": {...}}`` with
        datasets, attrs, metrics (``before_*``/``after_*``) and the printed before/after table.
    """
    run, id_problem = start(cfg, ctrl, info, disturbance, comp=comp, stack=stack)
    id_sim = _simulate(id_problem)
    problem = adapt(run, id_problem, id_sim, controls(id_sim))
    sim = _simulate(problem)
    U = controls(sim)
    return problem, sim, U, finish(run, problem, sim, U)


def finish(run: AADProtocol, problem, sim, U) -> dict:
    """Step 3: the ``{"aad": {...}}`` group of the compensated run (datasets, attrs, metrics, table)."""
    cfg, comp, info = run.cfg, run.comp, run.info
    st = run.state
    id_sim, id_U, y_id, d_id, ident = st["id_sim"], st["id_U"], st["y_id"], st["d_id"], st["ident"]
    id_status, f_hz, omegas, before, warning, block = (st["id_status"], st["f_hz"], st["omegas"], st["before"],
                                                       st["warning"], st["block"])
    bias = comp.bias
    t_wall, win, T_id = run.t_wall, run.win, run.T_id
    g = block.gamma
    r, d_true, d_hat, theta, b_t = _signals(problem, sim, block, run.disturbance)
    A, phi = block.amplitudes_phases(theta)

    after = metrics_for(cfg, sim, U[:, 0] if U.size else np.zeros(0), info)
    after.update(tail_oscillation(cfg, sim))
    keys = [k for k, _ in TABLE_ROWS] + ["status", "cost"]
    metrics = {}
    for k in keys:
        if k in before:
            metrics[f"before_{k}"] = before[k]
        if k in after:
            metrics[f"after_{k}"] = after[k]
    if before.get("lc_amplitude", 0) > 0 and "lc_amplitude" in after:
        metrics["lc_amplitude_reduction"] = float(before["lc_amplitude"] / max(after["lc_amplitude"], 1e-300))
    src_label = OBSERVER_LABEL if comp.source == "observer" else ORACLE_LABEL
    # late-time agreement of the estimate with the disturbance it should cancel
    tail = sim.t >= sim.t[-1] - cfg.metrics.tail_fraction * (sim.t[-1] - sim.t[0]) if sim.t.size else np.zeros(0, bool)
    if tail.any():
        metrics["aad_tail_rms_d_true"] = float(np.sqrt(np.mean(d_true[tail] ** 2)))
        metrics["aad_tail_rms_estimation_error"] = float(np.sqrt(np.mean((d_true[tail] - d_hat[tail]) ** 2)))

    uniform = g.size > 0 and np.all(g == g[0])
    gamma_attr = float(g[0]) if uniform else (g.tolist() if g.size else comp.gamma)
    attrs = {
        "source": src_label,
        "gamma": gamma_attr,
        "bandwidth": comp.observer_bandwidth,
        "harmonics": int(omegas.size),
        "bias": bias,
        "harmonics_requested": comp.harmonics,
        "power_threshold": comp.power_threshold,
        "identification": id_status,
        "identification_status": str(id_sim.status),
        "identified_frequencies_hz": f_hz.tolist(),
        "id_window": list(win),
        "id_t_final": T_id,
        "regressor": "filtered through the observer low-pass (steady state)" if comp.source == "observer" else "psi",
        "wall_time": time.perf_counter() - t_wall,
    }
    if warning:
        attrs["warning"] = warning
    for k in ("sigma", "dead_zone", "sign_regressor"):
        if getattr(comp, k):
            attrs[k] = getattr(comp, k)
    datasets = {
        "time": sim.t,
        "d_hat": d_hat,
        "d_observer": r,
        "d_true": d_true,
        "theta": theta,
        "bias": b_t,
        "amplitude": A,
        "phase": phi,
        "frequencies_hz": f_hz,
        "omegas": omegas,
        "id_time": id_sim.t,
        "id_p": id_sim.x[:, 0],
        "id_theta": id_sim.x[:, 1],
        "id_v": id_sim.x[:, 2],
        "id_omega": id_sim.x[:, 3],
        "id_u": id_U[:, 0] if id_U.size else np.zeros(0),
        "id_disturbance": y_id,
        "id_d_true": d_id,
    }
    if ident is not None:
        datasets.update({
            "spectrum_freqs": ident.spectrum_freqs,
            "spectrum_magnitude": ident.spectrum_magnitude,
            "frequencies_coarse_hz": ident.coarse_hz,
            "id_amplitudes": ident.amplitudes,
            "id_phases": ident.phases,
        })
        attrs["bin_hz"] = ident.bin_hz
        attrs["nls_refinement"] = "ok" if ident.nls_ok else "failed (parabolic estimates kept)"
    fl = ", ".join(f"{f:.4g}" for f in f_hz) or "none"
    g_txt = f"{g[0]:g}" if uniform else ("diag(" + ", ".join(f"{x:g}" for x in g) + ")" if g.size else "-")
    if bias != "none":
        g_txt += f", bias {bias}"
    header = (f"AAD before/after (source: {src_label}; Γ = {g_txt}, λ = {comp.observer_bandwidth:g} rad/s; "
              f"frequencies [Hz]: {fl}; {id_status})")
    table = before_after_table(before, after, header)
    attrs["table"] = table
    extra = {"aad": {"datasets": datasets, "attrs": attrs, "metrics": metrics, "table": table}}
    if warning:
        extra["aad"]["warning"] = warning
    return extra



__all__ = ["run_with_aad", "AADProtocol", "start", "adapt", "finish", "controls", "make_block", "aad_config", "oscillation_warning", "before_after_table", "tail_oscillation"]
