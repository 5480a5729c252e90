"""Comparison reports: summary tables, figures, Markdown and self-contained HTML.

``build_report(paths, out_dir)`` reads run and sweep result files (files or folders of them),
and writes into ``out_dir``::

    summary.csv, summary.md          one row per run (description + docs/physics.md § Metrics metrics)
    claims.csv                       the seed's claims with verdict and deciding number
    figures/<name>.png, .svg         every figure in both formats
    report.md                        tables + figures (relative links to figures/)
    report.html                      self-contained: figures embedded as base64 PNG, inline CSS,
                                     no external resources

Figures
-------
* ``<group>_timeseries``: cart position p(t) and pole angle θ(t), overlaying the runs of a group
  (a group is the ``figN`` prefix of a run's file or run name, e.g. ``fig3_lugre`` → ``fig3``;
  runs without such a prefix form the group ``runs``).
* ``<group>_error_energy``: energy of the error signal E(t) = ∫₀ᵗ (p_ref − p)² dt (seed Fig. 1b).
* ``<run>_aad``: for runs with an ``/aad`` group, whatever of these exists: true and estimated
  disturbance (seed Fig. 4), spectrum with the picked frequencies, the adapted parameters θ(t),
  and amplitude/phase estimates.
* sweeps (root attr ``kind="sweep"``): metric vs swept parameter on a log axis with the
  unsmoothed limit; robustness heat maps over the (M, m) scales; domain-of-attraction maps over
  (θ0, ω0), one panel per controller.

Reading is defensive: a dataset that does not exist is skipped, never an error. A file that is
not a readable fricctl result raises :class:`fricctl.io.store.ResultFileError` (one line, exit 2)
when it was named explicitly; inside a folder it is listed as skipped in the report.
"""

from __future__ import annotations

import base64
import csv
import datetime as _dt
import html
import io
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from fricctl import __version__
from fricctl.io.store import ResultFileError, open_result, read_attrs

# --------------------------------------------------------------------------------------------
# table columns
# --------------------------------------------------------------------------------------------

#: Descriptive columns of the summary table (key, header).
DESCRIPTION_COLUMNS = [
    ("run", "run"),
    ("group", "group"),
    ("friction", "friction model"),
    ("controller", "controller"),
    ("order", "order"),
    ("design_model", "design model"),
    ("smoothing", "smoothing"),
    ("compensator", "compensator"),
    ("theta0", "θ0 [rad]"),
]

#: Metric columns (docs/physics.md § Metrics), (key, header, format).
METRIC_COLUMNS = [
    ("status", "status", "{}"),
    ("stabilized", "stabilized", "{}"),
    ("converged", "converged", "{}"),
    ("ise_position", "∫(p_ref−p)² dt [m² s]", "{:.4g}"),
    ("ise_angle", "∫θ² dt [rad² s]", "{:.4g}"),
    ("cost", "cost J", "{:.4g}"),
    ("control_energy", "∫u² dt [N² s]", "{:.4g}"),
    ("steady_state_error", "steady-state error [m]", "{:.3g}"),
    ("lc_amplitude", "limit cycle p [m]", "{:.3g}"),
    ("lc_amplitude_theta", "limit cycle θ [rad]", "{:.3g}"),
    ("lc_frequency_hz", "limit-cycle freq [Hz]", "{:.3g}"),
]

#: Short metric headers for the terminal table.
TERMINAL_HEADERS = {
    "status": "status", "stabilized": "stab", "converged": "conv", "ise_position": "ISE_p[m²s]",
    "ise_angle": "ISE_θ[rad²s]", "cost": "J", "control_energy": "∫u²[N²s]", "steady_state_error": "sse[m]",
    "lc_amplitude": "lc_p[m]", "lc_amplitude_theta": "lc_θ[rad]", "lc_frequency_hz": "f_lc[Hz]",
    "before_lc_amplitude": "lc_p before", "after_lc_amplitude": "lc_p after", "lc_amplitude_reduction": "lc before/after",
    "before_ise_position": "ISE_p before", "after_ise_position": "ISE_p after",
}

#: Every column key of the summary table, in order.
SUMMARY_COLUMNS = [k for k, _ in DESCRIPTION_COLUMNS] + [k for k, _, _ in METRIC_COLUMNS]

_FIG_RE = re.compile(r"^(fig\d+)", re.IGNORECASE)


# --------------------------------------------------------------------------------------------
# data loaded from result files
# --------------------------------------------------------------------------------------------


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
        """``none`` or ``aad (<source>)``."""
        kind = str(self.cfg("compensator", "kind", default="none"))
        if kind == "aad":
            src = self.cfg("compensator", "source", default=None)
            return f"aad ({src})" if src else "aad"
        return kind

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

    def state(self, name: str) -> np.ndarray | None:
        """Time series of one state (``p``, ``theta``, ``v``, ``omega``, ``z``) or None."""
        if name in self.state_names and self.x.ndim == 2:
            return self.x[:, self.state_names.index(name)]
        return None

    def label(self) -> str:
        """Legend label: run name with controller, friction, design and compensator."""
        ctrl = self.controller_kind.upper()
        if self.controller_kind == "noc":
            ctrl += f"{self.order}"
        bits = [ctrl, self.friction_model]
        if self.design_model == "augmented":
            bits.append(f"aug. {self.smoothing}")
        if self.compensator.startswith("aad"):
            bits.append("+AAD")
        return f"{self.name} ({', '.join(bits)})"

    def row(self) -> dict:
        """One summary-table row (raw values) keyed by :data:`SUMMARY_COLUMNS` (+ extra metrics)."""
        out = {
            "run": self.name, "group": self.group, "friction": self.friction_model,
            "controller": self.controller_kind, "order": self.order, "design_model": self.design_model,
            "smoothing": self.smoothing, "compensator": self.compensator, "theta0": self.theta0,
        }
        for k, _, _ in METRIC_COLUMNS:
            out[k] = self.metrics.get(k, "")
        for k in extra_metric_keys([self]):
            out[k] = self.metrics.get(k, "")
        return out


@dataclass
class SweepData:
    """One sweep file: its attrs and its table of points (a pandas DataFrame)."""

    path: Path
    name: str
    attrs: dict
    table: object  # pandas.DataFrame
    sweep_kind: str


@dataclass
class Collection:
    """Runs and sweeps read for one report, plus files that were skipped (path, reason)."""

    runs: list = field(default_factory=list)
    sweeps: list = field(default_factory=list)
    skipped: list = field(default_factory=list)


#: Compensator metrics shown as extra columns when any run has them (all stay in the run files).
EXTRA_METRIC_KEYS = ["before_lc_amplitude", "after_lc_amplitude", "lc_amplitude_reduction", "before_ise_position",
                     "after_ise_position"]


