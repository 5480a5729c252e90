"""Loading result files for a report: runs into :class:`RunData`, sweeps into :class:`SweepData`.

Reading is defensive: a dataset that does not exist is skipped, never an error. A file that is not
a readable fricctl result raises :class:`~fricctl.errors.ResultFileError` when it was named
explicitly; inside a folder it is listed in :attr:`Collection.skipped` instead.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from fricctl.errors import ResultFileError
from fricctl.io.store import open_result, read_attrs

_FIG_RE = re.compile(r"^(fig\d+)", re.IGNORECASE)


@dataclass
class RunData:
    """Everything the report needs from one run file (loaded into memory, file closed)."""

    path: Path
    name: str
    group: str
    attrs: dict
    config: dict
    controller: dict
    metrics: dict
    solver: dict
    t: np.ndarray
    x: np.ndarray
    state_names: list
    u: np.ndarray
    friction: np.ndarray
    aad: dict | None = None  # {"attrs": {}, "metrics": {}, "datasets": {name: array}}
    roundoff: dict | None = None  # /roundoff attrs: the round-off check (fricctl.experiment.roundoff)

    # -- descriptors ---------------------------------------------------------------------
    def cfg(self, *keys, default=None):
        """Nested config lookup, ``cfg("plant", "friction", "model")``."""
        cur = self.config
        for k in keys:
            if not isinstance(cur, dict) or k not in cur:
                return default
            cur = cur[k]
        return cur

    @property
    def friction_model(self) -> str:
        """Friction model of the plant (truth)."""
        return str(self.cfg("plant", "friction", "model", default="?"))

    @property
    def controller_kind(self) -> str:
        """``lqr``, ``noc``, ``open_loop`` or ``none``."""
        return str(self.controller.get("kind", self.cfg("controller", "kind", default="?")))

    @property
    def order(self):
        """Controller order (1 for LQR, the power-series order for NOC)."""
        o = self.controller.get("order", self.cfg("controller", "order"))
        if o is None:
            return 1 if self.controller_kind == "lqr" else ""
        return int(o)

    @property
    def design_model(self) -> str:
        """Design model kind: ``nominal``, ``viscous`` or ``augmented``."""
        return str(self.controller.get("design_model", self.cfg("controller", "design", "model", default="")))

    @property
    def smoothing(self) -> str:
        """Smoothing label of the design model, e.g. ``sigmoid(a=100)`` or ``exact``."""
        s = self.controller.get("smoothing")
        if s is not None:
            return str(s)
        sm = self.cfg("controller", "design", "smoothing", default=None)
        if not isinstance(sm, dict) or self.design_model != "augmented":
            return "exact" if self.controller_kind in ("lqr", "noc") else ""
        parts = []
        if sm.get("sign", "exact") != "exact":
            parts.append(f"{sm['sign']}(a={sm.get('a')})")
        if sm.get("abs", "exact") != "exact":
            parts.append(f"sqrt(eps={sm.get('eps')})")
        return ", ".join(parts) or "exact"

    @property
    def sign_smoothing(self) -> str:
        """``sigmoid``, ``dirac`` or ``exact`` (the design model's sign approximation)."""
        sm = self.cfg("controller", "design", "smoothing", "sign", default=None)
        if sm:
            return str(sm)
        s = self.smoothing
        for key in ("sigmoid", "dirac"):
            if key in s:
                return key
        return "exact"

    @property
    def compensator(self) -> str:
        """``none``, ``aad (<source>)``, another kind, or a stack ``a + b``."""
        comp = self.cfg("compensator", default=None)
        items = comp if isinstance(comp, list) else [comp if isinstance(comp, dict) else {}]
        names = []
        for c in items:
            kind = str(c.get("kind", "none"))
            if kind == "aad" and c.get("source"):
                kind = f"aad ({c['source']})"
            names.append(kind)
        names = [n for n in names if n != "none"] or ["none"]
        return " + ".join(names)

    @property
    def rig(self) -> str:
        """``ideal`` (files written before the rig section included), or the preset with the sample rate
        (``quanser_ip02, 500 Hz``; ``continuous`` when not sampled)."""
        preset = str(self.cfg("rig", "preset", default="ideal"))
        rate = self.cfg("rig", "sampling", "rate_hz", default=None)
        if rate is None:
            return preset if preset == "ideal" else f"{preset}, continuous"
        return f"{preset}, {float(rate):g} Hz"

    @property
    def theta0(self):
        """Initial pole angle (rad)."""
        th = self.cfg("plant", "initial", "theta")
        if th is None and self.x.size and "theta" in self.state_names:
            th = float(self.x[0, self.state_names.index("theta")])
        return th

    @property
    def p_ref(self) -> float:
        """Position reference of the metrics (m)."""
        return float(self.cfg("metrics", "p_ref", default=0.0) or 0.0)

    @property
    def roundoff_flagged(self) -> set:
        """Tail metric keys the round-off check found set by round-off (empty: not flagged or not checked)."""
        from fricctl.experiment.roundoff import flagged_keys

        return flagged_keys(self.roundoff)

    def state(self, name: str) -> np.ndarray | None:
        """Time series of one state (``p``, ``theta``, ``v``, ``omega``, ``z``) or None."""
        if name in self.state_names and self.x.ndim == 2:
            return self.x[:, self.state_names.index(name)]
        return None

    def label(self) -> str:
        """Legend label: what the run is (controller, friction, design, compensator), not its file name."""
        if self.cfg("plant", "kind") == "block":
            return f"block, {_model_label(self.friction_model)} friction"
        ctrl = self.controller_kind.upper()
        if self.controller_kind == "noc":
            ctrl += f"{self.order}"
        bits = [ctrl, f"{_model_label(self.friction_model)} friction"]
        if self.design_model == "augmented":
            bits.append(f"augmented design, {self.smoothing}")
        if self.compensator.startswith("aad"):
            bits.append("+ AAD")
        return ", ".join(bits)


def _model_label(name: str) -> str:
    """How a friction model reads in a legend: its declared ``label`` ("LuGre"; "no" friction), else the name."""
    import fricctl.physics.models.registry as models

    m = models.MODELS.get(models.canonical(name))
    return m.label if m is not None else name


def legend_labels(runs) -> list:
    """:meth:`RunData.label` of each run, made distinct by θ0 and then by a number where they coincide."""
    labels = [r.label() for r in runs]
    for i, r in enumerate(runs):
        if labels.count(labels[i]) > 1 and r.theta0 is not None:
            labels[i] = f"{labels[i]}, θ0 = {float(r.theta0):.4g} rad"
    return [f"{lab} ({labels[:i].count(lab) + 1})" if labels.count(lab) > 1 else lab for i, lab in enumerate(labels)]


@dataclass
class SweepData:
    """One sweep file: its attrs and its table of points (a pandas DataFrame)."""

    path: Path
    name: str
    attrs: dict
    table: object  # pandas.DataFrame
    sweep_kind: str
    rig: str = "ideal"  # rig preset of the sweep's stored base config (``ideal`` when it has no rig section)


@dataclass
class Collection:
    """Runs and sweeps read for one report, plus files that were skipped (path, reason)."""

    runs: list = field(default_factory=list)
    sweeps: list = field(default_factory=list)
    skipped: list = field(default_factory=list)
    fits: list = field(default_factory=list)  # (path, FIT.yaml mapping) of `fricctl identify`


def figure_group(*names: str) -> str:
    """``figN`` prefix of the first name that has one, else ``runs``."""
    for n in names:
        m = _FIG_RE.match(n or "")
        if m:
            return m.group(1).lower()
    return "runs"


def decode(v):
    """HDF5 bytes (or an array of them) as str."""
    if isinstance(v, bytes):
        return v.decode()
    if isinstance(v, np.ndarray) and v.dtype.kind in "OS":
        return [x.decode() if isinstance(x, bytes) else x for x in v.tolist()]
    return v


def _read_group_datasets(g, prefix="") -> dict:
    import h5py

    out = {}
    for k, v in g.items():
        if isinstance(v, h5py.Dataset):
            try:
                out[prefix + k] = v[()]
            except (OSError, ValueError):
                continue
        elif isinstance(v, h5py.Group) and k != "metrics":
            out.update(_read_group_datasets(v, prefix + k + "/"))
    return out


def _ds(f, path, default=None):
    try:
        return f[path][()] if path in f else default
    except (OSError, ValueError, KeyError):
        return default


def load_run(f, path: Path) -> RunData:
    """Read a run file opened with :func:`fricctl.io.store.open_result`."""
    attrs = read_attrs(f)
    name = str(attrs.get("name") or path.stem)
    text = decode(_ds(f, "config", b""))
    try:
        config = yaml.safe_load(text) if text else {}
    except yaml.YAMLError:
        config = {}
    config = config if isinstance(config, dict) else {}
    if "timeseries" not in f or "time" not in f["timeseries"]:
        raise ResultFileError(f"{path}: run file has no /timeseries/time (truncated or foreign layout)")
    t = np.asarray(_ds(f, "timeseries/time", np.zeros(0)), dtype=float)
    x = np.asarray(_ds(f, "timeseries/state", np.zeros((0, 0))), dtype=float)
    if x.ndim != 2 or x.shape[0] != t.shape[0] or (t.size and x.shape[1] < 2):
        raise ResultFileError(f"{path}: /timeseries/state is unreadable or does not match /timeseries/time "
                              "(damaged or truncated file)")
    names = decode(f["timeseries/state"].attrs.get("names", [])) if "timeseries/state" in f else []
    names = list(names) if names is not None else []
    if not names and x.ndim == 2:
        names = ["p", "theta", "v", "omega", "z"][: x.shape[1]]
    u = np.asarray(_ds(f, "timeseries/u", np.zeros(0)), dtype=float)
    fr = np.asarray(_ds(f, "timeseries/friction", np.zeros(0)), dtype=float)
    ctrl = read_attrs(f["controller"]) if "controller" in f else {}
    ctrl = {k: decode(v) for k, v in ctrl.items()}
    metrics = read_attrs(f["metrics"]) if "metrics" in f else {}
    solver = read_attrs(f["solver"]) if "solver" in f else {}
    aad = None
    if "aad" in f:
        g = f["aad"]
        aad = {
            "attrs": {k: decode(v) for k, v in read_attrs(g).items()},
            "metrics": read_attrs(g["metrics"]) if "metrics" in g else {},
            "datasets": _read_group_datasets(g),
        }
        for k, v in aad["metrics"].items():
            metrics.setdefault(k, v)
    roundoff = {k: decode(v) for k, v in read_attrs(f["roundoff"]).items()} if "roundoff" in f else None
    group = figure_group(path.stem, name)
    return RunData(path=path, name=name, group=group, attrs=attrs, config=config, controller=ctrl,
                   metrics=metrics, solver=solver, t=t, x=x, state_names=names, u=u, friction=fr, aad=aad,
                   roundoff=roundoff)


def load_sweep(f, path: Path) -> SweepData:
    """Read a sweep file; uses ``fricctl.sweep.load_table`` when that module exists."""
    attrs = {k: decode(v) for k, v in read_attrs(f).items()}
    rig = _sweep_rig(f)
    table = None
    try:
        from fricctl.sweep import load_table  # written by another module; optional
    except ImportError:
        load_table = None
    if load_table is not None:
        f.close()
        try:
            table = load_table(path)
        except ResultFileError:
            raise
        except Exception as exc:  # noqa: BLE001 - a broken sweep must not kill the report
            raise ResultFileError(f"{path}: cannot read sweep table ({type(exc).__name__}: {exc})") from None
    else:
        table = _fallback_sweep_table(f)
    if table is None:
        raise ResultFileError(f"{path}: sweep file has no readable table")
    kind = str(attrs.get("sweep_kind") or attrs.get("study") or attrs.get("sweep_type") or _guess_sweep_kind(table))
    name = str(attrs.get("name") or path.stem)
    return SweepData(path=path, name=name, attrs=attrs, table=table, sweep_kind=kind, rig=rig)


def _sweep_rig(f) -> str:
    """``rig.preset`` of the base config stored in a sweep file (``/config``), ``ideal`` if absent or unreadable."""
    try:
        text = decode(f["config"][()]) if "config" in f else ""
        cfg = yaml.safe_load(text) if text else {}
    except (OSError, ValueError, KeyError, yaml.YAMLError):
        return "ideal"
    rig = cfg.get("rig") if isinstance(cfg, dict) else None
    return str(rig.get("preset") or "ideal") if isinstance(rig, dict) else "ideal"


def _fallback_sweep_table(f):
    """Without fricctl.sweep: a /table group of equal-length 1-D datasets → DataFrame."""
    import pandas as pd

    for gname in ("table", "points", "results"):
        if gname in f:
            g = f[gname]
            cols = {}
            for k, v in g.items():
                try:
                    arr = v[()]
                except (OSError, ValueError, AttributeError):
                    continue
                if getattr(arr, "ndim", 0) == 1:
                    cols[k] = [x.decode() if isinstance(x, bytes) else x for x in arr.tolist()]
            if cols and len({len(c) for c in cols.values()}) == 1:
                return pd.DataFrame(cols)
    return None


def _guess_sweep_kind(table) -> str:
    cols = {c.lower() for c in getattr(table, "columns", [])}
    if {"theta0", "omega0"} & cols or any("theta0" in c for c in cols):
        return "doa"
    if any(c in cols for c in ("m_scale", "mass_scale", "cart_mass_scale", "pole_mass_scale")):
        return "robustness"
    return "convergence"


def collect(paths, strict: bool = True) -> Collection:
    """Read files and folders (recursively ``*.h5``/``*.hdf5``) of runs and sweeps.

    Parameters
    ----------
    paths : iterable of path-like
        Result files or folders of result files.
    strict : bool
        Named files that cannot be read raise :class:`ResultFileError`; files found inside a
        folder are skipped (and listed) instead.

    Returns
    -------
    Collection
    """
    col = Collection()
    seen = set()
    for p in paths:
        p = Path(p)
        if p.is_dir():
            files = sorted(q for q in p.rglob("*") if q.is_file() and (q.suffix.lower() in (".h5", ".hdf5")
                                                                   or q.name.endswith(".fit.yaml")))
            if not files:
                col.skipped.append((p, "folder holds no .h5 result files"))
            for q in files:
                _collect_one(q, col, seen, strict=False)
        else:
            _collect_one(p, col, seen, strict=strict)
    return col


def _collect_fit(path: Path, col: Collection, strict: bool) -> None:
    """A FIT.yaml of ``fricctl identify`` (a mapping with ``plant.friction`` and ``fit``)."""
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
        ok = isinstance(doc, dict) and isinstance(doc.get("fit"), dict) and "friction" in (doc.get("plant") or {})
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        doc, ok = None, False
        why = f"{path}: unreadable FIT file ({type(exc).__name__})"
    else:
        why = f"{path}: not a FIT file of `fricctl identify` (no plant.friction and fit sections)"
    if ok:
        col.fits.append((path, doc))
    elif strict:
        raise ResultFileError(why)
    else:
        col.skipped.append((path, why))


def _collect_one(path: Path, col: Collection, seen: set, strict: bool) -> None:
    key = path.resolve()
    if key in seen:
        return
    seen.add(key)
    if path.suffix.lower() in (".yaml", ".yml"):
        _collect_fit(path, col, strict)
        return
    try:
        f = open_result(path, expect=None, probe=True)
        try:
            kind = decode(f.attrs.get("kind", "run"))
            if kind == "sweep":
                col.sweeps.append(load_sweep(f, path))
            elif kind == "run":
                col.runs.append(load_run(f, path))
            else:
                raise ResultFileError(f"{path}: result kind {kind!r} is not a run or a sweep")
        except (KeyError, OSError, ValueError, TypeError, RuntimeError) as exc:  # RuntimeError: h5py on damaged B-trees
            raise ResultFileError(f"{path}: unreadable result ({type(exc).__name__}: {exc})") from None
        finally:
            try:
                f.close()
            except Exception:  # noqa: BLE001
                pass
    except ResultFileError as exc:
        if strict:
            raise
        col.skipped.append((path, str(exc)))
