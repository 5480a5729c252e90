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
from dataclasses import dataclass, field, replace

import numpy as np

import fricctl.experiment.aad as aad_protocol  # noqa: PLR0402
from fricctl.errors import DesignError, NotBatchable
from fricctl.experiment.compensate import build_blocks
from fricctl.experiment.build import ControllerInfo, build_problem, controller_block, design_controller
from fricctl.experiment.config import CartPolePlant, Config
from fricctl.experiment.controllers import registry as controllers
from fricctl.experiment.measure import metrics_for, metrics_for_rows
from fricctl.sim.batch import BatchResult, compgen, run_batch
from fricctl.sim.problem import structure_key
from fricctl.sim.result import SimResult
from fricctl.sim.status import Status
from fricctl.sim.sampled.driver import run_sampled


def _design_key(cfg: Config) -> str:
    """Hash of everything the controller design depends on (plant without initial state)."""
    # the sections dumped one by one (the whole config's dump would serialise every other section too)
    pl = cfg.plant.model_dump(mode="json", exclude={"initial"})
    if getattr(getattr(cfg.controller, "design", None), "friction", None):  # the design reads design_friction only
        from dataclasses import asdict

        from fricctl.experiment.controllers.design import design_friction

        pl["friction"] = {k: v for k, v in asdict(design_friction(cfg)).items() if k != "smoothing"}
    rig = [cfg.rig.sampling.model_dump(mode="json"), cfg.rig.motor.model_dump(mode="json")] if cfg.rig.sampled else []  # ZOH / voltage designs
    lqi = [c.model_dump(mode="json") for c in cfg.compensators if c.kind == "integral"]  # the integral block makes the design LQI
    text = json.dumps([cfg.controller.model_dump(mode="json"), pl, *rig, *lqi], sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def batch_key(cfg: Config) -> tuple:
    """Rows with equal keys can be integrated in one batch; raises NotBatchable otherwise.

    The key holds the structure (friction model and plant smoothing, controller kind and design
    state size, z source, time grid). Numeric parameters (masses, friction levels, gains,
    initial states, bounds) may differ from row to row. A NOC policy is shared by the batch, so
    NOC rows also key on their design. Compensators key on their kinds: in a continuous loop the
    compiled engine integrates them (:mod:`fricctl.sim.batch.compgen`; :func:`run_batch_metrics` splits a
    chunk by the blocks' finer structure), the AAD as two batched passes (identification, then the
    adaptive run); in a sampled loop their blocks run at the sample instants
    (:mod:`fricctl.sim.sampled.compensation`), the AAD's two passes each one batched sampled run.
    """
    if not isinstance(cfg.plant, CartPolePlant):
        raise NotBatchable("block plant")
    if cfg.simulation.roundoff_check == "on":  # the check re-runs the point: the single-run path does that
        raise NotBatchable("simulation.roundoff_check: on")
    if not cfg.plant.friction.law.batchable:  # the model's declaration: the generated code does not know it yet
        raise NotBatchable(f"friction model {cfg.plant.friction.model}")
    kinds = tuple(c.kind for c in cfg.compensators)
    c = cfg.controller
    ctrl = controllers.get(c.kind)
    if not ctrl.batchable:  # the declaration: the compiled law has no code for it
        raise NotBatchable(f"controller {c.kind}")
    f = cfg.plant.friction
    sp = f.smooth_plant.model_dump(mode="json") if f.smooth_plant else None
    n_design, z_source = ctrl.batch_structure(cfg)
    s = cfg.simulation
    key = (f.model, json.dumps(sp, sort_keys=True), c.kind, n_design, z_source, s.t_final, s.dt_save)
    if ctrl.keys_on_design:  # one design (the NOC policy) for the whole batch
        key = key + (_design_key(cfg),)
    if cfg.rig.sampled:  # the sampled loop's structure: rate, estimator, motor, command, delay
        r = cfg.rig
        key = key + (r.sampling.rate_hz, r.sensors.velocity, r.motor.enabled, r.motor.command, r.sampling.delay_samples)
    if kinds:
        key = key + kinds
    return key


_DESIGN_CACHE: dict = {}


def kernel_kinds(cfg: Config) -> set[tuple[bool, bool]]:
    """The kinds ``(hard friction, with compensators)`` of the compiled integrator that a batched point
    runs (:data:`fricctl.sim.batch.compiled.build.KINDS`): what a sweep's estimate must add a compile for
    when it is not cached. Hard: the plant's friction is set-valued; compensators: integrated in a
    continuous loop (a sampled loop runs its blocks at the samples in Python, :mod:`fricctl.sim.sampled.compensation`,
    and its plant on the kernel without compensators; the AAD's identification pass carries its block too, with
    the law at rest)."""
    hard = cfg.plant.friction.to_params().is_set_valued
    return {(hard, bool(cfg.compensators) and not cfg.rig.sampled)}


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
    extra: dict = field(default_factory=dict)  # e.g. the AAD's "aad" group, as RunResult.extra


def run_batch_metrics(cfgs: list[Config], engine: str = "auto", **kw) -> tuple[list[BatchRun], BatchResult]:
    """Integrate configs sharing :func:`batch_key` as one batch and compute each row's metrics.

    The compiled engine chooses its steps from ``rtol``/``atol`` (``**kw``, passed to
    :func:`fricctl.sim.batch.run_batch` with ``engine``). Rows whose compensators differ in structure
    (e.g. a feedforward with and without the break-away assist) run as separate batches; with the AAD
    the identification runs are one batched pass and the adaptive runs another (:mod:`fricctl.experiment.aad`).
    """
    infos = [design_for(c) if controllers.get(c.controller.kind).feedback else ControllerInfo(c.controller.kind)
             for c in cfgs]
    ctrls = [controller_block(c, i) for c, i in zip(cfgs, infos)]
    stacks = [build_blocks(c, ctrl, i) if c.compensators else [] for c, ctrl, i in zip(cfgs, ctrls, infos)]
    if any(c.kind == "aad" for c in cfgs[0].compensators):
        return _run_aad(cfgs, infos, ctrls, stacks, engine, **kw)
    problems = [build_problem(c, ctrl, st) for c, ctrl, st in zip(cfgs, ctrls, stacks)]
    if problems[0].sampled is not None:  # one compiled call per sample interval for all rows
        sims, res = _run_sampled(problems, **kw)
    else:
        sims, res = _run_grouped(problems, engine, **kw)
    us = [sim.u if np.isfinite(sim.u).all() else np.nan_to_num(sim.u) for sim in sims]  # a copy only when needed
    mets = metrics_for_rows(cfgs, sims, us, infos)  # over the batch, equal to metrics_for row by row
    return [BatchRun(sim, sim.u, met) for sim, met in zip(sims, mets)], res


def _run_grouped(problems, engine: str, **kw):
    """The problems through :func:`fricctl.sim.batch.run_batch`, one batch per compiled structure
    (:func:`fricctl.sim.problem.structure_key` and the compensators' :func:`fricctl.sim.batch.compgen.structure`).
    Returns (SimResults in order, the BatchResult of a single batch or a :class:`SampledBatch` of the total time)."""
    groups: dict = {}
    for i, p in enumerate(problems):
        groups.setdefault((structure_key(p), compgen.structure(p)), []).append(i)
    if len(groups) == 1:
        res = run_batch(problems, engine=engine, **kw)
        return [res.sim_result(b) for b in range(len(problems))], res
    t0 = time.perf_counter()
    sims: list = [None] * len(problems)
    for idx in groups.values():
        res = run_batch([problems[i] for i in idx], engine=engine, **kw)
        for k, i in enumerate(idx):
            sims[i] = res.sim_result(k)
    return sims, SampledBatch(time.perf_counter() - t0, engine="numba")


def _run_pass(problems, engine: str, **kw):
    """One pass of the AAD protocol over a batch: continuous rows by :func:`_run_grouped`, sampled rows by
    :func:`_run_sampled_grouped`. Returns (SimResults in order, engine label)."""
    if problems and problems[0].sampled is not None:
        return _run_sampled_grouped(problems, **kw), "numba-sampled"
    return _run_grouped(problems, engine, **kw)[0], "numba"


def _sampled_structure(p) -> tuple:
    """What the rows of one :func:`fricctl.sim.sampled.driver.run_sampled` call share beyond the batch key:
    the horizon (the AAD's identification run has its own ``id_t_final``) and the blocks' state layout (the
    AAD's number of frequencies and regressors)."""
    return (p.horizon, p.sampled.key(), tuple((type(b).__name__, tuple(b.state_names)) for b in p.compensators))


def _run_sampled_grouped(problems, rtol: float = 1e-7, atol: float = 1e-9, method: str = "auto", **_):
    """Sampled problems through :func:`run_sampled` (engine "batch"), one call per :func:`_sampled_structure`."""
    groups: dict = {}
    for i, p in enumerate(problems):
        groups.setdefault(_sampled_structure(p), []).append(i)
    sims: list = [None] * len(problems)
    for idx in groups.values():
        for i, sim in zip(idx, run_sampled([problems[i] for i in idx], engine="batch", rtol=rtol, atol=atol)):
            sims[i] = sim
    return sims


def _run_aad(cfgs, infos, ctrls, stacks, engine: str, **kw):
    """The AAD protocol over a batch: the identification runs batched, each row's identification, the
    adaptive runs batched (grouped by their number of frequencies and regressors), each row's result.
    Continuous rows run through the compiled engine with the blocks compiled in, sampled rows through
    the batched sampled loop (blocks at the sample instants)."""
    t0 = time.perf_counter()
    started = [aad_protocol.start(c, ctrl, i, comp=aad_protocol.aad_config(c), stack=st)
               for c, ctrl, i, st in zip(cfgs, ctrls, infos, stacks)]
    id_problems = [p for _, p in started]
    id_sims, label = _run_pass(id_problems, engine, **kw)
    problems, refused = [], {}
    for i, ((run, p), s) in enumerate(zip(started, id_sims)):
        try:
            problems.append(aad_protocol.adapt(run, p, s, aad_protocol.controls(s)))
        except DesignError as exc:  # require_oscillation: this point is refused, as on the single-run path
            refused[i] = replace(s, status=Status.DESIGN_ERROR, message=str(exc))
    sims = iter(_run_pass(problems, engine, **kw)[0] if problems else [])
    pbs = iter(problems)
    out = []
    for i, ((run, _), cfg, info) in enumerate(zip(started, cfgs, infos)):
        if i in refused:
            out.append(BatchRun(refused[i], refused[i].u, {"stabilized": False}))
            continue
        pb, sim = next(pbs), next(sims)
        U = aad_protocol.controls(sim)
        extra = aad_protocol.finish(run, pb, sim, U)
        met = metrics_for(cfg, sim, np.nan_to_num(sim.u), info)
        met.update(extra["aad"]["metrics"])
        out.append(BatchRun(sim, sim.u, met, extra))
    return out, SampledBatch(time.perf_counter() - t0, engine=label)


@dataclass
class SampledBatch:
    """What a sweep reads of a batch of sampled-data rows (as of a :class:`BatchResult`)."""

    wall_time: float
    engine: str = "numba-sampled"


def _run_sampled(problems, rtol: float = 1e-7, atol: float = 1e-9, method: str = "auto"):
    t0 = time.perf_counter()
    sims = run_sampled(problems, engine="batch", rtol=rtol, atol=atol)
    return sims, SampledBatch(time.perf_counter() - t0)


__all__ = ["batch_key", "design_for", "run_batch_metrics", "BatchRun", "NotBatchable"]
