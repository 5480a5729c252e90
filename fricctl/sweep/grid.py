"""The resolved grid: every point's config set, validated, frozen and hashed before anything runs.

Every point is the base with its axis values set (:func:`fricctl.experiment.config.set_dotted`),
validated (:func:`fricctl.experiment.config.validate`; an error names the point and the field) and
frozen. A point's key is the SHA-256 of its resolved config (name and description excluded); the
grid's key hashes the axes and the ordered point keys. The code fingerprint hashes the sources that
turn a resolved config into a result, so a resumed sweep never mixes rows of different code.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
from array import array
from dataclasses import dataclass
from pathlib import Path

from fricctl.experiment.config import Config, set_dotted, validate
from fricctl.experiment.config.loading import _check_design
from fricctl.sweep.spec import SweepDef


def _ideal_rig() -> dict:
    from fricctl.experiment.config.rig import RigConfig

    return RigConfig().model_dump(mode="json")


_IDEAL_RIG = _ideal_rig()


def point_key(cfg) -> str:
    """SHA-256 (hex, 32 chars) of a resolved config, without name/description."""
    return _key_of_dump(cfg.model_dump(mode="json"))


def _key_of_dump(d: dict) -> str:
    """:func:`point_key` of a config's ``model_dump(mode="json")``."""
    return hashlib.sha256(_json(_key_dict(d)).encode()).hexdigest()[:32]


def _key_dict(d: dict) -> dict:
    """What a point's key hashes: the dump without name and description and without the default sections
    older files did not have (``d`` itself is not modified)."""
    d = {k: v for k, v in d.items() if k not in ("name", "description")}
    if d.get("rig") == _IDEAL_RIG:  # the ideal rig (the default) keeps the keys of files written before it
        d.pop("rig")
    if d.get("simulation", {}).get("roundoff_check") == "auto":  # the default keeps the keys of older files
        d["simulation"] = {k: v for k, v in d["simulation"].items() if k != "roundoff_check"}
    fr = d.get("plant", {}).get("friction")
    later = _later_friction_defaults()
    if isinstance(fr, dict) and any(fr.get(k, v) == v for k, v in later.items()):
        # a friction field added after the key format (GMS's, or a later model's) at its default keeps older keys
        d["plant"] = {**d["plant"], "friction": {k: v for k, v in fr.items() if later.get(k, _NO) != v}}
    return d


_NO = object()
#: the friction fields of the point-key format as first written; any field a model adds later is left out of
#: the key at its declared default (fricctl/physics/models/params.py), so adding a model keeps every stored key
_KEYED_FRICTION = frozenset({"model", "F_c", "F_s", "v_s", "F_v", "sigma0", "sigma1", "smooth_plant"})


@functools.lru_cache(maxsize=1)
def _later_friction_defaults() -> dict:
    """{field: its declared default as model_dump(mode="json") writes it} of the friction fields added later
    (GMS: elements 4, k [], alpha [], C 100.0)."""
    from fricctl.physics.models.params import PARAMS

    return {n: list(q.default) if isinstance(q.default, tuple) else q.default for n, q in PARAMS.items()
            if n not in _KEYED_FRICTION}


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
    dims = _resolver(sweep).dims
    vals = {}
    for d, j in zip(dims, _combo(dims, i)):
        for ax in d:
            vals[ax.name] = ax.values[j]
    return vals


def _combo(dims: list, i: int) -> tuple:
    """The index along each dimension of point i (C order)."""
    out = []
    for d in reversed(dims):
        n = len(d[0])
        out.append(i % n)
        i //= n
    return tuple(reversed(out))


def point_config(sweep: SweepDef, i: int):
    """Point i resolved: the base with its axis (and linked) values set, validated (ConfigError names it)."""
    return _resolver(sweep).config(i)


def _derived(sweep: SweepDef, items: list) -> list:
    """``items`` (field, value) of a point followed by its derived fields (``derive:``), each computed from
    the items, the earlier derived fields, else the base (after ``set``), else the defaults."""
    if not sweep.derive:
        return items
    from fricctl.sweep.derive import Expression
    from fricctl.sweep.spec import get_dotted

    exprs = _EXPRESSIONS.get(id(sweep))
    if exprs is None or exprs[0] is not sweep:
        if len(_EXPRESSIONS) > 16:
            _EXPRESSIONS.clear()
        exprs = _EXPRESSIONS[id(sweep)] = (sweep, [(t, Expression(x, f"{sweep.source}: derive.{t}"))
                                                   for t, x in sweep.derive.items()])
    known = dict(items)
    out = list(items)

    def lookup(name):
        if name in known:
            return known[name]
        v = get_dotted(sweep.base, name)
        return get_dotted(sweep.defaults, name) if v is None else v

    for tgt, ex in exprs[1]:
        known[tgt] = v = ex.evaluate(lookup)
        out.append((tgt, v))
    return out


