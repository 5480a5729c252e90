r"""Parameter sweeps, robustness grids and domain-of-attraction maps: resolved, hashed, resumable.

Sweep definition (YAML, ``configs/sweeps/*.yaml``)
--------------------------------------------------
::

    name: doa_lugre
    base: ../lqr_lugre.yaml            # experiment config, relative to this file (or base_config: {...})
    set: {simulation.dt_save: 0.01}    # overrides applied to the base before the axes
    axes:                              # dotted config fields; the grid is their Cartesian product
      plant.initial.theta: {linspace: [-0.8, 0.8, 100]}
      plant.initial.omega: {linspace: [-3.0, 3.0, 100]}
      controller.kind: [lqr, noc]      # an explicit list
      # {logspace: [0, 4, 9]} = 10**linspace(0, 4, 9);  {linspace: [0.5, 1.5, 5], scale: true}
      # multiplies the base value of the field (robustness grids: plant.M over ±50 %)
    zip: [[controller.kind, compensator.kind]]   # axes that vary together (equal lengths)
    link: {plant.friction.smooth_plant.a: controller.design.smoothing.a}   # field := axis value
    study: {kind: doa, theta: plant.initial.theta, omega: plant.initial.omega}
    # or {kind: convergence, axis: controller.design.smoothing.a, reference: max}  (max | min, or
    #    a mapping {other.axis: value} selecting the reference runs, e.g. the exact plant)
    # or {kind: robustness, M: plant.M, m: plant.m}
    batch: {chunk: 500, rtol: 1.0e-7, atol: 1.0e-9, engine: auto}

On the command line: ``fricctl sweep BASE.yaml --axis controller.design.smoothing.a=logspace(0,4,9)``
(``linspace(a,b,n)``, ``logspace(a,b,n)``, ``[v1, v2]`` or ``v1,v2``; ``--zip a,b``).

Before the first point runs, the whole grid is resolved: every point is the base with its axis
values set (:func:`fricctl.experiment.config.set_dotted`), validated (:func:`fricctl.experiment.config.validate`; an error
names the point and the field) and frozen. A point's key is the SHA-256 of its resolved config
(name and description excluded); the grid's key hashes the ordered point keys.

Execution
---------
Points sharing structure (:func:`fricctl.sim.batch.batch_key`) are chunked and run by the batched
integrator; others (AAD compensator, …) run one by one through
:func:`fricctl.experiment.run.run_experiment`. Chunks run in-process, in a local process pool
(``--workers N``) or on Dask (``--dask ADDRESS`` or ``--dask local:N``). Workers return arrays;
only the parent writes files. A failing point is recorded with its status and error and the sweep
goes on (``--fail-fast`` stops).

Resume
------
Each finished chunk is written to ``<out>.journal/chunk-*.npz`` (temporary file, fsync, atomic
rename) next to ``manifest.json`` (grid key, code fingerprint). Running the same command again
keeps every point whose key is in the journal or in an existing result file and runs only the rest.
A changed grid is reported (points whose key still matches are kept); a changed code fingerprint
(hash of the fricctl sources that produce results) is refused unless ``--force``, which recomputes
everything. The result file is only ever written whole, through a temporary file and
``os.replace``; after a complete write the journal is removed.

Result layout (HDF5, ``layout_version`` 1.x, root attr ``kind = "sweep"``)
--------------------------------------------------------------------------
::

    /                 attrs: provenance (fricctl_version, layout_version, kind="sweep", created,
                      config_sha256, name, git_commit, versions), sweep_kind (convergence |
                      robustness | doa | grid), parameter (convergence axis), axis_names, shape,
                      zip (JSON), n_points, n_done, complete, grid_sha256, code_fingerprint,
                      counts (JSON status → n), study (JSON of the study results)
    /config           resolved base config (YAML text)
    /sweep_config     the sweep definition (YAML text)
    /axes/<dotted>    values of each axis (1-D); attrs dim (grid dimension)
    /table/<column>   one 1-D dataset per column, one row per point (C order over the grid):
                      index, key, status, message, engine, wall_time, each axis value under its dotted
                      name, the metrics of fricctl.analysis.metrics (ise_position, stabilized, ...), and study
                      columns (dev_p, dev_theta, is_reference for convergence; cart_mass_scale,
                      pole_mass_scale = truth / nominal for robustness). Pending points: status
                      "pending", metrics NaN.
    /trajectories     optional (--save-trajectories; convergence sweeps always keep them): time (n_t,), state (N, n_t, 4) [p, θ, v, ω],
                      u (N, n_t), downsampled to about --traj-samples samples

Read it with plain h5py or with :func:`load_table` (→ pandas DataFrame; adds short alias columns
such as ``theta0``/``omega0``, ``a``/``eps`` and ``controller``/``label`` for reports).
"""

from __future__ import annotations

from fricctl.errors import SweepError, Interrupted  # noqa: F401  (re-exported)
import hashlib
import json
import math
import os
import re
import sys
import time
from dataclasses import dataclass, field
from itertools import product
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from fricctl.experiment.config import ConfigError, read_yaml, resolved_yaml, set_dotted, validate

SWEEP_KEYS = {"name", "description", "base", "base_config", "set", "axes", "zip", "link", "study", "batch"}
#: Largest grid accepted unless batch.max_points / --max-points says otherwise.
MAX_POINTS = 200_000
FAILED_STATUSES = {"error", "design_error", "failed", "nonfinite", "timeout", "event_budget"}
TRAJ_COLS = 4


# =========================================================================== definition


@dataclass
class Axis:
    name: str  # dotted config field
    values: list

    def __len__(self):
        return len(self.values)


@dataclass
class SweepDef:
    name: str
    base: dict  # raw base mapping (after `set`)
    axes: list[Axis]
    zip_groups: list[list[str]] = field(default_factory=list)
    study: dict = field(default_factory=dict)
    batch: dict = field(default_factory=dict)
    source: str = "<sweep>"
    description: str = ""
    link: dict = field(default_factory=dict)  # target field -> axis whose value it copies

    @property
    def dims(self) -> list[list[Axis]]:
        """Grid dimensions: a lone axis, or a zip group of axes varying together."""
        by = {a.name: a for a in self.axes}
        zipped = {n for g in self.zip_groups for n in g}
        out, seen = [], set()
        for a in self.axes:
            if a.name in seen:
                continue
            if a.name in zipped:
                g = next(g for g in self.zip_groups if a.name in g)
                out.append([by[n] for n in g])
                seen.update(g)
            else:
                out.append([a])
                seen.add(a.name)
        return out

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(d[0]) for d in self.dims)

    def to_mapping(self) -> dict:
        return {"name": self.name, "description": self.description, "base_config": self.base,
                "axes": {a.name: a.values for a in self.axes}, "zip": self.zip_groups, "link": self.link,
                "study": self.study, "batch": self.batch}


_FN = re.compile(r"^\s*(linspace|logspace|range)\s*\((.*)\)\s*$")


def _get_dotted(data: dict, dotted: str):
    cur = data
    for k in dotted.split("."):
        if not isinstance(cur, dict) or k not in cur:
            return None
        cur = cur[k]
    return cur