def extra_metric_keys(runs) -> list:
    """Those of :data:`EXTRA_METRIC_KEYS` present in any run, in that order."""
    have = set()
    for r in runs:
        have.update(k for k, v in r.metrics.items() if isinstance(v, (int, float, np.number)))
    return [k for k in EXTRA_METRIC_KEYS if k in have]


def figure_group(*names: str) -> str:
    """``figN`` prefix of the first name that has one, else ``runs``."""
    for n in names:
        m = _FIG_RE.match(n or "")
        if m:
            return m.group(1).lower()
    return "runs"


def _decode(v):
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
    text = _decode(_ds(f, "config", b""))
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
    names = _decode(f["timeseries/state"].attrs.get("names", [])) if "timeseries/state" in f else []
    names = list(names) if names is not None else []
    if not names and x.ndim == 2:
        names = ["p", "theta", "v", "omega", "z"][: x.shape[1]]
    u = np.asarray(_ds(f, "timeseries/u", np.zeros(0)), dtype=float)
    fr = np.asarray(_ds(f, "timeseries/friction", np.zeros(0)), dtype=float)
    ctrl = read_attrs(f["controller"]) if "controller" in f else {}
    ctrl = {k: _decode(v) for k, v in ctrl.items()}
    metrics = read_attrs(f["metrics"]) if "metrics" in f else {}
    solver = read_attrs(f["solver"]) if "solver" in f else {}
    aad = None
    if "aad" in f:
        g = f["aad"]
        aad = {
            "attrs": {k: _decode(v) for k, v in read_attrs(g).items()},
            "metrics": read_attrs(g["metrics"]) if "metrics" in g else {},
            "datasets": _read_group_datasets(g),
        }
        for k, v in aad["metrics"].items():
            metrics.setdefault(k, v)
    group = figure_group(path.stem, name)
    return RunData(path=path, name=name, group=group, attrs=attrs, config=config, controller=ctrl,
                   metrics=metrics, solver=solver, t=t, x=x, state_names=names, u=u, friction=fr, aad=aad)


def load_sweep(f, path: Path) -> SweepData:
    """Read a sweep file; uses ``fricctl.sweep.load_table`` when that module exists."""
    attrs = {k: _decode(v) for k, v in read_attrs(f).items()}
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
    return SweepData(path=path, name=name, attrs=attrs, table=table, sweep_kind=kind)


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
            files = sorted(q for q in p.rglob("*") if q.is_file() and q.suffix.lower() in (".h5", ".hdf5"))
            if not files:
                col.skipped.append((p, "folder holds no .h5 result files"))
            for q in files:
                _collect_one(q, col, seen, strict=False)
        else:
            _collect_one(p, col, seen, strict=strict)
    return col


def _collect_one(path: Path, col: Collection, seen: set, strict: bool) -> None:
    key = path.resolve()
    if key in seen:
        return
    seen.add(key)
    try:
        f = open_result(path, expect=None)
        try:
            kind = _decode(f.attrs.get("kind", "run"))
            if kind == "sweep":
                col.sweeps.append(load_sweep(f, path))
            elif kind == "run":
                col.runs.append(load_run(f, path))
            else:
                raise ResultFileError(f"{path}: result kind {kind!r} is not a run or a sweep")
        except (KeyError, OSError, ValueError, TypeError) as exc:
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


# --------------------------------------------------------------------------------------------
# formatting
# --------------------------------------------------------------------------------------------


def fmt(v, spec: str = "{:.4g}") -> str:
    """Format a table cell: numbers with ``spec``, booleans as yes/no, missing as ``–``."""
    if v is None or (isinstance(v, str) and v == ""):
        return "–"
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)) and spec == "{:.4g}":
        return str(int(v))
    if isinstance(v, (float, np.floating)) and not math.isfinite(float(v)):
        return str(float(v))
    try:
        return spec.format(v)
    except (ValueError, TypeError):
        return str(v)


def summary_rows(runs) -> tuple[list, list, list]:
    """(keys, headers, formatted rows) of the summary table."""
    extra = extra_metric_keys(runs)
    keys = SUMMARY_COLUMNS + extra
    headers = [h for _, h in DESCRIPTION_COLUMNS] + [h for _, h, _ in METRIC_COLUMNS] + extra
    specs = ["{}"] * len(DESCRIPTION_COLUMNS) + [s for _, _, s in METRIC_COLUMNS] + ["{:.3g}"] * len(extra)
    specs[[k for k, _ in DESCRIPTION_COLUMNS].index("theta0")] = "{:.4g}"
    rows = []
    for r in runs:
        d = r.row()
        rows.append([fmt(d.get(k, ""), s) for k, s in zip(keys, specs)])
    return keys, headers, rows


def write_csv(path: Path, keys: list, runs) -> None:
    """Summary table as CSV (raw values, full precision) with the file of each run."""
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(keys + ["file"])
        for r in runs:
            d = r.row()
            w.writerow([_csv_cell(d.get(k, "")) for k in keys] + [str(r.path)])


def _csv_cell(v):
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v))
    if isinstance(v, np.generic):
        return v.item()
    return v