_EXPRESSIONS: dict = {}


def _point_data(sweep: SweepDef, vals: dict) -> dict:
    """The raw mapping of a point: the base with its axis, linked and derived values set.

    Only the mappings on the set paths are copied (the others are the base's own, shared by every point:
    validation does not modify its input); a path through a non-mapping goes to
    :func:`~fricctl.experiment.config.set_dotted`, which names the problem."""
    items = _derived(sweep, list(vals.items()) + [(tgt, vals[axn]) for tgt, axn in sweep.link.items()])
    out = dict(sweep.base)
    fresh = {id(out)}  # the mappings copied for this point (set in place)
    for name, v in items:
        keys = name.split(".")
        cur = out
        for k in keys[:-1]:
            nxt = cur.get(k)
            if nxt is None or not isinstance(nxt, dict) or not k:
                return _point_data_dotted(sweep, vals)
            if id(nxt) not in fresh:
                nxt = dict(nxt)
                fresh.add(id(nxt))
                cur[k] = nxt
            cur = nxt
        if not keys[-1]:
            return _point_data_dotted(sweep, vals)
        cur[keys[-1]] = v
    return out


def _point_data_dotted(sweep: SweepDef, vals: dict) -> dict:
    """The raw mapping of a point through :func:`~fricctl.experiment.config.set_dotted` (paths through lists,
    e.g. ``compensator.1.gain``, and the error naming the axis)."""
    data = sweep.base
    for name, v in vals.items():
        data = set_dotted(data, name, v, what=f"{sweep.source}: axes.")
    for tgt, axn in sweep.link.items():
        data = set_dotted(data, tgt, vals[axn])
    for tgt, v in _derived(sweep, [(k, v) for k, v in vals.items()]
                           + [(t, vals[a]) for t, a in sweep.link.items()])[len(vals) + len(sweep.link):]:
        data = set_dotted(data, tgt, v)
    return data


#: Points of a grid validated in full (not through the template) to check the template against: the
#: first, the last and every CHECK_EVERY-th.
CHECK_EVERY = 997


class _Resolver:
    r"""Validates the points of one sweep, most of them against a template.

    The points of a sweep differ only on the fields its axes (and links) set. The first point is
    validated in full; for every other one, each mapping of the raw point that is off those paths is
    replaced by the already validated section of the first point (pydantic takes a validated model
    as it is), so only the sections on the paths are validated again, with every validator of the
    models on the path (their field and cross-section checks run on the point's own values). A
    point's key dumps only those sections again. Sections whose raw form a model's "before"
    validator rewrites from other sections (``rig``, whose preset sets plant defaults) are always
    validated in full.

    The template is checked against a full validation (config dump and key equal) on the first,
    the last and every :data:`CHECK_EVERY`-th point; a difference, or a point the template refuses,
    switches the sweep to full validation (an invalid point's error is the full validation's).
    """

    def __init__(self, sweep: SweepDef):
        self.sweep = sweep
        self.label = sweep.source
        self.paths: dict = {}
        for name in [ax.name for d in sweep.dims for ax in d] + list(sweep.link) + list(sweep.derive):
            node = self.paths  # a tree of the set paths: mapping → its keys on a path; None: set whole
            *inner, leaf = name.split(".")
            for k in inner:
                if k in node and node[k] is None:
                    break
                node = node.setdefault(k, {})
            else:
                node[leaf] = None
        self.template = None  # (first point's config, its json dump); False: validate every point in full
        self.texts = None  # the template's sections as the JSON text of its key
        self.names: dict = {}  # section name → its JSON text
        self.dims = sweep.dims  # computed once (SweepDef.dims builds the list on every access)
        self.n = math.prod(len(d[0]) for d in self.dims) if self.dims else 1

    def _full(self, i: int, data: dict):
        vals = point_values(self.sweep, i)
        label = ", ".join(f"{k}={v}" for k, v in vals.items())
        return validate(data, f"{self.sweep.source}: point {i} ({label})")

    def config(self, i: int):
        data = _point_data(self.sweep, point_values(self.sweep, i))
        if self.template is None:
            cfg = self._full(i, data)
            self.template = (cfg, cfg.model_dump(mode="json"))
            return cfg
        if self.template is False:
            return self._full(i, data)
        try:
            cfg = Config.model_validate(_substitute(data, self.template[0], self.paths))
            _check_design(cfg, self.label)
        except Exception:  # noqa: BLE001 - the full validation gives the point's error (or disagrees)
            cfg = None
        if cfg is None or i == self.n - 1 or i % CHECK_EVERY == 0:
            ref = self._full(i, data)
            if cfg is None or cfg.model_dump(mode="json") != ref.model_dump(mode="json") or \
                    self.key(cfg) != point_key(ref):
                self.template = False
            return ref
        return cfg

    def key(self, cfg) -> str:
        """:func:`point_key` of a config of this sweep: the JSON text of the sections off the paths is the
        template's (the same objects), the sections on them are dumped again."""
        if not self.template:
            return point_key(cfg)
        t_cfg, t_dump = self.template
        if self.texts is None:
            self.texts = {k: _json(v) for k, v in _key_dict(t_dump).items()}
        d = {}
        for k in t_dump:
            v = getattr(cfg, k, None)
            if k in self.paths or v is not getattr(t_cfg, k, None):
                d[k] = v.model_dump(mode="json") if hasattr(v, "model_dump") else _json_value(v, t_dump[k])
        kd = _key_dict({**t_dump, **d})
        texts = {k: self.texts[k] if k not in d and k in self.texts else _json(v) for k, v in kd.items()}
        # = json.dumps(kd, sort_keys=True, separators=(",", ":")), item by item (section names dumped once)
        names = self.names
        text = "{" + ",".join(f"{names[k] if k in names else names.setdefault(k, json.dumps(k))}:{texts[k]}"
                              for k in sorted(texts)) + "}"
        return hashlib.sha256(text.encode()).hexdigest()[:32]


