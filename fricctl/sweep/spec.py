r"""The sweep definition: axes, zip and link groups, the study, batch options (YAML or the command line).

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
    derive: {plant.friction.sigma1: "2 * 0.5 * sqrt(plant.friction.sigma0 * plant.mass)"}  # field := f(fields)
    study: {kind: doa, theta: plant.initial.theta, omega: plant.initial.omega}
    # or {kind: convergence, axis: controller.design.smoothing.a, reference: max}  (max | min, or
    #    a mapping {other.axis: value} selecting the reference runs, e.g. the exact plant;
    #    metrics: [lc_amplitude, ...] also compares those metrics with the reference's, and
    #    fit: {min: 1.0e4, max: .inf} sets the axis range of the fitted log-log slopes)
    # or {kind: robustness, M: plant.M, m: plant.m}
    batch: {chunk: 500, rtol: 1.0e-7, atol: 1.0e-9, engine: auto, method: auto}   # method: auto | dopri5 | rodas4

On the command line: ``fricctl sweep BASE.yaml --axis controller.design.smoothing.a=logspace(0,4,9)``
(``linspace(a,b,n)``, ``logspace(a,b,n)``, ``[v1, v2]`` or ``v1,v2``; ``--zip a,b``).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from fricctl.errors import SweepError
from fricctl.experiment.config import parse_set, read_yaml, set_dotted, validate
from fricctl.experiment.config.loading import line_of
from fricctl.experiment.config.suggest import did_you_mean
from fricctl.io.paths import check_name

SWEEP_KEYS = {"name", "description", "base", "base_config", "set", "axes", "zip", "link", "derive", "study", "batch"}
#: Largest grid accepted unless batch.max_points / --max-points says otherwise.
MAX_POINTS = 200_000
#: The keys of a sweep file's ``batch:`` mapping (each also a ``fricctl sweep`` option).
BATCH_KEYS = ("chunk", "rtol", "atol", "engine", "method", "max_points")
#: Smallest relative tolerance of the batched integrator: 100 machine epsilons (scipy's floor too);
#: below it no step of a double-precision Dormand–Prince pair is ever accepted.
RTOL_MIN = 100 * float(np.finfo(float).eps)


def batch_value(key: str, value):
    """``value`` of batch option ``key`` normalised (int chunk / max_points, float rtol / atol), or a
    ValueError saying what is wrong. The one rule for a sweep file's ``batch:`` and the command line's
    ``--chunk``, ``--rtol``, ``--atol``, ``--max-points`` (and the Python API's arguments)."""
    if key in ("chunk", "max_points"):
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer)) or value != int(value):
            raise ValueError(f"{value!r} is not a whole number (it must be an integer of at least 1)")
        if value < 1:
            raise ValueError(f"{value!r}: must be at least 1")
        return int(value)
    if key in ("rtol", "atol"):
        v = value
        if isinstance(v, str):  # YAML 1.1 reads 1e-5 (no dot) as text
            try:
                v = float(v)
            except ValueError:
                raise ValueError(f"{value!r} is not a number") from None
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
            raise ValueError(f"{value!r} is not a number")
        v = float(v)
        if not math.isfinite(v):
            raise ValueError(f"{value!r}: must be a finite number")
        if key == "rtol" and not RTOL_MIN <= v < 1:
            raise ValueError(f"{value!r}: must be at least {RTOL_MIN:.2g} (100 machine epsilons) and below 1")
        if key == "atol" and v < 0:
            raise ValueError(f"{value!r}: must be at least 0")
        return v
    if key == "engine":
        if value is not None and not isinstance(value, str):
            raise ValueError(f"{value!r} is not an engine name")
        return value
    if key == "method":  # the batched integrator's method (fricctl.sim.batch.stiffness)
        from fricctl.sim.batch.stiffness import METHODS

        if value is not None and value not in METHODS:
            raise ValueError(f"{value!r} is not a method{did_you_mean(str(value), METHODS)} ({', '.join(METHODS)})")
        return value
    raise ValueError("unknown batch option")