def md_table(headers, rows) -> str:
    """A GitHub-flavoured Markdown table."""
    def esc(s):
        return str(s).replace("|", "\\|").replace("\n", " ")

    lines = ["| " + " | ".join(esc(h) for h in headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    lines += ["| " + " | ".join(esc(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def html_table(headers, rows) -> str:
    """An HTML table (cells escaped)."""
    out = ["<table>", "<thead><tr>" + "".join(f"<th>{html.escape(str(h))}</th>" for h in headers) + "</tr></thead>",
           "<tbody>"]
    for row in rows:
        out.append("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>")
    out.append("</tbody></table>")
    return "\n".join(out)


def text_table(headers, rows, max_width: int = 28) -> str:
    """Plain fixed-width table for the terminal."""
    def cut(s):
        s = str(s)
        return s if len(s) <= max_width else s[: max_width - 1] + "…"

    hs = [cut(h) for h in headers]
    rs = [[cut(c) for c in row] for row in rows]
    w = [max([len(h)] + [len(r[i]) for r in rs]) for i, h in enumerate(hs)]
    line = "  ".join(h.ljust(w[i]) for i, h in enumerate(hs))
    out = [line, "  ".join("-" * x for x in w)]
    out += ["  ".join(c.ljust(w[i]) for i, c in enumerate(r)) for r in rs]
    return "\n".join(out)


# --------------------------------------------------------------------------------------------
# figures
# --------------------------------------------------------------------------------------------


@dataclass
class FigureOut:
    """A written figure: base name, PNG and SVG paths, caption, PNG bytes (for the HTML)."""

    name: str
    png: Path
    svg: Path
    caption: str
    png_bytes: bytes = field(default=b"", repr=False)


def _new_figure(nrows=1, ncols=1, size=(8.0, 4.0), **kw):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, axes


def _save(fig, fig_dir: Path, name: str, caption: str) -> FigureOut:
    fig_dir.mkdir(parents=True, exist_ok=True)
    png, svg = fig_dir / f"{name}.png", fig_dir / f"{name}.svg"
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, metadata={"Software": None})
    data = buf.getvalue()
    png.write_bytes(data)
    fig.savefig(svg, format="svg", metadata={"Date": None})
    return FigureOut(name=name, png=png, svg=svg, caption=caption, png_bytes=data)


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_") or "fig"


#: time series are drawn with at most this many samples (every k-th sample; the files keep all)
PLOT_MAX_SAMPLES = 6000


def _th(t, y, n: int = PLOT_MAX_SAMPLES):
    """Every k-th sample of (t, y) so that at most about ``n`` are drawn; the last sample is kept."""
    t, y = np.asarray(t), np.asarray(y)
    if t.size <= n:
        return t, y
    k = int(math.ceil(t.size / n))
    idx = np.r_[np.arange(0, t.size, k), t.size - 1] if (t.size - 1) % k else np.arange(0, t.size, k)
    return t[idx], y[idx]


def _cum_trapz(y, t):
    if t.size < 2:
        return np.zeros_like(t)
    inc = 0.5 * (y[1:] + y[:-1]) * np.diff(t)
    return np.concatenate([[0.0], np.cumsum(inc)])


def plot_timeseries(group: str, runs, fig_dir: Path, title: str | None = None,
                    caption: str | None = None) -> FigureOut | None:
    """Cart position and pole angle vs time, overlaying ``runs``."""
    runs = [r for r in runs if r.t.size and r.state("p") is not None]
    if not runs:
        return None
    has_theta = any(r.state("theta") is not None for r in runs)
    fig, ax = _new_figure(2 if has_theta else 1, 1, size=(8.5, 6.0 if has_theta else 3.5), sharex=True)
    for r in runs:
        ax[0, 0].plot(*_th(r.t, r.state("p")), lw=1.2, label=r.label())
        if has_theta and r.state("theta") is not None:
            ax[1, 0].plot(*_th(r.t, r.state("theta")), lw=1.2, label=r.label())
    ax[0, 0].set_ylabel("cart position p [m]")
    ax[0, 0].set_title(title or (f"{group}: cart position" + (" and pole angle" if has_theta else "")))
    if has_theta:
        ax[1, 0].set_ylabel("pole angle θ [rad]")
    ax[-1, 0].set_xlabel("time t [s]")
    for a in ax[:, 0]:
        a.grid(True, alpha=0.3)
        a.axhline(0.0, color="k", lw=0.5)
    ax[0, 0].legend(fontsize=7, loc="best")
    names = ", ".join(r.name for r in runs)
    cap = caption or (f"Group {group}: cart position p(t) and pole angle θ(t) of {names}. "
                      "Initial angle θ0 per run in the summary table.")
    return _save(fig, fig_dir, f"{_safe(group)}_timeseries", cap)


def plot_error_energy(group: str, runs, fig_dir: Path) -> FigureOut | None:
    """Cumulative energy of the position error ∫₀ᵗ (p_ref − p)² dt (seed Fig. 1b)."""
    runs = [r for r in runs if r.t.size > 1 and r.state("p") is not None]
    if not runs:
        return None
    fig, ax = _new_figure(1, 1, size=(8.0, 3.8))
    a = ax[0, 0]
    for r in runs:
        e = r.p_ref - r.state("p")
        a.plot(*_th(r.t, _cum_trapz(e**2, r.t)), lw=1.3, label=r.label())
    a.set_xlabel("time t [s]")
    a.set_ylabel("∫₀ᵗ (p_ref − p)² dt [m² s]")
    a.set_title(f"{group}: energy of the error signal")
    a.grid(True, alpha=0.3)
    a.legend(fontsize=7, loc="best")
    cap = (f"Group {group}: energy of the error signal E(t) = ∫₀ᵗ (p_ref − p)² dt (seed Fig. 1b); "
           "the end value is the ise_position column of the summary table.")
    return _save(fig, fig_dir, f"{_safe(group)}_error_energy", cap)


def _find(ds: dict, patterns, ndim=None):
    """First dataset whose (last path component of the) name matches one of ``patterns``."""
    for pat in patterns:
        rx = re.compile(pat, re.IGNORECASE)
        for k, v in ds.items():
            leaf = k.split("/")[-1]
            if rx.fullmatch(leaf) or rx.fullmatch(k):
                arr = np.asarray(v)
                if arr.dtype.kind not in "fiub" or arr.size == 0:
                    continue
                if ndim is not None and arr.ndim not in ((ndim,) if isinstance(ndim, int) else ndim):
                    continue
                return k, arr.astype(float)
    return None, None


def _get(ds: dict, names, ndim=None):
    """First dataset of ``names`` (exact), then by regex fullmatch; numeric arrays only."""
    for n in names:
        if n in ds:
            arr = np.asarray(ds[n])
            if arr.dtype.kind in "fiub" and arr.size and (ndim is None or arr.ndim in np.atleast_1d(ndim)):
                return arr.astype(float)
    _, arr = _find(ds, names, ndim=tuple(np.atleast_1d(ndim)) if ndim is not None else None)
    return arr


def plot_aad(run: RunData, fig_dir: Path) -> FigureOut | None:
    """AAD compensator panels from the run's ``/aad`` group (whatever exists).

    Panels, each only if its datasets exist: cart position without (identification run) and with
    AAD; true, observed and estimated disturbance (seed Fig. 4); spectrum of the identification
    signal with the picked frequencies; adapted parameters θ(t); amplitude and phase estimates.
    """
    if not run.aad:
        return None
    ds = run.aad["datasets"]
    attrs = run.aad["attrs"]
    tt = _get(ds, ["time", "t", "times"], 1)
    if tt is None and run.t.size:
        tt = run.t

    def on_t(a, t=tt):
        return a if a is not None and t is not None and a.ndim >= 1 and a.shape[0] == t.size else None

    panels = []
    id_t, id_p = _get(ds, ["id_time", "id_t"], 1), _get(ds, ["id_p", "id_position"], 1)
    if id_t is not None and id_p is not None and id_t.size == id_p.size and run.state("p") is not None:
        panels.append("position")
    d_true = on_t(_get(ds, ["d_true", "true_disturbance", "disturbance_true"], 1))
    d_hat = on_t(_get(ds, ["d_hat", "d_est", "d_estimate", "estimated_disturbance"], 1))
    d_obs = on_t(_get(ds, ["d_observer", "d_obs", "observer"], 1))
    if any(x is not None for x in (d_true, d_hat, d_obs)):
        panels.append("disturbance")
    sf = _get(ds, ["spectrum_freqs", "spectrum_freq", "spectrum_frequencies", "spectrum_hz", "fft_freqs"], 1)
    sa = _get(ds, ["spectrum_magnitude", "spectrum", "spectrum_amplitude", "fft_magnitude", "psd"], 1)
    picked = _get(ds, ["frequencies_hz", "identified_frequencies_hz", "picked_frequencies_hz"], (0, 1))
    if picked is None:
        om = _get(ds, ["omegas", "omega"], (0, 1))
        picked = om / (2 * np.pi) if om is not None else None
    if picked is None and "identified_frequencies_hz" in attrs:
        try:
            picked = np.atleast_1d(np.asarray(attrs["identified_frequencies_hz"], dtype=float))
        except (TypeError, ValueError):
            picked = None
    picked = np.atleast_1d(picked) if picked is not None and np.size(picked) else None
    if sf is not None and sa is not None and sf.size == sa.size:
        panels.append("spectrum")
    theta = on_t(_get(ds, ["theta", "theta_t", "alpha"], 2))
    bias = on_t(_get(ds, ["bias", "theta_bias", "bias_estimate"], 1))
    if theta is not None and theta.shape[1]:
        panels.append("theta")
    amps = on_t(_get(ds, ["amplitude", "amplitudes", "A"], 2))
    phases = on_t(_get(ds, ["phase", "phases", "phi"], 2))
    if amps is None and theta is not None and theta.shape[1] % 2 == 0 and theta.shape[1]:
        amps, phases = np.hypot(theta[:, 0::2], theta[:, 1::2]), np.arctan2(theta[:, 1::2], theta[:, 0::2])
    if amps is not None and amps.shape[1]:
        panels.append("amplitude")
        if phases is not None and phases.shape == amps.shape:
            panels.append("phase")
    if not panels:
        return None
    fig, ax = _new_figure(len(panels), 1, size=(8.5, 2.6 * len(panels) + 0.6))
    for i, kind in enumerate(panels):
        a = ax[i, 0]
        if kind == "position":
            a.plot(*_th(id_t, id_p), lw=1.0, color="0.5", label="without AAD (identification run)")
            a.plot(*_th(run.t, run.state("p")), lw=1.1, color="C0", label="with AAD")
            a.set_xlabel("time t [s]")
            a.set_ylabel("cart position p [m]")
            a.set_title(f"{run.name}: cart position without and with AAD (seed Fig. 5)")
        elif kind == "disturbance":
            if d_true is not None:
                a.plot(*_th(tt, d_true), lw=1.0, color="k", label="true disturbance d = F − F_design (simulator)")
            if d_obs is not None:
                a.plot(*_th(tt, d_obs), lw=0.9, color="C2", alpha=0.8, label="observer output r (low-passed d)")
            if d_hat is not None:
                a.plot(*_th(tt, d_hat), lw=1.1, ls="--", color="C3", label="AAD estimate d̂ = θᵀψ")
            a.set_xlabel("time t [s]")
            a.set_ylabel("disturbance force [N]")
            a.set_title("true and estimated disturbance (seed Fig. 4)")
        elif kind == "spectrum":
            mag = np.abs(sa)
            top = float(mag.max()) if mag.size else 1.0
            a.semilogy(sf, np.maximum(mag, 1e-6 * top), lw=1.0, label="|spectrum| of the identification signal")
            if picked is not None:
                for j, fj in enumerate(picked):
                    a.axvline(fj, color=f"C{(j + 1) % 10}", ls=":", lw=1.5, label=f"picked: {fj:.3g} Hz")
                hi = max(3.0 * float(np.max(picked)), 2.0)
                a.set_xlim(0, min(hi, float(sf.max())))
            a.set_ylim(max(1e-5 * top, float(mag[mag > 0].min()) if np.any(mag > 0) else 1e-5 * top) * 0.5, top * 2)
            a.set_xlabel("frequency f [Hz]")
            a.set_ylabel("magnitude [N (a.u.)]")
            a.set_title("offline identification: spectrum and picked frequencies")
        elif kind == "theta":
            for j in range(theta.shape[1]):
                a.plot(*_th(tt, theta[:, j]), lw=1.0, label=f"α_{j // 2 + 1},{1 + j % 2}")
            if bias is not None:
                a.plot(*_th(tt, bias), lw=1.0, color="k", ls="--", label="bias (constant regressor)")
            a.set_xlabel("time t [s]")
            a.set_ylabel("adapted parameter [N]")
            a.set_title("adapted parameters θ(t) = [α_11, α_12, α_21, …]")
        elif kind == "amplitude":
            for j in range(amps.shape[1]):
                fl = f" ({picked[j]:.3g} Hz)" if picked is not None and j < picked.size else ""
                a.plot(*_th(tt, amps[:, j]), lw=1.1, color=f"C{j}", label=f"A_{j + 1}{fl}")
            a.set_xlabel("time t [s]")
            a.set_ylabel("amplitude A_j [N]")
            a.set_title("amplitude estimates A_j = √(α_j1² + α_j2²)")
        elif kind == "phase":
            for j in range(phases.shape[1]):
                fl = f" ({picked[j]:.3g} Hz)" if picked is not None and j < picked.size else ""
                a.plot(*_th(tt, phases[:, j]), ".", ms=1.2, color=f"C{j}", label=f"φ_{j + 1}{fl}")
            a.set_xlabel("time t [s]")
            a.set_ylabel("phase φ_j [rad]")
            a.set_ylim(-np.pi * 1.05, np.pi * 1.05)
            a.set_title("phase estimates φ_j = atan2(α_j2, α_j1)")
        a.grid(True, alpha=0.3)
        a.legend(fontsize=7, loc="upper right")
    desc = {"position": "cart position without (identification run) and with AAD (seed Fig. 5)",
            "disturbance": "true, observed and estimated disturbance (seed Fig. 4)",
            "spectrum": "spectrum of the identification signal with the picked frequencies",
            "theta": "adapted parameters θ(t)", "amplitude": "amplitude estimates", "phase": "phase estimates"}
    src = attrs.get("source")
    cap = (f"Run {run.name}: adaptive anti-disturbance compensator" + (f" (source: {src})" if src else "")
           + " — " + "; ".join(desc[p] for p in panels) + ".")
    return _save(fig, fig_dir, f"{_safe(run.name)}_aad", cap)


def claim_figures(runs, fig_dir: Path) -> list:
    """Side-by-side runs that a claim compares across figure groups (claims (b) and (e))."""
    from fricctl.analysis.claims import comparison_runs

    out = []
    for key, title, rs in comparison_runs(runs):
        cap = f"Claim ({key[0]}): {title} — the runs the verdict compares ({', '.join(r.name for r in rs)})."
        f = plot_timeseries(f"claim_{key}", rs, fig_dir, title=title, caption=cap)
        if f:
            out.append(f)
    return out


# -- sweeps -----------------------------------------------------------------------------------

_METRIC_PREF = ["lc_amplitude", "ise_position", "cost", "lc_amplitude_theta", "steady_state_error"]


def _numeric_cols(df):
    import pandas as pd

    return [c for c in df.columns if pd.api.types.is_numeric_dtype(df[c]) and not pd.api.types.is_bool_dtype(df[c])]


def _pick_col(df, candidates):
    """First candidate that is a column: exact names first, then case-insensitive."""
    cols = [str(c) for c in df.columns]
    for c in candidates:
        if c in cols:
            return c
    for c in candidates:
        hits = [x for x in cols if x.lower() == c.lower()]
        if len(hits) == 1:
            return hits[0]
    return None


def _label_cols(df, attrs: dict | None = None, exclude=()):
    """Columns describing which series a row belongs to (non-numeric sweep axes, controller, …)."""
    out = []
    names = list(_decode((attrs or {}).get("axis_names", [])) or [])
    for n in names:
        c = _pick_col(df, [str(n)])
        if c is not None and c not in exclude and not _is_num(df[c]) and df[c].nunique() > 1:
            out.append(c)
    if out:
        return out
    cands = ["controller", "controller_kind", "smoothing", "sign", "series", "label", "design", "variant", "model"]
    return [c for c in (_pick_col(df, [x]) for x in cands)
            if c is not None and c not in exclude and df[c].nunique() > 1]


def _is_num(col) -> bool:
    import pandas as pd

    return bool(pd.api.types.is_numeric_dtype(col) or pd.api.types.is_bool_dtype(col))


def _series_label(key, cols) -> str:
    key = key if isinstance(key, tuple) else (key,)
    return ", ".join(f"{'.'.join(c.split('.')[-2:])}={k}" for c, k in zip(cols, key))


def sweep_incomplete(sw: SweepData) -> str:
    """'' for a complete sweep, else e.g. ``incomplete: 11201 of 20402 points`` (attrs complete/n_done)."""
    c = sw.attrs.get("complete")
    if c is None or bool(c):
        return ""
    return f"incomplete: {sw.attrs.get('n_done', '?')} of {sw.attrs.get('n_points', '?')} points"


def plot_sweep(sw: SweepData, fig_dir: Path) -> list:
    """Figures for one sweep, dispatched on its kind (convergence, robustness, doa)."""
    kind = sw.sweep_kind.lower()
    df = sw.table
    if df is None or len(df) == 0 or len(_valid_rows(df)) == 0:
        return []
    if "doa" in kind or "domain" in kind or "attraction" in kind:
        out = [f for f in [plot_doa(sw, fig_dir)] if f]
    elif "robust" in kind or "mass" in kind:
        out = [f for f in [plot_robustness(sw, fig_dir)] if f]
    else:
        out = [f for f in [plot_convergence(sw, fig_dir)] if f]
    inc = sweep_incomplete(sw)
    for f in out:
        if inc:
            f.caption = f"[{inc.upper()}: points not yet run are left out] " + f.caption
    return out


def _param_col(sw: SweepData):
    df = sw.table
    for key in ("parameter", "param", "swept", "sweep_parameter"):
        v = sw.attrs.get(key)
        if isinstance(v, str):
            c = _pick_col(df, [v, v.split(".")[-1]])
            if c is not None:
                return c
    c = _pick_col(df, ["value", "a", "eps", "epsilon", "param_value", "parameter_value"])
    if c is not None:
        return c
    nc = _numeric_cols(df)
    return nc[0] if nc else None


def _metric_cols(df, exclude):
    nc = [c for c in _numeric_cols(df) if c not in exclude]
    pref = [c for c in _METRIC_PREF if c in nc]
    return pref or nc[:1]


_MK, _LS = ("o", "s", "^", "v"), ("-", "--", ":", "-.")  # series stay visible where they coincide


def plot_convergence(sw: SweepData, fig_dir: Path) -> FigureOut | None:
    """Metrics vs the swept smoothing parameter (log axes), with the limit they converge to.

    Top: ``lc_amplitude`` and ``ise_position`` per series; the dashed line is the unsmoothed limit
    when the sweep stores one (attrs ``limit_<metric>``, or a row with the parameter at ±inf/0),
    else the study's reference point (sharpest design, ``reference_value``). Points that did not
    finish stabilised are drawn as red crosses at the bottom, not as values. Bottom (when the sweep
    has it): ``dev_p`` = max_t |p(t) − p_ref(t)| against the reference trajectory.
    """
    df = _valid_rows(sw.table)
    pc = _param_col(sw)
    if pc is None or len(df) == 0:
        return None
    vals = df[pc].astype(float)
    is_limit = ~np.isfinite(vals) | (vals <= 0)
    lim_rows, pts = df[is_limit], df[~is_limit].sort_values(pc)
    metrics = [m for m in ("lc_amplitude", "ise_position") if m in pts.columns] or _metric_cols(pts, {pc})[:1]
    has_dev = "dev_p" in pts.columns and np.isfinite(pts["dev_p"].astype(float)).any()
    if not metrics or pts.empty:
        return None
    try:
        study = json.loads(sw.attrs.get("study", "{}")) if isinstance(sw.attrs.get("study"), str) else {}
    except (TypeError, ValueError):
        study = {}
    ref_val = None
    for g in (study.get("groups") or {}).values():
        if isinstance(g, dict) and _num_or_none(g.get("reference_value")) is not None:
            ref_val = _num_or_none(g.get("reference_value"))
    st = _pick_col(pts, ["stabilized"])
    series = _label_cols(pts, sw.attrs, exclude={pc})
    groups = list(pts.groupby(series)) if series else [("", pts)]
    npan = len(metrics) + (1 if has_dev else 0)
    fig, ax = _new_figure(npan, 1, size=(7.8, 2.9 * npan + 0.6), sharex=True)
    for i, m in enumerate(metrics):
        a = ax[i, 0]
        for j, (key, sub) in enumerate(groups):
            lab = _series_label(key, series) if series else m
            ok = sub[st].astype(bool).values if st is not None else np.ones(len(sub), bool)
            x, y = sub[pc].astype(float).values, sub[m].astype(float).values
            good = ok & np.isfinite(y)
            a.plot(x[good], y[good], marker=_MK[j % 4], ls=_LS[j % 4], ms=5 - j % 4, lw=1.2, color=f"C{j}",
                   label=lab)
            lim = None
            for k in (f"limit_{m}", f"unsmoothed_{m}", f"{m}_limit"):
                if k in sw.attrs:
                    lim, how = _num_or_none(sw.attrs[k]), "unsmoothed limit"
            if lim is None and not lim_rows.empty and m in lim_rows:
                lim, how = float(lim_rows[m].astype(float).iloc[0]), "unsmoothed limit"
            if lim is None and ref_val is not None:
                r = sub[np.isclose(sub[pc].astype(float), float(ref_val))]
                if len(r):
                    lim, how = float(r[m].astype(float).iloc[0]), f"reference {pc.split('.')[-1]}={ref_val:.3g}"
            if lim is not None and math.isfinite(lim):
                a.axhline(lim, color=f"C{j}", ls="--", lw=0.9, alpha=0.8, label=f"dashed: {how}" if j == 0 else None)
            if (~ok).any():
                a.scatter(x[~ok], np.full((~ok).sum(), 0.04), marker="x", color="C3", s=40, zorder=5,
                          transform=a.get_xaxis_transform(), label="not stabilised" if j == 0 else None)
        yv = pts[m].astype(float)
        if (yv > 0).all() and yv.max() / max(yv.min(), 1e-300) > 50:
            a.set_yscale("log")
        a.set_xscale("log")
        xall = pts[pc].astype(float).values
        a.set_xlim(xall.min() / 1.6, xall.max() * 1.6)
        a.set_ylabel(_metric_label(m))
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=7, loc="best")
    if has_dev:
        a = ax[-1, 0]
        for j, (key, sub) in enumerate(groups):
            x, y = sub[pc].astype(float).values, sub["dev_p"].astype(float).values
            good = np.isfinite(y) & (y > 0)
            a.loglog(x[good], y[good], marker=_MK[j % 4], ls=_LS[j % 4], ms=5 - j % 4, lw=1.1, color=f"C{j}",
                     label=_series_label(key, series) if series else "dev_p")
        a.set_ylabel("max_t |p − p_ref(t)| [m]")
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=7, loc="best")
        a.set_title("deviation of p(t) from the reference trajectory", fontsize=9)
    short = pc.split(".")[-1]
    ax[-1, 0].set_xlabel(f"{pc} (log scale)")
    ax[0, 0].set_title(f"sweep {sw.name}: convergence in {short}")
    direction = ""
    if short == "a" and "dirac" in sw.name.lower():
        direction = " (Dirac/erf: sharper as a → 0)"
    elif short == "a":
        direction = " (sigmoid: sharper as a → ∞; Dirac: sharper as a → 0)"
    elif "eps" in short.lower():
        direction = " (|v| ≈ sqrt(v²+ε) is exact as ε → 0)"
    cap = (f"Sweep {sw.name}: {', '.join(metrics)} vs {pc}{direction}; dashed: the unsmoothed limit where stored, "
           "else the reference (sharpest) point; red crosses: not stabilised"
           + ("; bottom: deviation from the reference trajectory." if has_dev else "."))
    return _save(fig, fig_dir, f"{_safe(sw.name)}_convergence", cap)


def _num_or_none(v):
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _metric_label(m: str) -> str:
    for k, h, _ in METRIC_COLUMNS:
        if k == m:
            return h
    return m


def plot_robustness(sw: SweepData, fig_dir: Path) -> FigureOut | None:
    """Heat map of a metric over the (M scale, m scale) grid, one panel per controller/compensator."""
    df = _valid_rows(sw.table)
    cx = _pick_col(df, ["cart_mass_scale", "M_scale", "scale_M"])
    cy = _pick_col(df, ["pole_mass_scale", "m_scale", "scale_m"])
    if cx is None or cy is None or cx == cy:
        nc = _numeric_cols(df)
        if len(nc) < 3:
            return None
        cx, cy = nc[0], nc[1]
    metrics = [m for m in ("lc_amplitude", "ise_position", "cost") if m in df.columns] or _metric_cols(df, {cx, cy})
    stab = _pick_col(df, ["stabilized", "stable"])
    series = _label_cols(df, sw.attrs, exclude={cx, cy})
    groups = list(df.groupby(series)) if series else [("", df)]
    m = metrics[0]
    ok_all = df[stab].astype(bool) if stab is not None else np.ones(len(df), bool)
    vals = df[m].astype(float)[ok_all]
    vmin, vmax = (float(vals.min()), float(vals.max())) if len(vals) else (0.0, 1.0)
    ncol = min(len(groups), 2 if len(groups) == 4 else 3)
    nrow = int(math.ceil(len(groups) / ncol))
    fig, ax = _new_figure(nrow, ncol, size=(4.6 * ncol + 0.8, 3.9 * nrow + 0.3), sharex=True, sharey=True)
    im = None
    for j, (key, sub) in enumerate(groups):
        a = ax[j // ncol, j % ncol]
        sub = sub.copy()
        if stab is not None:
            sub.loc[~sub[stab].astype(bool), m] = np.nan  # unstabilised cells: no value, red cross
        piv = sub.pivot_table(index=cy, columns=cx, values=m, aggfunc="mean", dropna=False)
        xs, ys = piv.columns.values.astype(float), piv.index.values.astype(float)
        im = a.pcolormesh(xs, ys, piv.values.astype(float), shading="nearest", cmap="viridis", vmin=vmin, vmax=vmax)
        if piv.size <= 144:
            for iy, yv in enumerate(ys):
                for ix, xv in enumerate(xs):
                    val = piv.values[iy, ix]
                    if np.isfinite(val):
                        light = (val - vmin) / (vmax - vmin) > 0.6 if vmax > vmin else False
                        a.text(xv, yv, f"{val:.2g}", ha="center", va="center", fontsize=7, color="k" if light else "w")
        if stab is not None:
            bad = sub[~sub[stab].astype(bool)]
            if len(bad):
                a.plot(bad[cx].astype(float), bad[cy].astype(float), "rx", ms=8, mew=2, label="not stabilised")
                a.legend(fontsize=7, loc="upper right")
        a.set_xlabel("cart mass M: truth / design [–]")
        a.set_ylabel("pole mass m: truth / design [–]")
        a.set_title(_series_label(key, series) if series else sw.name, fontsize=9)
    for j in range(len(groups), nrow * ncol):
        ax[j // ncol, j % ncol].set_visible(False)
    if im is not None:
        fig.colorbar(im, ax=ax.ravel().tolist(), label=_metric_label(m))
    fig.suptitle(f"robustness: {sw.name}", fontsize=10)
    cap = (f"Robustness sweep {sw.name}: {m} over the (M, m) scale grid of the true plant relative to the "
           "design model (common colour scale); red crosses: not stabilised.")
    return _save(fig, fig_dir, f"{_safe(sw.name)}_robustness", cap)


def _valid_rows(df):
    """Drop points that have not run (status pending/error) from a sweep table."""
    st = _pick_col(df, ["status"])
    if st is None:
        return df
    bad = df[st].astype(str).isin(["pending", "error", "design_error", "failed"])
    return df[~bad]


def plot_doa(sw: SweepData, fig_dir: Path) -> FigureOut | None:
    """Domain-of-attraction maps over (θ0, ω0), one panel per controller/series.

    A full rectangular grid is drawn as cells (green stabilised, red not); scattered points as
    markers.
    """
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    df = _valid_rows(sw.table)
    cx = _pick_col(df, ["theta0", "theta_0", "initial_theta", "plant.initial.theta", "theta"])
    cy = _pick_col(df, ["omega0", "omega_0", "initial_omega", "plant.initial.omega", "omega"])
    st = _pick_col(df, ["stabilized", "stable", "converged"])
    if cx is None or st is None or len(df) == 0:
        return None
    series = _label_cols(df, sw.attrs, exclude={cx, cy})
    groups = list(df.groupby(series)) if series else [("", df)]
    ncol = min(len(groups), 2 if len(groups) == 4 else 3)
    nrow = int(math.ceil(len(groups) / ncol))
    fig, ax = _new_figure(nrow, ncol, size=(4.3 * ncol + 0.6, 3.6 * nrow + 0.9), sharex=True, sharey=True)
    cmap = ListedColormap(["#d62728", "#2ca02c"])
    for j, (key, sub) in enumerate(groups):
        a = ax[j // ncol, j % ncol]
        ok = sub[st].astype(bool).values
        xs = sub[cx].astype(float).values
        ys = sub[cy].astype(float).values if cy is not None else np.zeros(len(sub))
        ux, uy = np.unique(xs), np.unique(ys)
        if cy is not None and ux.size * uy.size == len(sub) and ux.size > 1 and uy.size > 1:
            grid = np.full((uy.size, ux.size), np.nan)
            grid[np.searchsorted(uy, ys), np.searchsorted(ux, xs)] = ok.astype(float)
            a.pcolormesh(ux, uy, grid, shading="nearest", cmap=cmap, vmin=0, vmax=1)
        else:
            a.scatter(xs[ok], ys[ok], s=24, marker="s", color="#2ca02c")
            a.scatter(xs[~ok], ys[~ok], s=24, marker="x", color="#d62728")
        a.set_xlabel("initial pole angle θ0 [rad]")
        a.set_ylabel("initial angular velocity ω0 [rad/s]")
        lab = key if isinstance(key, str) else ", ".join(map(str, key if isinstance(key, tuple) else [key]))
        frac = float(ok.mean()) if ok.size else 0.0
        a.set_title(f"{lab or sw.name}: {frac:.0%} of {ok.size} stabilised", fontsize=9)
        a.grid(True, alpha=0.3)
    for j in range(len(groups), nrow * ncol):
        ax[j // ncol, j % ncol].set_visible(False)
    fig.legend(handles=[Patch(color="#2ca02c", label="stabilised"), Patch(color="#d62728", label="not stabilised")],
               loc="outside lower center", ncols=2, fontsize=8)
    ctrl = _pick_col(df, ["controller"])
    extra = f", controller {df[ctrl].iloc[0]}" if ctrl is not None and df[ctrl].nunique() == 1 else ""
    fig.suptitle(f"domain of attraction: {sw.name}{extra}", fontsize=10)
    cap = (f"Domain of attraction ({sw.name}{extra}): initial states (θ0, ω0) from which the loop is "
           "stabilised (green) or not (red); panel titles give the stabilised fraction of the grid.")
    return _save(fig, fig_dir, f"{_safe(sw.name)}_doa", cap)


# --------------------------------------------------------------------------------------------
# report assembly
# --------------------------------------------------------------------------------------------


@dataclass
class Report:
    """What :func:`build_report` wrote."""

    out_dir: Path
    collection: Collection
    figures: list
    claims: list
    summary_headers: list
    summary_rows: list
    files: dict  # role -> Path


def _groups(runs) -> dict:
    out: dict = {}
    for r in runs:
        out.setdefault(r.group, []).append(r)
    # big catch-all groups stay readable: at most 8 curves per figure
    final = {}
    for g, rs in out.items():
        if len(rs) <= 8:
            final[g] = rs
        else:
            for i in range(0, len(rs), 8):
                final[f"{g}_{i // 8 + 1}"] = rs[i: i + 8]
    return dict(sorted(final.items()))


def build_report(paths, out_dir, *, title: str = "fricctl report", notes: list | None = None,
                 failures: list | None = None, strict: bool = True, collection: Collection | None = None,
                 echo=None) -> Report:
    """Read results and write tables, figures, ``report.md`` and ``report.html`` into ``out_dir``.

    Parameters
    ----------
    paths : list of path-like
        Run/sweep files or folders.
    out_dir : path-like
        Output folder (created).
    title : str
        Report title.
    notes : list of str, optional
        Extra paragraphs for the opening section (e.g. from ``fricctl reproduce``).
    failures : list of (str, str), optional
        Configs that failed to run: (config path, one-line reason).
    strict : bool
        Raise :class:`ResultFileError` for a named file that cannot be read.
    collection : Collection, optional
        Already loaded results (skips reading ``paths``).
    echo : callable, optional
        Receives the terminal output (tables); default: nothing printed.

    Returns
    -------
    Report
    """
    from fricctl.analysis.claims import evaluate_claims

    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ResultFileError(f"{out_dir}: output path exists and is not a folder")
    col = collection if collection is not None else collect(paths, strict=strict)
    out_dir.mkdir(parents=True, exist_ok=True)
    fig_dir = out_dir / "figures"
    runs = col.runs
    keys, headers, rows = summary_rows(runs)
    write_csv(out_dir / "summary.csv", keys, runs)
    (out_dir / "summary.md").write_text(md_table(headers, rows) + "\n", encoding="utf-8")

    claims = evaluate_claims(runs, col.sweeps, failed=[str(c) for c, _ in (failures or [])])
    claim_headers = ["claim", "seed statement", "verdict", "deciding numbers", "criterion"]
    claim_rows = [[c.key, c.statement, c.verdict, c.evidence, c.criterion] for c in claims]
    with open(out_dir / "claims.csv", "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(claim_headers)
        w.writerows(claim_rows)

    figures: list = []
    for g, rs in _groups(runs).items():
        for fn in (plot_timeseries, plot_error_energy):
            f = fn(g, rs, fig_dir)
            if f:
                figures.append(f)
    figures.extend(claim_figures(runs, fig_dir))
    for r in runs:
        f = plot_aad(r, fig_dir)
        if f:
            figures.append(f)
    for sw in col.sweeps:
        try:
            figures.extend(plot_sweep(sw, fig_dir))
        except (KeyError, ValueError, TypeError, IndexError) as exc:
            col.skipped.append((sw.path, f"sweep figure failed ({type(exc).__name__}: {exc})"))

    blocks = _blocks(title, col, claims, claim_headers, claim_rows, headers, rows, figures, notes or [],
                     failures or [])
    (out_dir / "report.md").write_text(_render_md(blocks), encoding="utf-8")
    (out_dir / "report.html").write_text(_render_html(title, blocks), encoding="utf-8")
    if echo is not None:
        echo("Claims of the seed")
        echo(text_table(["claim", "verdict", "deciding numbers"], [[c.key, c.verdict, c.evidence] for c in claims],
                        max_width=110))
        echo("")
        nd = len(DESCRIPTION_COLUMNS)
        echo("Summary: runs")
        echo(text_table(headers[:nd], [r[:nd] for r in rows]))
        echo("")
        echo("Summary: metrics (docs/physics.md § Metrics; units and full headers in summary.md)")
        echo(text_table(["run"] + [TERMINAL_HEADERS.get(k, k) for k in keys[nd:]], [[r[0]] + r[nd:] for r in rows]))
        for p, why in col.skipped:
            echo(f"skipped {p}: {why}")
        echo(f"written {out_dir / 'report.md'}, {out_dir / 'report.html'}, {len(figures)} figures in {fig_dir}")
    return Report(out_dir=out_dir, collection=col, figures=figures, claims=claims, summary_headers=headers,
                  summary_rows=rows, files={"md": out_dir / "report.md", "html": out_dir / "report.html",
                                            "csv": out_dir / "summary.csv", "summary_md": out_dir / "summary.md",
                                            "claims_csv": out_dir / "claims.csv"})


def _blocks(title, col, claims, claim_headers, claim_rows, headers, rows, figures, notes, failures):
    b = [("h1", title)]
    now = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    commits = sorted({str(r.attrs.get("git_commit", ""))[:10] for r in col.runs if r.attrs.get("git_commit")})
    b.append(("p", f"Generated {now} by fricctl {__version__} from {len(col.runs)} run file(s) and "
                   f"{len(col.sweeps)} sweep file(s)" + (f"; runs written at commit(s) {', '.join(commits)}" if commits
                                                        else "") + "."))
    for n in notes:
        b.append(("p", n))
    b.append(("h2", "Claims of the seed"))
    b.append(("p", "For each claim: whether the results given support it, and the number that decides it. "
                   "'not evaluated' means the inputs needed are missing from this report's files."))
    b.append(("table", claim_headers, claim_rows))
    if failures:
        b.append(("h2", "Configs that failed"))
        b.append(("table", ["config", "error"], [[str(c), str(e)] for c, e in failures]))
    if col.skipped:
        b.append(("h2", "Files skipped"))
        b.append(("table", ["file", "reason"], [[str(p), str(w)] for p, w in col.skipped]))
    b.append(("h2", "Summary of runs"))
    b.append(("p", "One row per run. Metrics as defined in docs/physics.md § Metrics: energy of the error signal "
                   "∫(p_ref−p)² dt and ∫θ² dt, cost J over the horizon, control energy ∫u² dt, steady-state "
                   "error (mean of p_ref − p over the tail), limit-cycle half peak-to-peak amplitude of p and θ "
                   "and dominant frequency over the tail, and 'stabilized'. Also in summary.csv."))
    if rows:
        b.append(("table", headers, rows))
    else:
        b.append(("p", "No run files were given."))
    if col.sweeps:
        b.append(("h2", "Sweeps"))
        b.append(("table", ["sweep", "kind", "points", "complete", "file"],
                  [[s.name, s.sweep_kind, str(len(s.table)), sweep_incomplete(s) or "yes", str(s.path)]
                   for s in col.sweeps]))
    b.append(("h2", "Figures"))
    if not figures:
        b.append(("p", "No figures (no time series in the inputs)."))
    for i, f in enumerate(figures, 1):
        b.append(("figure", f, i))
    return b


def _render_md(blocks) -> str:
    out = []
    for blk in blocks:
        kind = blk[0]
        if kind == "h1":
            out.append(f"# {blk[1]}\n")
        elif kind == "h2":
            out.append(f"## {blk[1]}\n")
        elif kind == "p":
            out.append(f"{blk[1]}\n")
        elif kind == "table":
            out.append(md_table(blk[1], blk[2]) + "\n")
        elif kind == "figure":
            f, i = blk[1], blk[2]
            out.append(f"![Figure {i}: {f.name}](figures/{f.png.name})\n\n"
                       f"*Figure {i}.* {f.caption} (vector: [figures/{f.svg.name}](figures/{f.svg.name}))\n")
    return "\n".join(out)


_CSS = """
body{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:1em 0;font-size:0.85em}
th,td{border:1px solid #bbb;padding:3px 6px;text-align:left;vertical-align:top}
th{background:#eee} figure{margin:1.5em 0} figure img{max-width:100%;border:1px solid #ddd}
figcaption{font-size:0.9em;color:#444}
"""


def _render_html(title, blocks) -> str:
    out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
           f"<title>{html.escape(title)}</title>", f"<style>{_CSS}</style></head><body>"]
    for blk in blocks:
        kind = blk[0]
        if kind == "h1":
            out.append(f"<h1>{html.escape(blk[1])}</h1>")
        elif kind == "h2":
            out.append(f"<h2>{html.escape(blk[1])}</h2>")
        elif kind == "p":
            out.append(f"<p>{html.escape(blk[1])}</p>")
        elif kind == "table":
            out.append(html_table(blk[1], blk[2]))
        elif kind == "figure":
            f, i = blk[1], blk[2]
            data = base64.b64encode(f.png_bytes or f.png.read_bytes()).decode("ascii")
            out.append(f'<figure><img alt="Figure {i}: {html.escape(f.name)}" src="data:image/png;base64,{data}">'
                       f"<figcaption><b>Figure {i}.</b> {html.escape(f.caption)}</figcaption></figure>")
    out.append("</body></html>")
    return "\n".join(out) + "\n"


def report_json(rep: Report) -> str:
    """Machine-readable digest (claims and figure list)."""
    return json.dumps({
        "claims": [c.__dict__ for c in rep.claims],
        "figures": [str(f.png) for f in rep.figures],
        "runs": [str(r.path) for r in rep.collection.runs],
    }, indent=2, default=str)
