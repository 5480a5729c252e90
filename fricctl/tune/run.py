"""``fricctl tune``: every candidate design on every uncertainty sample of a fit, on the rig, as one sweep.

The way through (docs/tune.md):

1. :func:`fricctl.tune.fitdist.load_fit` reads FIT.yaml; N parameter sets are drawn from it (bootstrap
   draws, else the truncated multivariate normal), seeded.
2. The base run config (``--config``, else the default cart-pole from θ0 = 0.2325 rad, on ``--rig``) gets the
   nominal identified friction; every candidate's controller gets ``controller.design.friction`` = that
   nominal (:func:`fricctl.tune.candidates.pinned`): **the design is fixed per candidate, the plant varies**.
   Each candidate is validated and checked against the batched engine on the nominal point; one that
   cannot run (a config error on this rig, or a loop the batched engine refuses, as the AAD in a sampled
   loop) is listed as skipped with the reason.
3. A sweep (:mod:`fricctl.sweep`): the candidate dimension (the ``controller`` and ``compensator`` axes
   zipped) × the sample dimension (the fitted ``plant.friction.<name>`` axes zipped). Rows are point
   index ``candidate × N + sample``. It is the sweep machinery's file: atomic chunks, the journal, resume,
   ``-j``; each batched chunk holds one candidate's N samples (``SweepOptions.fixed_chunks``).
4. The table → per candidate the statistics of :mod:`fricctl.tune.objective`, the ranking, the chosen
   design; the ``/tune`` group is added to the sweep file through a temporary copy renamed over it
   (the file is never half written), the Pareto figure and ``chosen.yaml`` beside it.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import re
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fricctl.errors import ConfigError, NotBatchable, UserError
from fricctl.tune.candidates import Candidate, default_candidates, load_candidates, pinned
from fricctl.tune.fitdist import FitDistribution, load_fit
from fricctl.tune.objective import (FAIL, METRICS, Objective, feasible, parse_constraint, parse_objective,
                                    rank, summarise)

#: The default base config (no ``--config``): the compensator benchmark's cart-pole from its smaller angle.
DEFAULT_BASE = {
    "plant": {"kind": "cartpole", "initial": {"theta": 0.2325}},
    "controller": {"kind": "lqr", "design": {"model": "viscous"}},
    "simulation": {"t_final": 10.0},
}
DEFAULT_RIG = "quanser_ip02"
#: The batched sampled loop spreads a chunk of this many rows or more over threads (slower on a shared
#: machine: fricctl.sim.sampled.driver.PARALLEL_ROWS); a candidate's chunk stays below it.
MAX_CHUNK = 255


@dataclass
class TuneSettings:
    fit: Path
    output: Path | None = None
    rig: str | None = None
    config: Path | None = None
    set_: list = field(default_factory=list)
    candidates: Path | None = None
    samples: int = 200
    seed: int = 0
    t_final: float | None = None
    objective: str = "lc_amplitude:p90"
    constraints: list = field(default_factory=list)
    saturation_limit: float = 0.05
    failed: str = "inf"
    unbatched: str = "skip"
    workers: int | None = None
    export: str | None = None
    force: bool = False
    progress: bool = True


@dataclass
class TuneResult:
    output: Path
    candidates: list
    rows: list  # per runnable candidate: its summary (name, stats, fail counts)
    order: list  # indices of rows, best first
    objective: Objective
    constraints: list
    sampling: dict
    chosen: int | None
    chosen_config: Path | None
    figure: Path | None
    exports: list
    timing: dict
    n_points: int
    n_run: int
    notes: list
    settings: TuneSettings | None = None


def _slug(text: str) -> str:
    s = re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("._") or "tune"
    return s[:120]


def _base(settings: TuneSettings, dist: FitDistribution) -> tuple[dict, str, list]:
    """The base run config (raw mapping), its source label and notes."""
    from fricctl.experiment.config import parse_set, read_yaml, set_dotted

    notes = []
    if settings.config is not None:
        data, _ = read_yaml(settings.config)
        base, src = copy.deepcopy(data), str(settings.config)
    else:
        base, src = copy.deepcopy(DEFAULT_BASE), "fricctl tune (default base)"
        base["rig"] = {"preset": settings.rig or DEFAULT_RIG}
    if settings.rig is not None:
        base["rig"] = "ideal" if settings.rig == "ideal" else {"preset": settings.rig}
    if settings.t_final is not None:
        base = set_dotted(base, "simulation.t_final", float(settings.t_final))
    for expr in settings.set_:
        k, v = parse_set(expr)
        base = set_dotted(base, k, v)
    plant = base.setdefault("plant", {})
    if not isinstance(plant, dict):
        raise ConfigError(f"{src}: plant: expected a mapping")
    old = plant.get("friction") if isinstance(plant.get("friction"), dict) else {}
    if old.get("model") not in (None, dist.model):
        notes.append(f"the base's friction model {old.get('model')} replaced by the fit's {dist.model}")
        old = {k: v for k, v in old.items() if k in ("smooth_plant",)}
    plant["friction"] = {**old, **dist.friction}
    base.setdefault("name", "tune")
    return base, src, notes


def _nominal_friction(dist: FitDistribution) -> dict:
    from fricctl.experiment.config.control import DESIGN_FRICTION_KEYS

    return {k: float(v) for k, v in dist.friction.items() if k in DESIGN_FRICTION_KEYS}


def _strip(msg: str, src: str) -> str:
    """A config error's message without its source prefix."""
    for pre in (f"{src}: ", "<candidate>: "):
        if msg.startswith(pre):
            msg = msg[len(pre):]
    return msg