@dataclass
class Axis:
    """One sweep axis: a dotted config field and the values it takes."""

    name: str  # dotted config field
    values: list

    def __len__(self):
        return len(self.values)


@dataclass
class SweepDef:
    """A validated sweep definition (nothing resolved yet: see :func:`fricctl.sweep.grid.resolve`)."""

    name: str
    base: dict  # raw base mapping (after `set`)
    axes: list[Axis]
    zip_groups: list[list[str]] = field(default_factory=list)
    study: dict = field(default_factory=dict)
    batch: dict = field(default_factory=dict)
    source: str = "<sweep>"
    description: str = ""
    link: dict = field(default_factory=dict)  # target field -> axis whose value it copies
    derive: dict = field(default_factory=dict)  # target field -> expression text (fricctl.sweep.derive)
    #: the base with every default filled, where a derive expression reads a field no axis or base sets
    defaults: dict = field(default_factory=dict, repr=False, compare=False)
    #: where each part was given, for warnings with a file line (not part of the definition: never hashed)
    places: dict = field(default_factory=dict, repr=False, compare=False)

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
        out = {"name": self.name, "description": self.description, "base_config": self.base,
               "axes": {a.name: a.values for a in self.axes}, "zip": self.zip_groups, "link": self.link,
               "study": self.study, "batch": self.batch}
        if self.derive:  # only when given: the definitions (and keys) of sweeps without it are unchanged
            out["derive"] = self.derive
        return out


_FN = re.compile(r"^\s*(linspace|logspace|range)\s*\((.*)\)\s*$")


def get_dotted(data: dict, dotted: str):
    cur = data
    for k in dotted.split("."):
        if isinstance(cur, list) and k.isdigit() and int(k) < len(cur):  # a list entry: compensator.1.gain
            cur = cur[int(k)]
            continue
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


def base_with_defaults(data: dict, source: str, text: str | None = None, prefix: tuple = ()) -> dict:
    """Base mapping with every default filled (so `scale` finds e.g. plant.M); errors name the YAML line."""
    return validate(data, source, text, prefix).model_dump(mode="json")


def locator(src: str, text: str | None):
    """``at(*path)`` → ``"src:LINE"`` of the YAML key at ``path`` in ``text`` (``src`` when not found)."""
    try:
        node = yaml.compose(text) if text else None
    except yaml.YAMLError:
        node = None

    def at(*path) -> str:
        ln = line_of(node, [str(p) for p in path]) if node is not None else None
        return f"{src}:{ln}" if ln else src

    return at