def parse_axis_values(spec: Any, where: str, base_value=None) -> list:
    """Values of one axis from YAML (list, {linspace|logspace: [a, b, n]}, scale) or CLI text."""
    scale = False
    if isinstance(spec, str):
        m = _FN.match(spec)
        if m:
            try:
                args = [float(x) for x in m.group(2).split(",")]
            except ValueError:
                raise SweepError(f"{where}: cannot parse {spec!r} (expected {m.group(1)}(a, b, n))") from None
            spec = {m.group(1): args}
        else:
            try:
                val = yaml.safe_load(spec if spec.strip().startswith("[") else f"[{spec}]")
            except yaml.YAMLError:
                raise SweepError(f"{where}: cannot parse {spec!r}") from None
            spec = val
    if isinstance(spec, dict):
        spec = dict(spec)
        scale = bool(spec.pop("scale", False))
        if len(spec) != 1:
            raise SweepError(f"{where}: expected one of values, linspace, logspace (and optional scale: true)")
        (kind, args), = spec.items()
        if kind == "values":
            vals = list(args) if isinstance(args, list) else None
        elif kind in ("linspace", "logspace", "range"):
            if not isinstance(args, list) or len(args) != 3 or not all(isinstance(x, (int, float)) for x in args):
                raise SweepError(f"{where}: {kind} needs [start, stop, n]")
            a, b, n = args
            if kind != "range" and (n != int(n) or n < 1):
                raise SweepError(f"{where}: {kind} needs a positive integer count, got {n}")
            if kind != "range" and n > 10**7:
                raise SweepError(f"{where}: {kind} asks for {n:.3g} values (at most 1e+07 per axis)")
            if kind == "range" and (n == 0 or not math.isfinite((b - a) / n) or (b - a) / n > 10**7):
                raise SweepError(f"{where}: range needs a non-zero step giving at most 1e+07 values")
            if kind == "linspace":
                vals = np.linspace(a, b, int(n)).tolist()
            elif kind == "logspace":
                vals = np.logspace(a, b, int(n)).tolist()
            else:
                vals = np.arange(a, b, n).tolist()
        else:
            raise SweepError(f"{where}: unknown axis form {kind!r} (values, linspace, logspace)")
        if vals is None:
            raise SweepError(f"{where}: values must be a list")
    elif isinstance(spec, list):
        vals = list(spec)
    else:
        vals = [spec]
    if not vals:
        raise SweepError(f"{where}: an axis needs at least one value")
    if scale:
        if not isinstance(base_value, (int, float)) or isinstance(base_value, bool):
            raise SweepError(f"{where}: scale: true needs a numeric base value (set it in the base config)")
        vals = [float(base_value) * float(v) for v in vals]
    return [v.item() if isinstance(v, np.generic) else v for v in vals]


def _base_with_defaults(data: dict, source: str) -> dict:
    """Base mapping with every default filled (so `scale` finds e.g. plant.M)."""
    return validate(data, source).model_dump(mode="json")


def load_sweep(path: str | Path | None = None, *, axes_cli: list[str] | None = None, zip_cli: list[str] | None = None,
               set_cli: list[str] | None = None, study_cli: dict | None = None, max_points: int | None = None) -> SweepDef:
    """Read a sweep YAML (or an experiment YAML plus ``--axis`` options) into a :class:`SweepDef`.

    A grid of more than ``max_points`` points (default ``batch.max_points`` or :data:`MAX_POINTS`)
    is refused before any point is resolved.
    """
    from fricctl.experiment.config import parse_set

    data, _ = read_yaml(path)
    src = str(path)
    is_sweep = "axes" in data or "base" in data or "base_config" in data
    if is_sweep:
        unknown = set(data) - SWEEP_KEYS
        if unknown:
            raise SweepError(f"{src}: {sorted(unknown)[0]}: unknown sweep key (expected {', '.join(sorted(SWEEP_KEYS))})")
        if "base" in data:
            bp = (Path(path).parent / str(data["base"])).resolve()
            base, _ = read_yaml(bp)
            base_src = str(bp)
        elif "base_config" in data:
            base = data["base_config"]
            base_src = f"{src}: base_config"
            if not isinstance(base, dict):
                raise SweepError(f"{src}: base_config must be a mapping")
        else:
            raise SweepError(f"{src}: a sweep needs base (a file) or base_config (a mapping)")
        name = str(data.get("name") or Path(path).stem)
        sets = data.get("set") or {}
        if not isinstance(sets, dict):
            raise SweepError(f"{src}: set must be a mapping of dotted.key: value")
        for k, v in sets.items():
            base = set_dotted(base, str(k), v)
        axes_spec = data.get("axes") or {}
        if not isinstance(axes_spec, dict):
            raise SweepError(f"{src}: axes must be a mapping of dotted.field: values")
        zips = data.get("zip") or []
        link = data.get("link") or {}
        study = data.get("study") or {}
        batch = data.get("batch") or {}
        desc = str(data.get("description", ""))
    else:
        base, base_src, name, axes_spec, zips, study, batch, desc = data, src, Path(path).stem, {}, [], {}, {}, ""
        link = {}
        if "name" in base:
            name = str(base["name"])
    for expr in set_cli or []:
        k, v = parse_set(expr)
        base = set_dotted(base, k, v)
    base = {**base, "name": base.get("name", name)}
    full = _base_with_defaults(base, base_src)
    axes: list[Axis] = []
    for k, spec in axes_spec.items():
        axes.append(Axis(str(k), parse_axis_values(spec, f"{src}: axes.{k}", _get_dotted(full, str(k)))))
    for expr in axes_cli or []:
        if "=" not in expr:
            raise SweepError(f"--axis {expr!r}: expected dotted.field=values")
        k, spec = expr.split("=", 1)
        k = k.strip()
        axes = [a for a in axes if a.name != k]
        axes.append(Axis(k, parse_axis_values(spec, f"--axis {k}", _get_dotted(full, k))))
    if not isinstance(zips, list) or not all(isinstance(g, list) for g in zips):
        raise SweepError(f"{src}: zip must be a list of lists of axis names")
    zips = [list(map(str, g)) for g in zips] + [[s.strip() for s in z.split(",")] for z in (zip_cli or [])]
    names = [a.name for a in axes]
    if len(set(names)) != len(names):
        raise SweepError(f"{src}: axis {names[0]} given twice")
    seen = set()
    for g in zips:
        for n in g:
            if n not in names:
                raise SweepError(f"{src}: zip: {n} is not an axis")
            if n in seen:
                raise SweepError(f"{src}: zip: {n} is in two zip groups")
            seen.add(n)
        lens = {len(next(a for a in axes if a.name == n)) for n in g}
        if len(lens) > 1:
            raise SweepError(f"{src}: zip: axes {', '.join(g)} have different lengths {sorted(lens)}")
    if study_cli:
        study = {**study, **study_cli}
    if study and not isinstance(study, dict):
        raise SweepError(f"{src}: study must be a mapping")
    kind = study.get("kind") if study else None
    if kind not in (None, "convergence", "doa", "robustness", "grid"):
        raise SweepError(f"{src}: study.kind: {kind!r} is not convergence, doa, robustness or grid")
    for key in ("axis", "theta", "omega", "M", "m"):
        if study.get(key) is not None and study[key] not in names:
            raise SweepError(f"{src}: study.{key}: {study[key]} is not an axis")
    if kind == "convergence" and not study.get("axis"):
        raise SweepError(f"{src}: study.axis: a convergence study names its axis")
    if kind == "doa" and not study.get("theta"):
        raise SweepError(f"{src}: study.theta: a doa study names its θ0 axis")
    if not isinstance(link, dict) or not all(isinstance(v, str) for v in link.values()):
        raise SweepError(f"{src}: link must map dotted.field: axis name")
    for tgt, axn in link.items():
        if axn not in names:
            raise SweepError(f"{src}: link.{tgt}: {axn} is not an axis")
    ref = study.get("reference", "max") if study else "max"
    if isinstance(ref, dict):
        for k in ref:
            if k not in names:
                raise SweepError(f"{src}: study.reference: {k} is not an axis")
    elif ref not in ("max", "min"):
        raise SweepError(f"{src}: study.reference: expected max, min or a mapping axis: value")
    if not isinstance(batch, dict):
        raise SweepError(f"{src}: batch must be a mapping")
    unknown = set(batch) - {"chunk", "rtol", "atol", "engine", "step", "max_points"}
    if unknown:
        raise SweepError(f"{src}: batch.{sorted(unknown)[0]}: unknown key (chunk, rtol, atol, engine, step, max_points)")
    sw = SweepDef(name=name, base=base, axes=axes, zip_groups=zips, study=dict(study), batch=dict(batch),
                  source=src, description=desc, link={str(k): v for k, v in link.items()})
    limit = max_points if max_points is not None else batch.get("max_points", MAX_POINTS)
    if not isinstance(limit, int) or isinstance(limit, bool) or limit < 1:
        raise SweepError(f"{src}: batch.max_points must be a positive integer")
    n = math.prod(sw.shape) if sw.shape else 1
    if n > limit:
        raise SweepError(f"{src}: the grid has {n:.3g} points ({' x '.join(map(str, sw.shape))}), more than "
                         f"max_points = {limit}; use fewer values or raise batch.max_points / --max-points")
    return sw