def check_candidates(cands: list[Candidate], base: dict, nominal: dict, unbatched: str) -> None:
    """Validate each candidate on the nominal point and ask the batched engine; set ``skipped`` / ``engine``."""
    from fricctl.experiment.batching import batch_key
    from fricctl.experiment.config import validate

    for c in cands:
        data = {**base, "controller": pinned(c, nominal), "compensator": c.compensator}
        try:
            cfg = validate(data, "<candidate>")
        except ConfigError as exc:
            c.skipped = f"cannot run on this rig: {_strip(str(exc), '<candidate>')}"
            continue
        c.meta["config"] = cfg
        try:
            batch_key(cfg)
            c.engine = "batched"
        except NotBatchable as exc:
            if unbatched == "run":
                c.engine = "single"
            else:
                c.skipped = (f"not batchable on this rig ({exc}): one sample at a time on the scipy engine; "
                             "--unbatched run runs it so")


def build_sweep(name: str, base: dict, src: str, runnable: list[Candidate], nominal: dict, dist: FitDistribution,
                X: np.ndarray, chunk: int):
    """The sweep of the candidates (zipped controller, compensator axes) × the samples (zipped parameter axes)."""
    from fricctl.sweep.spec import Axis, SweepDef, base_with_defaults

    full = base_with_defaults({**base, "name": name}, src)
    axes = [Axis("controller", [pinned(c, nominal) for c in runnable]),
            Axis("compensator", [c.compensator for c in runnable])]
    pnames = [f"plant.friction.{n}" for n in dist.names]
    for j, n in enumerate(pnames):
        axes.append(Axis(n, [float(v) for v in X[:, j]]))
    zips = [["controller", "compensator"]] + ([pnames] if len(pnames) > 1 else [])
    return SweepDef(name=name, base={**base, "name": name}, axes=axes, zip_groups=zips, study={"kind": "grid"},
                    batch={"chunk": chunk}, source=src,
                    description=f"fricctl tune of {dist.path}: {len(runnable)} candidates × {X.shape[0]} samples",
                    defaults=full)


def _chunk(n: int) -> int:
    """Rows of a candidate's chunk: its N samples, cut in equal parts below :data:`MAX_CHUNK`."""
    parts = max(1, math.ceil(n / MAX_CHUNK))
    return max(1, math.ceil(n / parts))