def load_sweep(path: str | Path | None = None, *, axes_cli: list[str] | None = None, zip_cli: list[str] | None = None,
               set_cli: list[str] | None = None, study_cli: dict | None = None, max_points: int | None = None) -> SweepDef:
    """Read a sweep YAML (or an experiment YAML plus ``--axis`` options) into a :class:`SweepDef`.

    A grid of more than ``max_points`` points (default ``batch.max_points`` or :data:`MAX_POINTS`)
    is refused before any point is resolved.
    """
    data, text = read_yaml(path)
    src = str(path)
    at = locator(src, text)
    base_text, base_prefix = text, ()
    is_sweep = "axes" in data or "base" in data or "base_config" in data
    if is_sweep:
        unknown = set(data) - SWEEP_KEYS
        if unknown:
            key = sorted(unknown)[0]
            raise SweepError(f"{at(key)}: {key}: unknown sweep key{did_you_mean(key, SWEEP_KEYS)} "
                             f"(expected {', '.join(sorted(SWEEP_KEYS))})")
        if "base" in data and "base_config" in data:
            raise SweepError(f"{at('base_config')}: base and base_config: give exactly one (a file or a mapping)")
        if "base" in data:
            bp = (Path(path).parent / str(data["base"])).resolve()
            base, base_text = read_yaml(bp)
            base_src = str(bp)
        elif "base_config" in data:
            base = data["base_config"]
            base_src, base_prefix = src, ("base_config",)
            if not isinstance(base, dict):
                raise SweepError(f"{at('base_config')}: base_config must be a mapping")
        else:
            raise SweepError(f"{src}: a sweep needs base (a file) or base_config (a mapping)")
        name = str(data.get("name") or Path(path).stem)
        sets = data.get("set") or {}
        if not isinstance(sets, dict):
            raise SweepError(f"{at('set')}: set must be a mapping of dotted.key: value")
        for k, v in sets.items():
            base = set_dotted(base, str(k), v)
        axes_spec = data.get("axes") or {}
        if not isinstance(axes_spec, dict):
            raise SweepError(f"{at('axes')}: axes must be a mapping of dotted.field: values")
        zips = data.get("zip") or []
        link = data.get("link") or {}
        derive = data.get("derive") or {}
        study = data.get("study") or {}
        batch = data.get("batch") or {}
        desc = str(data.get("description", ""))
    else:
        base, base_src, name, axes_spec, zips, study, batch, desc = data, src, Path(path).stem, {}, [], {}, {}, ""
        base_text = text
        link, derive = {}, {}
        if "name" in base:
            name = str(base["name"])
    places = {"sweep": (src, text if is_sweep else None), "base": (base_src, base_text, base_prefix),
              "set": [str(k) for k in sets] if is_sweep else [], "axes": [str(k) for k in axes_spec],
              "set_cli": list(set_cli or []), "axes_cli": [e.split("=", 1)[0].strip() for e in axes_cli or []]}
    for expr in set_cli or []:
        k, v = parse_set(expr)
        base = set_dotted(base, k, v)
        base_text = None  # line numbers refer to the file, not the overridden mapping
    base = {**base, "name": base.get("name", name)}
    full = base_with_defaults(base, base_src, base_text, base_prefix)
    axes: list[Axis] = []
    for k, spec in axes_spec.items():
        axes.append(Axis(str(k), parse_axis_values(spec, f"{at('axes', k)}: axes.{k}", get_dotted(full, str(k)))))
    cli_names: set = set()
    for expr in axes_cli or []:
        if "=" not in expr:
            raise SweepError(f"--axis {expr!r}: expected dotted.field=values")
        k, spec = expr.split("=", 1)
        k = k.strip()
        if k in cli_names:
            raise SweepError(f"--axis {k}: given twice (one --axis per field; list every value in one)")
        cli_names.add(k)
        axes = [a for a in axes if a.name != k]
        axes.append(Axis(k, parse_axis_values(spec, f"--axis {k}", get_dotted(full, k))))
    if not isinstance(zips, list) or not all(isinstance(g, list) for g in zips):
        raise SweepError(f"{at('zip')}: zip must be a list of lists of axis names")
    zips = [list(map(str, g)) for g in zips] + [[s.strip() for s in z.split(",")] for z in (zip_cli or [])]
    names = [a.name for a in axes]
    if len(set(names)) != len(names):
        raise SweepError(f"{at('axes')}: axis {names[0]} given twice")
    seen = set()
    for g in zips:
        for n in g:
            if n not in names:
                raise SweepError(f"{at('zip')}: zip: {n} is not an axis{did_you_mean(n, names)}")
            if n in seen:
                raise SweepError(f"{at('zip')}: zip: {n} is in two zip groups")
            seen.add(n)
        lens = {len(next(a for a in axes if a.name == n)) for n in g}
        if len(lens) > 1:
            raise SweepError(f"{at('zip')}: zip: axes {', '.join(g)} have different lengths {sorted(lens)}")
    if study_cli:
        study = {**study, **study_cli}
    if study and not isinstance(study, dict):
        raise SweepError(f"{at('study')}: study must be a mapping")
    kind = study.get("kind") if study else None
    if kind not in (None, "convergence", "doa", "robustness", "grid"):
        raise SweepError(f"{at('study', 'kind')}: study.kind: {kind!r} is not convergence, doa, robustness or grid"
                         + did_you_mean(kind, ("convergence", "doa", "robustness", "grid")))
    for key in ("axis", "theta", "omega", "M", "m"):
        if study.get(key) is not None and study[key] not in names:
            raise SweepError(f"{at('study', key)}: study.{key}: {study[key]} is not an axis"
                             + did_you_mean(study[key], names))
    if kind == "convergence" and not study.get("axis"):
        raise SweepError(f"{at('study')}: study.axis: a convergence study names its axis")
    if kind == "doa" and not study.get("theta"):
        raise SweepError(f"{at('study')}: study.theta: a doa study names its θ0 axis")
    if not isinstance(link, dict) or not all(isinstance(v, str) for v in link.values()):
        raise SweepError(f"{at('link')}: link must map dotted.field: axis name")
    for tgt, axn in link.items():
        if axn not in names:
            raise SweepError(f"{at('link', tgt)}: link.{tgt}: {axn} is not an axis{did_you_mean(axn, names)}")
    from fricctl.sweep.derive import parse_derive

    exprs = parse_derive(derive, names, at)
    known = set(names) | set(link)
    for tgt, ex in exprs.items():
        for f in ex.fields:
            if f not in known and get_dotted(full, f) is None:
                raise SweepError(f"{ex.where}: {f} is not an axis, a linked or earlier derived field, nor a field "
                                 "of the base config")
        known.add(tgt)
    if study.get("metrics") is not None and (not isinstance(study["metrics"], list)
                                             or not all(isinstance(m, str) for m in study["metrics"])):
        raise SweepError(f"{at('study', 'metrics')}: study.metrics: expected a list of metric names")
    fit = study.get("fit")
    if fit is not None:
        ok = isinstance(fit, dict) and set(fit) <= {"min", "max"}
        try:
            ok = ok and all(not isinstance(v, bool) and float(v) == float(v) for v in fit.values())
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise SweepError(f"{at('study', 'fit')}: study.fit: expected {{min: number, max: number}} (either may be "
                             "left out)")
        study = {**study, "fit": {k: float(v) for k, v in fit.items()}}  # YAML 1.1 reads 1.0e4 as text
    ref = study.get("reference", "max") if study else "max"
    if isinstance(ref, dict):
        for k in ref:
            if k not in names:
                raise SweepError(f"{at('study', 'reference')}: study.reference: {k} is not an axis")
    elif ref not in ("max", "min"):
        raise SweepError(f"{at('study', 'reference')}: study.reference: expected max, min or a mapping axis: value")
    if not isinstance(batch, dict):
        raise SweepError(f"{at('batch')}: batch must be a mapping")
    unknown = set(batch) - set(BATCH_KEYS)
    if unknown:
        key = sorted(unknown)[0]
        allowed = BATCH_KEYS
        raise SweepError(f"{at('batch', key)}: batch.{key}: unknown key{did_you_mean(key, allowed)} ({', '.join(allowed)})")
    batch = dict(batch)
    for key in BATCH_KEYS:  # the command line's checks on --chunk, --rtol, ... (fricctl.sweep.options.check_options)
        if key in batch and batch[key] is not None:
            try:
                batch[key] = batch_value(key, batch[key])
            except ValueError as exc:
                raise SweepError(f"{at('batch', key)}: batch.{key}: {exc}") from None
    if batch.get("engine") is not None:
        from fricctl.sweep.engines import engine_choice

        engine_choice(batch["engine"], f"{at('batch', 'engine')}: batch.engine")
    try:  # the sweep's name is its default result file results/<name>.h5: the experiment config's rule
        check_name(name)
    except ValueError as exc:
        raise SweepError(f"{at('name')}: name: {exc}") from None
    sw = SweepDef(name=name, base=base, axes=axes, zip_groups=zips, study=dict(study), batch=dict(batch),
                  source=src, description=desc, link={str(k): v for k, v in link.items()}, places=places,
                  derive={k: str(ex.text) for k, ex in exprs.items()}, defaults=full)
    limit = max_points if max_points is not None else batch.get("max_points") or MAX_POINTS
    if not isinstance(limit, int) or isinstance(limit, bool) or limit < 1:
        raise SweepError(f"--max-points {limit!r}: must be a positive integer")
    n = math.prod(sw.shape) if sw.shape else 1
    if n > limit:
        raise SweepError(f"{at('axes')}: the grid has {n:.3g} points ({' x '.join(map(str, sw.shape))}), more than "
                         f"max_points = {limit}; use fewer values or raise batch.max_points / --max-points")
    return sw
