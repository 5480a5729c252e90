"""Configs → batched runs: which configs can share a batch, one design per batch, metrics per row.

The batched engine (:mod:`fricctl.sim.batch`) takes problems; this module is the config-level side
used by sweeps: :func:`batch_key` groups configs before anything is designed, :func:`design_for`
memoises the controller design (a NOC design takes seconds and a whole batch shares it), and
:func:`run_batch_metrics` turns configs into problems, runs them and computes each row's metrics.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass

import numpy as np

from fricctl.errors import NotBatchable
from fricctl.experiment.compensate import build_blocks
from fricctl.experiment.build import ControllerInfo, build_problem, controller_block, design_controller
from fricctl.experiment.config import CartPolePlant, Config
from fricctl.experiment.measure import metrics_for_rows
from fricctl.sim.batch import BatchResult, run_batch
from fricctl.sim.result import SimResult
from fricctl.sim.sampled.driver import run_sampled


def _design_key(cfg: Config) -> str:
    """Hash of everything the controller design depends on (plant without initial state)."""
    d = cfg.model_dump(mode="json")
    pl = dict(d["plant"])
    pl.pop("initial", None)
    rig = [d["rig"]["sampling"], d["rig"]["motor"]] if cfg.rig.sampled else []  # ZOH / voltage designs
    lqi = [c.model_dump(mode="json") for c in cfg.compensators if c.kind == "integral"]  # the integral block makes the design LQI
    text = json.dumps([d["controller"], pl, *rig, *lqi], sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def batch_key(cfg: Config) -> tuple:
    """Rows with equal keys can be integrated in one batch; raises NotBatchable otherwise.

    The key holds the structure (friction model and plant smoothing, controller kind and design
    state size, z source, time grid). Numeric parameters (masses, friction levels, gains,
    initial states, bounds) may differ from row to row. A NOC policy is shared by the batch, so
    NOC rows also key on their design. Compensators batch in a sampled loop only (their blocks run at
    the sample instants, one per row, :mod:`fricctl.sim.sampled.compensation`), keyed on their kinds;
    the AAD (two runs) never.
    """
    if not isinstance(cfg.plant, CartPolePlant):
        raise NotBatchable("block plant")
    if cfg.simulation.roundoff_check == "on":  # the check re-runs the point: the single-run path does that
        raise NotBatchable("simulation.roundoff_check: on")
    kinds = tuple(c.kind for c in cfg.compensators)
    if kinds and (not cfg.rig.sampled or "aad" in kinds):  # sampled: the blocks run at the samples, per row
        raise NotBatchable("compensator " + " + ".join(kinds))
    c = cfg.controller
    if c.kind not in ("lqr", "noc", "none"):
        raise NotBatchable(f"controller {c.kind}")
    f = cfg.plant.friction
    sp = f.smooth_plant.model_dump(mode="json") if f.smooth_plant else None
    n_design, z_source = 0, None
    if c.kind in ("lqr", "noc"):
        aug_lugre = c.design.model == "augmented" and f.model == "lugre"
        n_design = 5 if aug_lugre else 4
        z_source = c.design.z_source if aug_lugre else None
    s = cfg.simulation
    key = (f.model, json.dumps(sp, sort_keys=True), c.kind, n_design, z_source, s.t_final, s.dt_save)
    if c.kind == "noc":
        key = key + (_design_key(cfg),)
    if cfg.rig.sampled:  # the sampled loop's structure: rate, estimator, motor, command, delay
        r = cfg.rig
        key = key + (r.sampling.rate_hz, r.sensors.velocity, r.motor.enabled, r.motor.command, r.sampling.delay_samples)
        if kinds:
            key = key + kinds
    return key


_DESIGN_CACHE: dict = {}


def design_for(cfg: Config) -> ControllerInfo:
    """``design_controller`` memoised on the design-relevant part of the config."""
    k = _design_key(cfg)
    if k not in _DESIGN_CACHE:
        if len(_DESIGN_CACHE) > 256:
            _DESIGN_CACHE.clear()
        _DESIGN_CACHE[k] = design_controller(cfg)
    return _DESIGN_CACHE[k]


@dataclass
class BatchRun:
    """One row's outcome: the same fields the sweep stores for a single run."""

    sim: SimResult
    u: np.ndarray
    metrics: dict


def run_batch_metrics(cfgs: list[Config], engine: str = "auto", **kw) -> tuple[list[BatchRun], BatchResult]:
    """Integrate configs sharing :func:`batch_key` as one batch and compute each row's metrics.

    The compiled engine chooses its steps from ``rtol``/``atol`` (``**kw``, passed to
    :func:`fricctl.sim.batch.run_batch` with ``engine``).
    """
    infos = [design_for(c) if c.controller.kind in ("lqr", "noc") else ControllerInfo(c.controller.kind) for c in cfgs]
    problems = []
    for c, i in zip(cfgs, infos):
        ctrl = controller_block(c, i)
        problems.append(build_problem(c, ctrl, build_blocks(c, ctrl, i) if c.compensators else ()))
    if problems[0].sampled is not None:  # one compiled call per sample interval for all rows
        sims, res = _run_sampled(problems, **kw)
    else:
        res = run_batch(problems, engine=engine, **kw)
        sims = [res.sim_result(b) for b in range(len(problems))]
    us = [np.nan_to_num(sim.u) for sim in sims]
    mets = metrics_for_rows(cfgs, sims, us, infos)  # over the batch, equal to metrics_for row by row
    return [BatchRun(sim, sim.u, met) for sim, met in zip(sims, mets)], res


@dataclass
class SampledBatch:
    """What a sweep reads of a batch of sampled-data rows (as of a :class:`BatchResult`)."""

    wall_time: float
    engine: str = "numba-sampled"


def _run_sampled(problems, rtol: float = 1e-7, atol: float = 1e-9):
    t0 = time.perf_counter()
    sims = run_sampled(problems, engine="batch", rtol=rtol, atol=atol)
    return sims, SampledBatch(time.perf_counter() - t0)


__all__ = ["batch_key", "design_for", "run_batch_metrics", "BatchRun", "NotBatchable"]