def run_tune(settings: TuneSettings, echo=print) -> TuneResult:
    """Everything ``fricctl tune`` does (docs/tune.md); user errors raise a FricctlError (one line)."""
    from fricctl.sweep import SweepOptions, check_options, load_table, run_sweep

    t0 = time.perf_counter()
    if settings.samples < 1:
        raise UserError(f"--samples {settings.samples}: must be at least 1")
    if not 0 <= settings.saturation_limit <= 1:
        raise UserError(f"--saturation-limit {settings.saturation_limit}: a fraction in [0, 1]")
    if settings.failed not in ("inf", "exclude"):
        raise UserError(f"--failed {settings.failed}: expected inf or exclude")
    if settings.unbatched not in ("skip", "run"):
        raise UserError(f"--unbatched {settings.unbatched}: expected skip or run")
    if settings.export is not None and settings.export not in ("c", "json", "mat"):
        raise UserError(f"--export {settings.export}: unknown format (expected c, json or mat)")
    objective = parse_objective(settings.objective)
    constraints = [parse_constraint(c) for c in settings.constraints]
    check_options(settings.workers, None, 1001, None, None, None, None, None)
    dist = load_fit(settings.fit)
    base, src, notes = _base(settings, dist)
    from fricctl.experiment.config import validate

    validate(base, src)  # a bad --rig, --set or base config: its own one-line error, before the candidates
    nominal = _nominal_friction(dist)
    cands = load_candidates(settings.candidates) if settings.candidates else default_candidates(dist.model)
    t_check = time.perf_counter()
    check_candidates(cands, base, nominal, settings.unbatched)
    runnable = [c for c in cands if not c.skipped]
    X, sampling = dist.sample(settings.samples, settings.seed)
    name = _slug(f"tune_{Path(settings.fit).stem}")
    out = Path(settings.output) if settings.output else Path("results") / "tune" / f"{Path(settings.fit).stem}.h5"
    timing = {"prepare_s": time.perf_counter() - t0, "check_s": time.perf_counter() - t_check}
    if not runnable:
        raise UserError(f"{settings.candidates or 'the default candidates'}: no candidate can run on this rig ("
                        + "; ".join(f"{c.name}: {c.skipped}" for c in cands[:3]) + ")")
    sw = build_sweep(name, base, src, runnable, nominal, dist, X, _chunk(settings.samples))
    N = settings.samples
    workers = settings.workers
    if workers is None:  # a chunk per candidate, never threaded (< 256 rows): a process per core, one per chunk
        import os

        workers = max(1, min(os.cpu_count() or 1, len(runnable) * math.ceil(N / _chunk(N))))
    opts = SweepOptions(workers=workers, force=settings.force, progress=settings.progress,
                        fixed_chunks=True, chunk=_chunk(N))
    t_sw = time.perf_counter()
    outcome = run_sweep(sw, out, opts, echo=echo)
    timing["sweep_s"] = time.perf_counter() - t_sw
    if not outcome.complete:  # a broken pool or a lost worker: the finished chunks are kept, nothing is ranked
        left = outcome.counts.get("pending", 0)
        why = "; ".join(m for m in outcome.messages if m)[:200]
        raise UserError(f"{out}: the sweep is incomplete ({left} of {outcome.n_points} points not run"
                        + (f": {why}" if why else "") + "); rerun the same command to finish it (nothing was ranked)")
    df = load_table(out)
    if len(df) != len(runnable) * N:
        raise UserError(f"{out}: the sweep table has {len(df)} rows, expected {len(runnable) * N}")
    for j, n in enumerate(dist.names):  # rows are candidate-major, sample-minor (the grid's C order)
        col = f"plant.friction.{n}"
        if col in df and not np.allclose(np.asarray(df[col], float), np.tile(X[:, j], len(runnable)), rtol=0, atol=0):
            raise UserError(f"{out}: the table's {col} is not the samples' (a file of another tune?); use --force")
    rows = []
    for k, c in enumerate(runnable):
        sub = df.iloc[k * N:(k + 1) * N]
        s = summarise(sub, settings.saturation_limit, settings.failed)
        st = sub["status"].astype(str)
        if (st == "design_error").all():
            msg = str(sub["message"].iloc[0]) if "message" in sub else ""
            c.skipped = f"design error: {msg}"
        eng = sub["engine"].astype(str).iloc[0] if "engine" in sub else ""
        rows.append({"name": c.name, "engine": eng, "skipped": c.skipped, **s})
    ok_rows = [i for i, r in enumerate(rows) if not r["skipped"]]
    order = [ok_rows[i] for i in rank([rows[i] for i in ok_rows], objective, constraints)]
    chosen = next((i for i in order if not feasible(rows[i], constraints)), None)
    for i, r in enumerate(rows):
        r["broken"] = feasible(r, constraints) if not r["skipped"] else []
        r["rank"] = order.index(i) + 1 if i in order else 0
    t_post = time.perf_counter()
    stem = out.with_suffix("")
    figure = pareto_figure(Path(f"{stem}.pareto.png"), rows, order, objective, constraints, chosen)
    chosen_cfg = None
    exports = []
    if chosen is not None:
        chosen_cfg = write_chosen(Path(f"{stem}.chosen.yaml"), {**base, "name": name}, runnable[chosen], nominal,
                                  rows[chosen], objective, dist, sampling)
        if settings.export:
            exports = export_chosen(chosen_cfg, settings.export)
            kinds = [k.get("kind") for k in (runnable[chosen].compensator if isinstance(runnable[chosen].compensator, list)
                                              else [runnable[chosen].compensator])]
            left = [k for k in kinds if k not in ("none", "lugre_observer")]
            if left:
                notes.append(f"the export holds the controller; the compensator {' + '.join(left)} is named in it, not "
                             "exported (docs/export.md)")
    sampling = {**sampling, "design": "each candidate designed on the nominal identified friction "
                "(controller.design.friction); the plant's friction is each sample's"}
    write_tune_group(out, rows, order, objective, constraints, sampling, X, cands, chosen, settings, notes)
    timing["post_s"] = time.perf_counter() - t_post
    timing["total_s"] = time.perf_counter() - t0
    timing["engine_s"] = float(np.nansum(np.asarray(df["wall_time"], float))) if "wall_time" in df else math.nan
    return TuneResult(out, cands, rows, order, objective, constraints, sampling, chosen, chosen_cfg, figure, exports,
                      timing, outcome.n_points, getattr(outcome, "n_run", 0), notes, settings)


