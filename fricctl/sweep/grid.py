"""The resolved grid: every point's config set, validated, frozen and hashed before anything runs.

Every point is the base with its axis values set (:func:`fricctl.experiment.config.set_dotted`),
validated (:func:`fricctl.experiment.config.validate`; an error names the point and the field) and
frozen. A point's key is the SHA-256 of its resolved config (name and description excluded); the
grid's key hashes the axes and the ordered point keys. The code fingerprint hashes the sources that
turn a resolved config into a result, so a resumed sweep never mixes rows of different code.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path

from fricctl.experiment.config import set_dotted, validate
from fricctl.sweep.spec import SweepDef


def _ideal_rig() -> dict:
    from fricctl.experiment.config.rig import RigConfig

    return RigConfig().model_dump(mode="json")


_IDEAL_RIG = _ideal_rig()


def point_key(cfg) -> str:
    """SHA-256 (hex, 32 chars) of a resolved config, without name/description."""
    d = cfg.model_dump(mode="json")
    d.pop("name", None)
    d.pop("description", None)
    if d.get("rig") == _IDEAL_RIG:  # the ideal rig (the default) keeps the keys of files written before it
        d.pop("rig")
    if d.get("simulation", {}).get("roundoff_check") == "auto":  # the default keeps the keys of older files
        d["simulation"].pop("roundoff_check")
    return hashlib.sha256(json.dumps(d, sort_keys=True, separators=(",", ":")).encode()).hexdigest()[:32]


#: Grids up to this size keep their validated configs in memory (about 5 kB a point); larger ones
#: re-resolve a point when it runs (in the worker that runs it), so memory stays bounded.
KEEP_CONFIGS = 20_000


class _Lazy:
    """A read-only sequence whose item i is ``fn(i)``."""

    def __init__(self, n: int, fn):
        self.n, self.fn = n, fn

    def __len__(self):
        return self.n

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self.fn(j) for j in range(*i.indices(self.n))]
        if not -self.n <= i < self.n:
            raise IndexError(i)
        return self.fn(i % self.n)

    def __iter__(self):
        return (self.fn(i) for i in range(self.n))


def point_values(sweep: SweepDef, i: int) -> dict:
    """Axis name → value of point i (C order over the grid's dimensions)."""
    vals = {}
    for d, j in zip(sweep.dims, _combo(sweep, i)):
        for ax in d:
            vals[ax.name] = ax.values[j]
    return vals


def _combo(sweep: SweepDef, i: int) -> tuple:
    sizes = [len(d[0]) for d in sweep.dims]
    out = []
    for n in reversed(sizes):
        out.append(i % n)
        i //= n
    return tuple(reversed(out))


def point_config(sweep: SweepDef, i: int):
    """Point i resolved: the base with its axis (and linked) values set, validated (ConfigError names it)."""
    vals = point_values(sweep, i)
    data = sweep.base
    for name, v in vals.items():
        data = set_dotted(data, name, v, what=f"{sweep.source}: axes.")
    for tgt, axn in sweep.link.items():
        data = set_dotted(data, tgt, vals[axn])
    label = ", ".join(f"{k}={v}" for k, v in vals.items())
    return validate(data, f"{sweep.source}: point {i} ({label})")


@dataclass
class Grid:
    """The frozen grid: a key per point, in C order over ``shape``; values and configs on demand.

    ``configs[i]`` is the validated config of point i (kept in memory for grids up to
    :data:`KEEP_CONFIGS` points, else resolved again when asked for); ``values[i]`` its axis values.
    """

    sweep: SweepDef
    keys: list[str]
    kept: list | None = None  # the validated configs, when the grid is small enough to keep them
    #: per point, the index in ``batch_keys`` of its :func:`fricctl.experiment.batching.batch_key`
    #: (−1: cannot be batched; ``None``: not computed)
    groups: list | None = None
    batch_keys: list | None = None

    @property
    def n(self) -> int:
        return len(self.keys)

    @property
    def values(self):
        return _Lazy(self.n, lambda i: point_values(self.sweep, i))

    @property
    def configs(self):
        if self.kept is not None:
            return self.kept
        return _Lazy(self.n, lambda i: point_config(self.sweep, i))

    @property
    def key(self) -> str:
        h = hashlib.sha256()
        h.update(json.dumps([[a.name, a.values] for a in self.sweep.axes], default=str).encode())
        for k in self.keys:
            h.update(k.encode())
        return h.hexdigest()[:32]


def resolve(sweep: SweepDef, only=None) -> Grid:
    """Every point set, validated and hashed before anything runs (ConfigError names the point).

    Configs are kept for grids up to :data:`KEEP_CONFIGS` points. ``only`` (indices) resolves those
    points alone (``keys`` of the others are ``""``; their configs kept up to :data:`KEEP_CONFIGS` of
    them): a resumed sweep whose file already holds every key validates only the points still to run.
    """
    from array import array

    from fricctl.errors import NotBatchable
    from fricctl.experiment.batching import batch_key

    n = math.prod(len(d[0]) for d in sweep.dims) if sweep.dims else 1
    idx = range(n) if only is None else only
    keep = (n if only is None else len(only)) <= KEEP_CONFIGS
    keys = [""] * n if only is not None else []
    kept = [None] * n if keep else None
    groups = array("i", [-1]) * n
    bkeys: dict = {}
    for i in idx:
        cfg = point_config(sweep, i)
        if only is None:
            keys.append(point_key(cfg))
        else:
            keys[i] = point_key(cfg)
        if keep:
            kept[i] = cfg
        try:
            groups[i] = bkeys.setdefault(batch_key(cfg), len(bkeys))
        except NotBatchable:
            pass
    return Grid(sweep, keys, kept, groups, list(bkeys))


def definition_key(sweep: SweepDef) -> str:
    """Hash of what the point keys are computed from: the definition (axes, base, link, …), the config
    models' sources (their defaults fill every point) and the fricctl version. Equal keys: a result
    file's stored point keys are what :func:`resolve` would compute, so a resume need not re-resolve."""
    from fricctl.version import __version__

    pkg = Path(__file__).resolve().parent.parent
    h = hashlib.sha256(__version__.encode())
    h.update(json.dumps(sweep.to_mapping(), sort_keys=True, default=str).encode())
    for p in sorted((pkg / "experiment").rglob("*.py")):
        if p.name.startswith("config") or "config" in p.relative_to(pkg).parts:
            h.update(p.read_bytes())
    return h.hexdigest()[:32]


def code_fingerprint() -> str:
    """Hash of the sources that turn a resolved config into a result (physics, design, control, sim,
    metrics, the experiment protocol). The config models are left out on purpose: their defaults are part of
    each point's resolved config, hence of the point key, and their messages do not change results
    (``experiment/config.py``, or an ``experiment/config/`` package)."""
    pkg = Path(__file__).resolve().parent.parent
    files = sorted(p for d in ("physics", "design", "control", "sim", "experiment") for p in (pkg / d).rglob("*.py")
                   if not p.name.startswith("config") and "config" not in p.relative_to(pkg).parts)
    files.append(pkg / "analysis" / "metrics.py")
    h = hashlib.sha256()
    for p in files:
        h.update(p.relative_to(pkg).as_posix().encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]