def _json(v) -> str:
    return json.dumps(v, sort_keys=True, separators=(",", ":"))


def _json_value(v, like):
    """A top-level value dumped as ``model_dump(mode="json")`` dumps it (lists and tuples of models)."""
    if isinstance(v, (list, tuple)):
        return [x.model_dump(mode="json") if hasattr(x, "model_dump") else x for x in v]
    return v if not hasattr(like, "__len__") or isinstance(like, str) else like


def _substitute(raw: dict, model, paths: dict) -> dict:
    """``raw`` with each mapping off ``paths`` replaced by the validated section of ``model``."""
    out = dict(raw)
    for k, v in raw.items():
        sub = getattr(model, k, None)
        if not isinstance(v, dict) or not hasattr(sub, "model_dump") or k == "rig":
            continue
        if k in paths:
            if paths[k] is not None:
                out[k] = _substitute(v, sub, paths[k])
        else:
            out[k] = sub
    return out


_RESOLVERS: dict = {}


def _resolver(sweep: SweepDef) -> _Resolver:
    r = _RESOLVERS.get(id(sweep))
    if r is None or r.sweep is not sweep:
        if len(_RESOLVERS) > 16:
            _RESOLVERS.clear()
        r = _RESOLVERS[id(sweep)] = _Resolver(sweep)
    return r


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
    n = grid_size(sweep)
    keep = (n if only is None else len(only)) <= KEEP_CONFIGS
    keys = [""] * n
    kept = [None] * n if keep else None
    groups = array("i", [-1]) * n
    points = ResolvedPoints(sweep, only)
    for i, cfg, key, g in points:
        keys[i] = key
        groups[i] = g
        if keep:
            kept[i] = cfg
    return Grid(sweep, keys, kept, groups, points.batch_keys)


def grid_size(sweep: SweepDef) -> int:
    """Number of points of the grid (1 without axes)."""
    return math.prod(len(d[0]) for d in sweep.dims) if sweep.dims else 1


class ResolvedPoints:
    """The points of :func:`resolve` one at a time, in index order: ``(i, config, key, batch group)``;
    ``batch_keys`` grows as new groups appear (a point that cannot be batched has group −1). A sweep runs
    the chunks of the first points while the later ones are still being validated
    (:mod:`fricctl.sweep.pipeline`)."""

    def __init__(self, sweep: SweepDef, only=None):
        self.sweep = sweep
        self.idx = range(grid_size(sweep)) if only is None else only
        self.batch_keys: list = []

    def __iter__(self):
        from fricctl.errors import NotBatchable
        from fricctl.experiment.batching import batch_key

        bkeys: dict = {}
        res = _resolver(self.sweep)
        for i in self.idx:
            cfg = point_config(self.sweep, i)
            key = res.key(cfg)
            try:
                bk = batch_key(cfg)
                g = bkeys.get(bk)
                if g is None:
                    g = bkeys[bk] = len(bkeys)
                    self.batch_keys.append(bk)
            except NotBatchable:
                g = -1
            yield i, cfg, key, g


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
    files += [pkg / "analysis" / "metrics.py", pkg / "analysis" / "compiled.py", pkg / "analysis" / "spectrum.py"]
    h = hashlib.sha256()
    for p in files:
        h.update(p.relative_to(pkg).as_posix().encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]