def _names_of(rows, order):
    return [rows[i]["name"] for i in order]


def write_tune_group(out: Path, rows, order, objective, constraints, sampling, X, cands, chosen, settings, notes):
    """The ``/tune`` group, added to the sweep file through a temporary copy renamed over it."""
    import h5py

    from fricctl.io.atomic import atomic_h5

    from fricctl.io.lock import exclusive

    size = out.stat().st_size
    with exclusive(out), atomic_h5(out, need=size + 1_000_000) as dst:  # the sweep's lock: one writer at a time
        with h5py.File(out, "r") as src:
            for k in src:
                if k != "tune":
                    src.copy(src[k], dst, name=k)
            for k, v in src.attrs.items():
                dst.attrs[k] = v
        g = dst.create_group("tune")
        g.attrs["objective"] = objective.text
        g.attrs["constraints"] = json.dumps([c.text for c in constraints])
        g.attrs["failed_counts_as"] = settings.failed
        g.attrs["saturation_limit"] = float(settings.saturation_limit)
        g.attrs["chosen"] = rows[chosen]["name"] if chosen is not None else ""
        g.attrs["nothing_met_constraints"] = chosen is None
        g.attrs["sampling"] = json.dumps(sampling)
        g.attrs["notes"] = json.dumps(list(notes))
        g.attrs["fit_sha256"] = hashlib.sha256(Path(settings.fit).read_bytes()).hexdigest()
        t = g.create_group("summary")
        t.create_dataset("name", data=np.array([r["name"] for r in rows], dtype=h5py.string_dtype()))
        t.create_dataset("engine", data=np.array([r["engine"] for r in rows], dtype=h5py.string_dtype()))
        t.create_dataset("skipped", data=np.array([r["skipped"] for r in rows], dtype=h5py.string_dtype()))
        t.create_dataset("broken", data=np.array(["; ".join(r["broken"]) for r in rows], dtype=h5py.string_dtype()))
        t.create_dataset("rank", data=np.array([r["rank"] for r in rows], dtype=int))
        keys = [k for k in rows[0] if k not in ("name", "engine", "skipped", "broken", "rank")] if rows else []
        for k in keys:
            t.create_dataset(k.replace(":", "__"), data=np.array([float(r[k]) for r in rows]))
        t.attrs["columns"] = json.dumps(keys)
        t.attrs["column_names"] = "METRIC:STAT stored as METRIC__STAT"
        g.create_dataset("ranking", data=np.array(_names_of(rows, order), dtype=h5py.string_dtype()))
        s = g.create_group("samples")
        s.create_dataset("values", data=X)
        s.attrs["names"] = json.dumps(list(sampling["names"]))
        c = g.create_group("candidates")
        c.create_dataset("name", data=np.array([x.name for x in cands], dtype=h5py.string_dtype()))
        c.create_dataset("skipped", data=np.array([x.skipped for x in cands], dtype=h5py.string_dtype()))
        c.create_dataset("definition", data=np.array([json.dumps({"controller": x.controller,
                                                                  "compensator": x.compensator}) for x in cands],
                                                     dtype=h5py.string_dtype()))