# =========================================================================== resolution


def point_key(cfg) -> str:
    """SHA-256 (hex, 32 chars) of a resolved config, without name/description."""
    d = cfg.model_dump(mode="json")
    d.pop("name", None)
    d.pop("description", None)
    return hashlib.sha256(json.dumps(d, sort_keys=True, separators=(",", ":")).encode()).hexdigest()[:32]


@dataclass
class Grid:
    """The frozen grid: one validated config per point, in C order over ``shape``."""

    sweep: SweepDef
    values: list[dict]  # axis name -> value, per point
    configs: list  # validated Config per point
    keys: list[str]

    @property
    def n(self) -> int:
        return len(self.configs)

    @property
    def key(self) -> str:
        h = hashlib.sha256()
        h.update(json.dumps([[a.name, a.values] for a in self.sweep.axes], default=str).encode())
        for k in self.keys:
            h.update(k.encode())
        return h.hexdigest()[:32]


def resolve(sweep: SweepDef) -> Grid:
    """Every point set, validated and hashed before anything runs (ConfigError names the point)."""
    dims = sweep.dims
    values, configs, keys = [], [], []
    for i, combo in enumerate(product(*[range(len(d[0])) for d in dims])):
        data = sweep.base
        vals = {}
        for d, j in zip(dims, combo):
            for ax in d:
                vals[ax.name] = ax.values[j]
                data = set_dotted(data, ax.name, ax.values[j])
        for tgt, axn in sweep.link.items():
            data = set_dotted(data, tgt, vals[axn])
        label = ", ".join(f"{k}={v}" for k, v in vals.items())
        cfg = validate(data, f"{sweep.source}: point {i} ({label})")
        values.append(vals)
        configs.append(cfg)
        keys.append(point_key(cfg))
    return Grid(sweep, values, configs, keys)