def write_chosen(path: Path, base: dict, cand: Candidate, nominal: dict, row: dict, objective, dist, sampling) -> Path:
    """The chosen design as a full run config (the rig, the nominal identified friction), validated first."""
    import yaml

    from fricctl.experiment.config import validate
    from fricctl.io.atomic import atomic_write_bytes

    data = copy.deepcopy(base)
    data["name"] = _slug(f"{base.get('name', 'tune')}_chosen")
    data["description"] = (f"fricctl tune: chosen design '{cand.name}' ({objective.text} = {row[objective.column]:.4g} "
                           f"over {sampling['n']} samples of {dist.path}, {sampling['distribution']})")
    data["controller"] = pinned(cand, nominal)
    data["compensator"] = copy.deepcopy(cand.compensator)
    validate(data, str(path))
    head = (f"# fricctl tune: the chosen design, on the rig, with the nominal identified friction of {dist.path}.\n"
            f"# Run it with: fricctl run {path.name}\n")
    atomic_write_bytes(path, (head + yaml.safe_dump(data, sort_keys=False, allow_unicode=True, width=110)).encode())
    return path


def export_chosen(cfg_path: Path, fmt: str) -> list[Path]:
    """One run of the chosen config (its controller, as ``fricctl run`` writes it), then ``fricctl export``."""
    import fricctl
    from fricctl.export import export

    res = Path(str(cfg_path).removesuffix(".yaml") + ".h5")
    fricctl.run(str(cfg_path), output=str(res), force=True)
    return [res, export(res, fmt, force=True)]


def pareto_figure(path: Path, rows, order, objective, constraints, chosen) -> Path | None:
    """Objective against effort (∫u² dt, the objective's statistic), the feasible candidates filled, the
    Pareto front of the two drawn; written atomically."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from fricctl.io.atomic import atomic_write_bytes

    stat = objective.stat or "p90"
    xk = f"effort:{stat}"
    pts = [(i, rows[i].get(xk, math.nan), rows[i].get(objective.column, math.nan)) for i in order]
    fig, ax = plt.subplots(figsize=(7.5, 5.0))
    fin = [(i, x, y) for i, x, y in pts if math.isfinite(x) and math.isfinite(y)]
    for i, x, y in fin:
        ok = not rows[i]["broken"]
        ax.scatter([x], [y], s=60 if i == chosen else 36, marker="*" if i == chosen else "o",
                   facecolors="C0" if ok else "none", edgecolors="C0" if ok else "C3", zorder=3)
        ax.annotate(rows[i]["name"], (x, y), fontsize=7, xytext=(4, 3), textcoords="offset points")
    front, best = [], math.inf
    for i, x, y in sorted(fin, key=lambda p: (p[1], p[2])):
        if y < best:
            front.append((x, y))
            best = y
    if len(front) > 1:
        ax.plot(*zip(*front), "k--", lw=0.8, zorder=2, label="Pareto front")
    ax.scatter([], [], facecolors="C0", edgecolors="C0", label="meets the constraints")
    ax.scatter([], [], facecolors="none", edgecolors="C3", label="breaks a constraint")
    off = [rows[i]["name"] for i, x, y in pts if not (math.isfinite(x) and math.isfinite(y))]
    if fin and all(y > 0 for _, _, y in fin):
        ax.set_yscale("log")
    if fin and all(x > 0 for _, x, _ in fin):
        ax.set_xscale("log")
    unit = METRICS.get(objective.metric, ("", "", ""))[1] if objective.metric != FAIL else ""
    ax.set_xlabel(f"∫u² dt, {stat} over the samples [N² s]")
    ax.set_ylabel(f"{objective.text}" + (f" [{unit}]" if unit else ""))
    title = "fricctl tune: candidates over the fit's uncertainty"
    if off:
        title += f"\n(not drawn, a statistic infinite or undefined: {len(off)})"
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="best")
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return path


__all__ = ["TuneSettings", "TuneResult", "run_tune", "DEFAULT_BASE", "check_candidates", "build_sweep"]