def code_fingerprint() -> str:
    """Hash of the sources that turn a resolved config into a result (physics, design, control, sim,
    metrics, the experiment protocol). The config models are left out on purpose: their defaults are part of
    each point's resolved config, hence of the point key, and their messages do not change results."""
    pkg = Path(__file__).resolve().parent.parent
    files = sorted(p for d in ("physics", "design", "control", "sim", "experiment") for p in (pkg / d).rglob("*.py")
                   if not p.name.startswith("config"))
    files.append(pkg / "analysis" / "metrics.py")
    h = hashlib.sha256()
    for p in files:
        h.update(p.relative_to(pkg).as_posix().encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


# =========================================================================== workers


def _downsample(t, n_target):
    if n_target <= 0 or t.size <= n_target:
        return np.arange(t.size)
    step = int(math.ceil((t.size - 1) / (n_target - 1)))
    return np.arange(0, t.size, step)


def _row_out(metrics: dict, status: str, message: str, engine: str, wall: float, traj=None) -> dict:
    return {"metrics": metrics, "status": status, "message": message, "engine": engine, "wall_time": wall, "traj": traj}


def _traj(t, x, u, t_grid):
    """Trajectory resampled onto the common grid (NaN where the run had ended)."""
    X = np.full((t_grid.size, TRAJ_COLS), np.nan)
    U = np.full(t_grid.size, np.nan)
    if t.size:
        last = t[-1]
        m = t_grid <= last + 1e-12
        for c in range(min(TRAJ_COLS, x.shape[1])):
            X[m, c] = np.interp(t_grid[m], t, x[:, c])
        if u.size == t.size:
            U[m] = np.interp(t_grid[m], t, np.nan_to_num(u))
    return X, U


def run_chunk(task: dict) -> dict:
    """Worker: run the points of one chunk; return plain arrays/dicts (never raises for a point).

    ``task``: {"indices", "keys", "configs" (validated Config objects, or JSON mappings), "batch" (bool),
    "options" {...}}.
    """
    from fricctl.experiment.config import validate as _validate

    t0 = time.perf_counter()
    opts = task["options"]
    cfgs = [_validate(c, f"point {i}") if isinstance(c, dict) else c for i, c in zip(task["indices"], task["configs"])]
    want_traj = opts.get("traj_samples", 0) > 0
    rows: list = [None] * len(cfgs)

    def t_grid_for(cfg):
        s = cfg.simulation
        n_save = int(round(s.t_final / s.dt_save)) + 1
        t = np.linspace(0.0, s.t_final, n_save)
        return t[_downsample(t, opts.get("traj_samples", 0))]

    engine = opts.get("engine", "auto")
    if task["batch"] and engine != "scipy":
        try:
            from fricctl.experiment.batching import run_batch_metrics

            if set(opts.get("_inject_error") or ()) & set(task["indices"]):
                raise RuntimeError("injected failure (test)")
            runs, res = run_batch_metrics(cfgs, opts.get("step"), engine=engine, rtol=opts.get("rtol", 1e-7),
                                          atol=opts.get("atol", 1e-9))
            per = res.wall_time / max(len(cfgs), 1)
            for k, (cfg, r) in enumerate(zip(cfgs, runs)):
                traj = _traj(r.sim.t, r.sim.x, r.u, t_grid_for(cfg)) if want_traj else None
                rows[k] = _row_out(r.metrics, r.sim.status, r.sim.message, f"batch-{res.engine}", per, traj)
        except Exception as exc:  # noqa: BLE001 - fall back to the single-run path, point by point
            fallback = f"{type(exc).__name__}: {exc}"
            rows = [None] * len(cfgs)
            task = {**task, "_fallback": fallback}
    for k, cfg in enumerate(cfgs):
        if rows[k] is not None:
            continue
        t1 = time.perf_counter()
        try:
            if opts.get("_inject_error") and task["indices"][k] in opts["_inject_error"]:
                raise RuntimeError("injected failure (test)")
            from fricctl.experiment.run import DesignError, run_experiment

            try:
                r = run_experiment(cfg)
            except DesignError as exc:
                rows[k] = _row_out({"stabilized": False}, "design_error", str(exc), "scipy", time.perf_counter() - t1)
                continue
            traj = _traj(r.sim.t, r.sim.x, r.u, t_grid_for(cfg)) if want_traj else None
            rows[k] = _row_out(r.metrics, r.sim.status, r.sim.message, "scipy", time.perf_counter() - t1, traj)
        except Exception as exc:  # noqa: BLE001 - a point that raises is recorded, the sweep goes on
            msg = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
            rows[k] = _row_out({"stabilized": False}, "error", msg, "scipy", time.perf_counter() - t1)
    return {"indices": list(task["indices"]), "keys": list(task["keys"]), "rows": rows,
            "wall_time": time.perf_counter() - t0, "pid": os.getpid()}


def _worker_init(threads: int):
    try:
        import numba

        numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
    except Exception:  # noqa: BLE001
        pass


# =========================================================================== journal


class Journal:
    """``<out>.journal/``: manifest.json and one npz per finished chunk (tmp + fsync + rename)."""

    def __init__(self, out: Path):
        self.dir = out.with_name(out.name + ".journal")

    def exists(self) -> bool:
        return (self.dir / "manifest.json").exists()

    def manifest(self) -> dict | None:
        try:
            return json.loads((self.dir / "manifest.json").read_text())
        except (OSError, ValueError):
            return None

    def start(self, manifest: dict, wipe: bool):
        if wipe and self.dir.exists():
            self.clear()
        self.dir.mkdir(parents=True, exist_ok=True)
        self._atomic_write(self.dir / "manifest.json", json.dumps(manifest, indent=1).encode())

    @staticmethod
    def _atomic_write(path: Path, data: bytes):
        tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
        try:
            dfd = os.open(path.parent, os.O_RDONLY)
            os.fsync(dfd)
            os.close(dfd)
        except OSError:
            pass

    def append(self, result: dict, seq: int):
        import io

        buf = io.BytesIO()
        np.savez(buf, payload=np.frombuffer(_pack(result), dtype=np.uint8))
        self._atomic_write(self.dir / f"chunk-{seq:06d}-{os.getpid()}.npz", buf.getvalue())

    def load(self) -> dict:
        """key -> row from every readable chunk file."""
        out = {}
        for p in sorted(self.dir.glob("chunk-*.npz")):
            try:
                with np.load(p) as z:
                    res = _unpack(z["payload"].tobytes())
            except Exception:  # noqa: BLE001 - a damaged file is skipped (its points rerun)
                continue
            for k, row in zip(res["keys"], res["rows"]):
                out[k] = row
        return out

    def clear(self):
        for p in self.dir.glob("*"):
            try:
                p.unlink()
            except OSError:
                pass
        try:
            self.dir.rmdir()
        except OSError:
            pass


def _pack(result: dict) -> bytes:
    """Serialise a chunk result: JSON for scalars, raw float64 for trajectories."""
    rows = []
    arrays = []
    for r in result["rows"]:
        rr = {k: v for k, v in r.items() if k != "traj"}
        rr["metrics"] = {k: (v.item() if isinstance(v, np.generic) else v) for k, v in r["metrics"].items()}
        if r.get("traj") is not None:
            X, U = r["traj"]
            rr["traj_shape"] = list(X.shape)
            arrays.append(np.asarray(X, float).ravel())
            arrays.append(np.asarray(U, float).ravel())
        rows.append(rr)
    head = json.dumps({"indices": result["indices"], "keys": result["keys"], "rows": rows}, default=float).encode()
    body = np.concatenate(arrays).tobytes() if arrays else b""
    return len(head).to_bytes(8, "little") + head + body


def _unpack(data: bytes) -> dict:
    n = int.from_bytes(data[:8], "little")
    head = json.loads(data[8:8 + n])
    body = np.frombuffer(data[8 + n:], dtype=float)
    pos = 0
    for r in head["rows"]:
        shp = r.pop("traj_shape", None)
        if shp is not None:
            k = shp[0] * shp[1]
            X = body[pos:pos + k].reshape(shp)
            pos += k
            U = body[pos:pos + shp[0]]
            pos += shp[0]
            r["traj"] = (X, U)
        else:
            r["traj"] = None
    return head


# =========================================================================== progress


class Progress:
    """One stderr line: points done/total, failed, rate, time left."""

    def __init__(self, total: int, already: int, enabled: bool = True, stream=None):
        self.total, self.done, self.failed, self.already = total, already, 0, already
        self.t0 = time.perf_counter()
        self.last = 0.0
        self.enabled = enabled
        self.stream = stream or sys.stderr

    def update(self, n_done: int, n_failed: int, force: bool = False):
        self.done += n_done
        self.failed += n_failed
        now = time.perf_counter()
        if not self.enabled or (not force and now - self.last < 0.5):
            return
        self.last = now
        el = now - self.t0
        new = self.done - self.already
        rate = new / el if el > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else float("nan")
        w = 30
        fill = int(w * self.done / max(self.total, 1))
        eta = f"{left / 60:.0f}m{left % 60:02.0f}s" if math.isfinite(left) else "?"
        self.stream.write(f"\r[{'#' * fill}{'.' * (w - fill)}] {self.done}/{self.total} done, {self.failed} failed, "
                          f"{rate:.1f} pts/s, {eta} left ")
        self.stream.flush()

    def close(self):
        if self.enabled:
            self.update(0, 0, force=True)
            self.stream.write("\n")
            self.stream.flush()


# =========================================================================== execution


@dataclass
class SweepOptions:
    workers: int = 0
    dask: str | None = None
    chunk: int | None = None
    fail_fast: bool = False
    force: bool = False
    save_trajectories: bool = False
    traj_samples: int = 1001
    engine: str | None = None
    rtol: float | None = None
    atol: float | None = None
    step: float | None = None
    progress: bool = True
    inject_error: tuple = ()  # test hook: point indices whose run raises


@dataclass
class SweepOutcome:
    path: Path
    n_points: int
    n_kept: int
    n_run: int
    counts: dict
    complete: bool
    interrupted: bool
    study: dict
    wall_time: float
    messages: list = field(default_factory=list)


def _tasks(grid: Grid, todo: list[int], chunk: int, opts: dict) -> list[dict]:
    from fricctl.experiment.batching import NotBatchable, batch_key

    groups: dict = {}
    singles = []
    for i in todo:
        try:
            k = batch_key(grid.configs[i])
        except NotBatchable:
            singles.append(i)
            continue
        groups.setdefault(k, []).append(i)
    tasks = []
    for idx in groups.values():
        for s in range(0, len(idx), chunk):
            part = idx[s:s + chunk]
            tasks.append({"indices": part, "keys": [grid.keys[i] for i in part], "batch": True,
                          "configs": [grid.configs[i] for i in part], "options": opts})
    for i in singles:
        tasks.append({"indices": [i], "keys": [grid.keys[i]], "batch": False,
                      "configs": [grid.configs[i]], "options": opts})
    return tasks


def _existing_rows(out: Path, grid_keys: set) -> tuple[dict, dict]:
    """key -> row from an existing result file (complete or partial); and its attrs."""
    import h5py

    if not out.exists():
        return {}, {}
    try:
        with h5py.File(out, "r") as f:
            if f.attrs.get("kind") not in ("sweep", b"sweep"):
                return {}, {}
            attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
            t = f["table"]
            keys = [k.decode() if isinstance(k, bytes) else str(k) for k in t["key"][()]]
            status = [s.decode() if isinstance(s, bytes) else str(s) for s in t["status"][()]]
            metric_cols = json.loads(attrs.get("metric_columns", "[]"))
            cols = {}
            for c in metric_cols:
                if c in t:
                    arr = t[c][()]
                    if arr.dtype.kind in ("O", "S"):
                        arr = np.array([x.decode() if isinstance(x, bytes) else str(x) for x in arr], dtype=object)
                    cols[c] = arr
            msg = [m.decode() if isinstance(m, bytes) else str(m) for m in t["message"][()]]
            eng = [m.decode() if isinstance(m, bytes) else str(m) for m in t["engine"][()]]
            wall = t["wall_time"][()]
            trajX = f["trajectories/state"][()] if "trajectories/state" in f else None
            trajU = f["trajectories/u"][()] if "trajectories/u" in f else None
    except (OSError, KeyError, ValueError):
        return {}, {}
    rows = {}
    for i, k in enumerate(keys):
        if status[i] == "pending" or k not in grid_keys:
            continue
        met = {}
        for c, arr in cols.items():
            v = arr[i]
            v = v.item() if isinstance(v, np.generic) else v
            if (isinstance(v, float) and math.isnan(v)) or v == "":
                continue
            met[c] = v
        traj = (trajX[i], trajU[i]) if trajX is not None else None
        rows[k] = {"metrics": met, "status": status[i], "message": msg[i], "engine": eng[i],
                   "wall_time": float(wall[i]), "traj": traj}
    return rows, attrs


def run_sweep(sweep: SweepDef, out: str | Path, options: SweepOptions = SweepOptions(), echo=None) -> SweepOutcome:
    """Resolve, (resume,) execute and write a sweep. See the module docstring."""
    echo = echo or (lambda s: print(s, file=sys.stderr))
    t_start = time.perf_counter()
    out = Path(out)
    if out.exists() and out.is_dir():
        raise SweepError(f"{out}: output path is a directory")
    grid = resolve(sweep)
    fp = code_fingerprint()
    journal = Journal(out)
    msgs: list = []
    keyset = set(grid.keys)
    kept: dict = {}
    if not options.force:
        man = journal.manifest() if journal.exists() else None
        file_rows, file_attrs = _existing_rows(out, keyset)
        for src_name, fpr, gk in (("journal", (man or {}).get("code_fingerprint"), (man or {}).get("grid_sha256")),
                                  ("result file", file_attrs.get("code_fingerprint"), file_attrs.get("grid_sha256"))):
            if fpr is None:
                continue
            if fpr != fp:
                raise SweepError(
                    f"{out}: the existing {src_name} was computed by different code (fingerprint {fpr} ≠ {fp}); "
                    "rerun with --force to recompute every point, or write to another file")
            if gk != grid.key:
                msgs.append(f"grid changed since the existing {src_name} was written; points whose resolved config "
                            "is unchanged are kept")
        kept.update(file_rows)
        if man is not None:
            kept.update({k: v for k, v in journal.load().items() if k in keyset})
    need_traj = options.save_trajectories or sweep.study.get("kind") == "convergence"
    if need_traj:  # kept points without a trajectory are rerun
        kept = {k: v for k, v in kept.items() if v.get("traj") is not None}
    journal.start({"grid_sha256": grid.key, "code_fingerprint": fp, "n_points": grid.n, "name": sweep.name,
                   "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}, wipe=options.force)
    todo = [i for i, k in enumerate(grid.keys) if k not in kept]
    b = sweep.batch
    chunk = int(options.chunk or b.get("chunk") or 256)
    wopts = {"engine": options.engine or b.get("engine", "auto"), "rtol": float(options.rtol or b.get("rtol", 1e-7)),
             "atol": float(options.atol or b.get("atol", 1e-9)), "step": options.step or b.get("step"),
             "traj_samples": int(options.traj_samples) if need_traj else 0,
             "_inject_error": list(options.inject_error)}
    if kept:
        msgs.append(f"resuming: {len(grid.keys) - len(todo)} of {grid.n} points kept (not recomputed), {len(todo)} to run")
    for m in msgs:
        echo(m)
    results: dict = dict(kept)
    interrupted = False
    broken = None
    prog = Progress(grid.n, grid.n - len(todo), enabled=options.progress)
    n_run = 0
    try:
        if todo:
            tasks = _tasks(grid, todo, chunk, wopts)
            for seq, res in enumerate(_execute(tasks, options)):
                journal.append(res, seq)
                nf = 0
                for k, row in zip(res["keys"], res["rows"]):
                    results[k] = row
                    nf += row["status"] in FAILED_STATUSES
                n_run += len(res["keys"])
                prog.update(len(res["keys"]), nf)
                if options.fail_fast and nf:
                    bad = next(r for r in res["rows"] if r["status"] in FAILED_STATUSES)
                    echo(f"\n--fail-fast: stopping after a point failed ({bad['status']}: {bad['message']})")
                    break
    except KeyboardInterrupt:
        interrupted = True
    except SweepError:
        raise
    except Exception as exc:  # noqa: BLE001 - a broken pool / lost cluster: keep what is done, then report
        broken = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
    finally:
        prog.close()
    complete = all(k in results for k in grid.keys)
    study = postprocess(grid, results) if complete else {}
    write_sweep(out, grid, results, fp, study, save_trajectories=options.save_trajectories or need_traj,
                complete=complete)
    counts: dict = {}
    for k in grid.keys:
        st = results[k]["status"] if k in results else "pending"
        counts[st] = counts.get(st, 0) + 1
    if complete:
        journal.clear()
    outcome = SweepOutcome(out, grid.n, grid.n - len(todo), n_run, counts, complete, interrupted, study,
                           time.perf_counter() - t_start, msgs)
    if interrupted:
        raise SweepInterrupted(outcome)
    if broken:
        done = grid.n - counts.get("pending", 0)
        raise SweepError(f"{out}: execution failed ({broken}); {done} of {grid.n} points are kept in the journal "
                         "and the result file; run the same command again to resume")
    return outcome


class SweepInterrupted(Interrupted):
    """A sweep stopped by Ctrl-C/SIGTERM; ``outcome`` says what was finished (and kept)."""

    def __init__(self, outcome: SweepOutcome):
        super().__init__("interrupted")
        self.outcome = outcome


def _execute(tasks: list[dict], options: SweepOptions):
    """Yield chunk results as they finish (in-process, process pool or Dask)."""
    if options.dask:
        yield from _execute_dask(tasks, options.dask)
        return
    if options.workers and options.workers > 1:
        import concurrent.futures as cf
        import multiprocessing as mp

        threads = max(1, (os.cpu_count() or 1) // options.workers)
        ex = cf.ProcessPoolExecutor(options.workers, mp_context=mp.get_context("spawn"), initializer=_worker_init,
                                    initargs=(threads,))
        try:
            pending = set()
            it = iter(tasks)
            for t in it:
                pending.add(ex.submit(run_chunk, t))
                if len(pending) >= 2 * options.workers:
                    break
            while pending:
                done, pending = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
                for fut in done:
                    yield fut.result()
                    nxt = next(it, None)
                    if nxt is not None:
                        pending.add(ex.submit(run_chunk, nxt))
        finally:
            ex.shutdown(wait=False, cancel_futures=True)
        return
    for t in tasks:
        yield run_chunk(t)


def _execute_dask(tasks: list[dict], address: str):
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if address.startswith("local"):
        spec = address.split(":", 1)[1] if ":" in address else "1"
        processes = not address.startswith("local-threads")
        try:
            n = int(spec)
        except ValueError:
            raise SweepError(f"--dask {address}: expected local:N or local-threads:N") from None
        kw = {"host": "127.0.0.1"} if processes else {}  # loopback only
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=processes, dashboard_address=None, **kw)
        client = Client(cluster)
    else:
        try:
            client = Client(address, timeout=10)
        except (OSError, TimeoutError) as exc:
            raise SweepError(f"--dask {address}: cannot connect ({type(exc).__name__}: {exc})") from None
    try:
        futs = [client.submit(run_chunk, t, pure=False) for t in tasks]
        for fut in as_completed(futs):
            yield fut.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


# =========================================================================== studies


def _group_rows(grid: Grid, exclude: set) -> dict:
    groups: dict = {}
    for i, vals in enumerate(grid.values):
        key = tuple((k, v) for k, v in vals.items() if k not in exclude)
        groups.setdefault(key, []).append(i)
    return groups


def _label(key) -> str:
    short = [k.split(".")[-1] for k, _ in key]
    names = [s if short.count(s) == 1 else ".".join(k.split(".")[-2:]) for s, (k, _) in zip(short, key)]
    return ", ".join(f"{n}={v}" for n, (_, v) in zip(names, key)) or "all"


def postprocess(grid: Grid, results: dict) -> dict:
    """Study results (also stored as table columns ``dev_p``, ``dev_theta``); see module docstring."""
    st = grid.sweep.study
    kind = st.get("kind")
    rows = [results[k] for k in grid.keys]
    if kind == "convergence":
        return _convergence(grid, rows, st)
    if kind == "doa":
        return _doa(grid, rows, st)
    if kind == "robustness":
        return _robustness(grid, rows, st)
    return {}


def _robustness(grid: Grid, rows, st) -> dict:
    """Per variant (the axes other than the mass axes): stabilised count, limit-cycle amplitude."""
    excl = {st.get("M", "plant.M"), st.get("m", "plant.m")}
    out = {}
    for key, idx in _group_rows(grid, excl).items():
        ok = np.array([bool(rows[i]["metrics"].get("stabilized", False)) for i in idx])
        lc = np.array([float(rows[i]["metrics"].get("lc_amplitude", np.nan)) for i in idx])
        ise = np.array([float(rows[i]["metrics"].get("ise_position", np.nan)) for i in idx])
        fin = np.isfinite(lc)
        out[_label(key)] = {"n_points": len(idx), "n_stabilized": int(ok.sum()),
                            "lc_amplitude_median": float(np.median(lc[fin])) if fin.any() else float("nan"),
                            "lc_amplitude_max": float(np.max(lc[fin])) if fin.any() else float("nan"),
                            "ise_position_median": float(np.nanmedian(ise)) if np.isfinite(ise).any() else float("nan")}
    return {"kind": "robustness", "groups": out}


def _convergence(grid: Grid, rows, st) -> dict:
    """Deviation of each point's p(t), θ(t) from a reference run, per group of the other axes.

    ``reference: max | min``: the run at the largest / smallest value of the axis (the sharpest
    approximation; the most extreme *successful* run if that one failed). ``reference: {axis:
    value}``: the run at the same axis value with that other axis at ``value`` — e.g. the exact
    plant (``plant.friction.smooth_plant.sign: exact``) against the smoothed one. dev_p =
    max_t |p(t) − p_ref(t)| on the stored trajectory grid; NaN when either run did not succeed.
    The rate is the least-squares slope of log dev against log(axis value) over the non-reference
    points; ``slope_successive`` uses max_t |p_{k+1} − p_k| between neighbouring axis values
    instead (no reference needed).
    """
    ax = st["axis"]
    ref_mode = st.get("reference", "max")
    dev_p = np.full(grid.n, np.nan)
    dev_th = np.full(grid.n, np.nan)
    ok = [r["status"] == "success" and r.get("traj") is not None for r in rows]
    is_ref = np.zeros(grid.n, bool)

    def dev(i, j):
        a, b = rows[i]["traj"][0], rows[j]["traj"][0]
        return float(np.nanmax(np.abs(a[:, 0] - b[:, 0]))), float(np.nanmax(np.abs(a[:, 1] - b[:, 1])))

    groups_out = {}
    excl = {ax} | (set(ref_mode) if isinstance(ref_mode, dict) else set())
    for key, idx in _group_rows(grid, excl).items():
        if isinstance(ref_mode, dict):
            cand = [i for i in idx if all(grid.values[i][k] == v for k, v in ref_mode.items())]
            is_ref[cand] = True
            test = [i for i in idx if i not in cand]
            by_val = {grid.values[i][ax]: i for i in cand}
            for i in test:
                j = by_val.get(grid.values[i][ax])
                if j is not None and ok[i] and ok[j]:
                    dev_p[i], dev_th[i] = dev(i, j)
            idx = test
            ref_value = None
        vals = np.array([float(grid.values[i][ax]) for i in idx])
        order = np.argsort(vals)
        idx = [idx[o] for o in order]
        vals = vals[order]
        if not isinstance(ref_mode, dict):
            good = [i for i in idx if ok[i]]
            ref = (good[-1] if ref_mode == "max" else good[0]) if good else None
            ref_value = float(grid.values[ref][ax]) if ref is not None else None
            if ref is not None:
                is_ref[ref] = True
            for i in idx:
                if ref is not None and ok[i]:
                    dev_p[i], dev_th[i] = dev(i, ref)
        succ = np.array([dev(i, j)[0] if ok[i] and ok[j] and not isinstance(ref_mode, dict) else np.nan
                         for i, j in zip(idx[:-1], idx[1:])])
        mid = np.sqrt(vals[:-1] * vals[1:]) if np.all(vals > 0) else (vals[:-1] + vals[1:]) / 2
        fit = [k for k, i in enumerate(idx) if isinstance(ref_mode, dict) or float(grid.values[i][ax]) != ref_value]
        groups_out[_label(key)] = {
            "axis": ax, "values": vals.tolist(), "reference": ref_mode if isinstance(ref_mode, dict) else ref_mode,
            "reference_value": ref_value,
            "dev_p": [float(dev_p[i]) for i in idx], "dev_theta": [float(dev_th[i]) for i in idx],
            "successive_dev_p": succ.tolist(), "slope_successive": _loglog_slope(mid, succ),
            "slope_vs_reference": _loglog_slope(vals[fit], dev_p[np.array(idx, int)[fit]] if idx else []),
            "slope_theta_vs_reference": _loglog_slope(vals[fit], dev_th[np.array(idx, int)[fit]] if idx else []),
            "status": [rows[i]["status"] for i in idx],
        }
    return {"kind": "convergence", "axis": ax, "reference": ref_mode, "groups": groups_out,
            "columns": {"dev_p": dev_p, "dev_theta": dev_th, "is_reference": is_ref}}


def _loglog_slope(x, y) -> float:
    x, y = np.asarray(x, float), np.asarray(y, float)
    m = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    if m.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(x[m]), np.log(y[m]), 1)[0])


def _doa(grid: Grid, rows, st) -> dict:
    tax, oax = st["theta"], st.get("omega")
    groups_out = {}
    for key, idx in _group_rows(grid, {tax, oax} - {None}).items():
        th = np.array([float(grid.values[i][tax]) for i in idx])
        om = np.array([float(grid.values[i][oax]) for i in idx]) if oax else np.zeros(len(idx))
        ok = np.array([bool(rows[i]["metrics"].get("stabilized", False)) for i in idx])
        om0 = om[np.argmin(np.abs(om))]
        line = np.isclose(om, om0)
        thl, okl = th[line], ok[line]
        max_any = float(np.max(np.abs(thl[okl]))) if okl.any() else 0.0
        # contiguous: largest r with every grid θ0, |θ0| ≤ r (at ω0 ≈ 0), stabilised
        order = np.argsort(np.abs(thl))
        r = 0.0
        for o in order:
            if not okl[o]:
                break
            r = float(abs(thl[o]))
        groups_out[_label(key)] = {"n_points": len(idx), "n_stabilized": int(ok.sum()),
                                   "fraction": float(ok.mean()) if ok.size else 0.0, "omega0_line": float(om0),
                                   "max_stabilized_abs_theta0": max_any, "contiguous_abs_theta0": r}
    return {"kind": "doa", "theta": tax, "omega": oax, "groups": groups_out}


# =========================================================================== writing / reading


def write_sweep(out: Path, grid: Grid, results: dict, fingerprint: str, study: dict, *, save_trajectories: bool,
                complete: bool) -> Path:
    """Write the whole sweep file atomically (fricctl.io.store.atomic_h5)."""
    import h5py

    from fricctl.io.store import atomic_h5, provenance, write_attrs

    sw = grid.sweep
    sweep_text = yaml.safe_dump(sw.to_mapping(), sort_keys=False, allow_unicode=True)
    base_text = resolved_yaml(grid.configs[0]) if grid.configs else ""
    N = grid.n
    rows = [results.get(k) for k in grid.keys]
    metric_cols: list = []
    reserved = {"index", "key", "status", "message", "engine", "wall_time"} | {a.name for a in sw.axes} | set(study.get("columns", {}))
    for r in rows:
        if r is None:
            continue
        for k in r["metrics"]:
            if k not in metric_cols and k not in reserved:
                metric_cols.append(k)
    counts: dict = {}
    for r in rows:
        s = r["status"] if r else "pending"
        counts[s] = counts.get(s, 0) + 1
    kind = sw.study.get("kind") or "grid"
    with atomic_h5(out) as f:
        write_attrs(f, provenance("sweep", sweep_text, sw.name))
        write_attrs(f, {
            "sweep_kind": kind, "axis_names": [a.name for a in sw.axes] or ["(none)"],
            "shape": np.array(sw.shape or (1,), dtype=np.int64), "zip": json.dumps(sw.zip_groups),
            "n_points": N, "n_done": sum(r is not None for r in rows), "complete": bool(complete),
            "grid_sha256": grid.key, "code_fingerprint": fingerprint, "counts": json.dumps(counts),
            "metric_columns": json.dumps(metric_cols),
            "study": json.dumps({k: v for k, v in study.items() if k != "columns"}, default=float),
        })
        if kind == "convergence":
            f.attrs["parameter"] = sw.study["axis"]
            f.attrs["reference"] = json.dumps(sw.study.get("reference", "max"))
        f.create_dataset("config", data=base_text, dtype=h5py.string_dtype())
        f.create_dataset("sweep_config", data=sweep_text, dtype=h5py.string_dtype())
        ga = f.create_group("axes")
        for d_i, dim in enumerate(sw.dims):
            for ax in dim:
                ds = ga.create_dataset(ax.name, data=_column(ax.values))
                ds.attrs["dim"] = d_i
        t = f.create_group("table")
        sdt = h5py.string_dtype()
        t.create_dataset("index", data=np.arange(N, dtype=np.int64))
        t.create_dataset("key", data=np.array(grid.keys, dtype=object), dtype=sdt)
        t.create_dataset("status", data=np.array([r["status"] if r else "pending" for r in rows], dtype=object), dtype=sdt)
        t.create_dataset("message", data=np.array([r["message"] if r else "" for r in rows], dtype=object), dtype=sdt)
        t.create_dataset("engine", data=np.array([r["engine"] if r else "" for r in rows], dtype=object), dtype=sdt)
        t.create_dataset("wall_time", data=np.array([r["wall_time"] if r else np.nan for r in rows], float))
        for ax in sw.axes:
            t.create_dataset(ax.name, data=_column([v[ax.name] for v in grid.values]))
        for c in metric_cols:
            vals = [r["metrics"].get(c) if r else None for r in rows]
            if any(isinstance(v, str) for v in vals):
                t.create_dataset(c, data=np.array(["" if v is None else str(v) for v in vals], dtype=object), dtype=sdt)
            elif all(isinstance(v, (bool, np.bool_)) or v is None for v in vals):
                t.create_dataset(c, data=np.array([bool(v) if v is not None else False for v in vals]))
            else:
                t.create_dataset(c, data=np.array([np.nan if v is None else float(v) for v in vals], float))
        for c, arr in study.get("columns", {}).items():
            arr = np.asarray(arr)
            t.create_dataset(c, data=arr if arr.dtype == bool else arr.astype(float))
        if kind == "robustness":
            base_full = _base_with_defaults(sw.base, sw.source)
            for col, field_key, default in (("cart_mass_scale", "M", "plant.M"), ("pole_mass_scale", "m", "plant.m")):
                axn = sw.study.get(field_key, default)
                nom = (base_full.get("controller", {}).get("design", {}).get("nominal") or {}).get(field_key)
                nom = nom if nom is not None else _get_dotted(base_full, default)
                vals = [float(_get_dotted(c.model_dump(mode="json"), axn)) / float(nom) for c in grid.configs]
                t.create_dataset(col, data=np.array(vals))
        trs = [r.get("traj") if r else None for r in rows]
        if save_trajectories and any(x is not None for x in trs):
            first = next(x for x in trs if x is not None)
            nt = first[0].shape[0]
            cfg0 = grid.configs[0].simulation
            n_save = int(round(cfg0.t_final / cfg0.dt_save)) + 1
            tt = np.linspace(0, cfg0.t_final, n_save)
            tt = tt[_downsample(tt, nt)]
            g = f.create_group("trajectories")
            g.attrs["columns"] = np.array(["p", "theta", "v", "omega"], dtype=object).astype(sdt)
            g.create_dataset("time", data=tt[:nt])
            S = np.full((N, nt, TRAJ_COLS), np.nan)
            U = np.full((N, nt), np.nan)
            for i, x in enumerate(trs):
                if x is not None and x[0].shape[0] == nt:
                    S[i], U[i] = x
            g.create_dataset("state", data=S, compression="gzip", chunks=(1, nt, TRAJ_COLS))
            g.create_dataset("u", data=U, compression="gzip", chunks=(1, nt))
    return out


def _column(vals):
    if all(isinstance(v, bool) for v in vals):
        return np.array(vals, bool)
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
        return np.array(vals, float)
    import h5py

    return np.array([json.dumps(v) if isinstance(v, (dict, list)) else str(v) for v in vals], dtype=h5py.string_dtype())


def load_table(path: str | Path):
    """The sweep's /table as a pandas DataFrame (one row per point).

    Strings are decoded, bool columns stay bool. Short aliases are added where unambiguous:
    the last component of each axis name (``a``, ``eps``, ``M``, ``theta``, ...), ``theta0`` /
    ``omega0`` for the initial-state axes, ``controller`` (controller kind) and ``label`` (the
    non-numeric axis values, e.g. ``lqr / aad``).
    """
    import pandas as pd

    from fricctl.io.store import open_result

    with open_result(path, expect="sweep") as f:
        t = f["table"]
        cols = {}
        for k, ds in t.items():
            arr = ds[()]
            if arr.dtype.kind in ("O", "S"):
                arr = np.array([x.decode() if isinstance(x, bytes) else x for x in arr], dtype=object)
            cols[k] = arr
        axes = [a.decode() if isinstance(a, bytes) else str(a) for a in f.attrs.get("axis_names", [])]
        cfg_text = f["config"][()]
    df = pd.DataFrame(cols)
    if "index" in df:
        df = df.sort_values("index").reset_index(drop=True)
    lasts = [a.split(".")[-1] for a in axes if a in df]
    for a in axes:
        if a not in df:
            continue
        short = a.split(".")[-1]
        if lasts.count(short) == 1 and short not in df:
            df[short] = df[a]
        if a == "plant.initial.theta" and "theta0" not in df:
            df["theta0"] = df[a]
        if a == "plant.initial.omega" and "omega0" not in df:
            df["omega0"] = df[a]
    if "controller.kind" in df:
        df["controller"] = df["controller.kind"]
    elif "controller" not in df:
        try:
            text = cfg_text.decode() if isinstance(cfg_text, bytes) else str(cfg_text)
            df["controller"] = (yaml.safe_load(text) or {}).get("controller", {}).get("kind", "")
        except yaml.YAMLError:
            pass
    cat = [a for a in axes if a in df and df[a].dtype == object]
    if cat:
        df["label"] = df[cat].astype(str).agg(" / ".join, axis=1)
    return df


def summary_lines(outcome: SweepOutcome) -> list[str]:
    """Human-readable end-of-sweep summary (counts and study figures)."""
    lines = []
    c = ", ".join(f"{k} {v}" for k, v in sorted(outcome.counts.items(), key=lambda kv: -kv[1]))
    lines.append(f"sweep: {outcome.n_points} points ({outcome.n_kept} kept, {outcome.n_run} run) in "
                 f"{outcome.wall_time:.1f} s: {c}")
    st = outcome.study or {}
    if st.get("kind") == "convergence":
        for g, d in st["groups"].items():
            rv = d["reference_value"]
            rdesc = (", ".join(f"{k}={v}" for k, v in d["reference"].items()) if isinstance(d["reference"], dict)
                     else f"{d['axis']} = {rv:g}" if rv is not None else "none succeeded")
            lines.append(f"convergence [{g}] along {d['axis']} (reference: {rdesc}):")
            for v, dp, dt, s in zip(d["values"], d["dev_p"], d["dev_theta"], d["status"]):
                lines.append(f"  {v:>12.4g}  max|p − p_ref| {dp:10.3e}  max|θ − θ_ref| {dt:10.3e}  {s}")
            lines.append(f"  log-log slope d log(dev) / d log({d['axis'].split('.')[-1]}): max|p − p_ref| "
                         f"{d['slope_vs_reference']:.3f}, max|θ − θ_ref| {d['slope_theta_vs_reference']:.3f}; "
                         f"successive differences max|p_k+1 − p_k|: {d['slope_successive']:.3f}")
    elif st.get("kind") == "robustness":
        lines.append("robustness (true-plant masses varied, design nominal):")
        for g, d in st["groups"].items():
            lines.append(f"  [{g}] stabilised {d['n_stabilized']}/{d['n_points']}; limit cycle |p| median "
                         f"{d['lc_amplitude_median']:.4g} m, max {d['lc_amplitude_max']:.4g} m; "
                         f"∫p² dt median {d['ise_position_median']:.4g}")
    elif st.get("kind") == "doa":
        lines.append(f"domain of attraction over {st['theta']}" + (f" × {st['omega']}" if st.get("omega") else "") + ":")
        for g, d in st["groups"].items():
            lines.append(f"  [{g}] stabilised {d['n_stabilized']}/{d['n_points']} ({d['fraction']:.0%}); at ω0 = "
                         f"{d['omega0_line']:g}: largest stabilised |θ0| {d['max_stabilized_abs_theta0']:.4g} rad, "
                         f"all stabilised up to |θ0| = {d['contiguous_abs_theta0']:.4g} rad")
    return lines
