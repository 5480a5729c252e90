"""Figures of an identification (``fricctl identify --figure``, and ``fricctl report`` of FIT.yaml files):
the F–v map with the data, the fit and its 95 % band; for time series, measured and simulated p with
the residuals."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fricctl.report.figures.base import FigureOut, new_figure, safe_name, save

__all__ = ["plot_fit_document", "plot_identification", "fit_steps", "fit_rows"]


def fit_steps(doc: dict) -> list[dict]:
    """The steps of a FIT.yaml mapping (an empty list if it has none)."""
    return list((doc.get("fit") or {}).get("steps") or [])


def fit_rows(fits) -> tuple[list, list]:
    """(headers, rows) of the report's identification table: one row per fitted parameter."""
    headers = ["FIT file", "model", "step", "parameter", "value", "std. error", "95 % interval", "residual RMS",
               "warnings"]
    rows = []
    for path, doc in fits:
        model = doc["plant"]["friction"].get("model", "?")
        for st in fit_steps(doc):
            warn = "; ".join(st.get("warnings") or []) or "–"
            for n, p in (st.get("parameters") or {}).items():
                se = p.get("stderr")
                flag = _flag(p)
                rows.append([Path(path).name, model, st["name"], f"{n} [{p.get('unit', '')}]", f"{p['value']:.6g}",
                             "∞" if se is None else f"{se:.3g}",
                             _interval(p) + (f" ({flag})" if flag else ""),
                             f"{st['residual_rms']:.3g} {st.get('residual_unit', '')}", warn])
    return headers, rows


def _interval(p: dict) -> str:
    """``[lo, hi]`` of a FIT.yaml parameter (``∞`` for an open end, ``(bound)`` at the bound of its range)."""
    lo, hi = p.get("ci95") or [None, None]
    rng = p.get("physical_range") or [None, None]
    if lo is None and hi is None:
        return "–"
    a = "−∞" if lo is None else f"{lo:.5g}" + (" (bound)" if rng[0] is not None and lo == rng[0] and
                                               p.get("interval_method") == "profile" else "")
    b = "∞)" if hi is None else f"{hi:.5g}" + (" (bound)]" if rng[1] is not None and hi == rng[1] else "]")
    return f"[{a}, {b}"


def _flag(p: dict) -> str:
    """``at lower bound, profile`` of a FIT.yaml parameter (empty for a linearised interval away from bounds)."""
    parts = [f"at {p['at_bound']} bound"] if p.get("at_bound") else []
    if p.get("interval_method") not in (None, "linearised"):
        parts.append(p["interval_method"])
    return ", ".join(parts)


def edge_lines(step: dict) -> list[str]:
    """One line per parameter of a step at a bound or with a profile interval (for the figure)."""
    out = []
    for n, p in (step.get("parameters") or {}).items():
        f = _flag(p)
        if f:
            out.append(f"{n} = {p['value']:.4g} {p.get('unit', '')}: {f}, 95 % {_interval(p)}")
    return out


def _cov(step: dict, names) -> np.ndarray:
    pars = step["parameters"]
    se = np.array([np.inf if pars[n]["stderr"] is None else pars[n]["stderr"] for n in names], float)
    idx = [step["correlation"]["names"].index(n) for n in names]
    R = np.array(step["correlation"]["matrix"], dtype=float)[np.ix_(idx, idx)]
    R = np.nan_to_num(R, nan=0.0)
    with np.errstate(invalid="ignore"):
        C = R * np.outer(se, se)
    return np.where(np.isfinite(C), C, 0.0) + np.diag(np.where(np.isfinite(se), 0.0, 1e30))


def _draw(doc: dict, title: str):
    from fricctl.identify.static import MAP_PARAMS, map_band, steady_map

    model = doc["plant"]["friction"]["model"]
    steps = fit_steps(doc)
    series = [s for s in steps if s["name"] in ("output error", "prediction", "presliding") and s.get("points")]
    fig, ax = new_figure(2 if series else 1, 2, size=(10.0, 7.0) if series else (10.0, 3.8))
    ax_map, ax_res = ax[0, 0], ax[0, 1]
    st = next(s for s in steps if s["name"] == "static map")
    pts = st.get("points") or {}
    v = np.asarray(pts.get("v", []), float)
    F = np.asarray(pts.get("F", []), float)
    names = MAP_PARAMS[steady_map(model)]
    vals = {n: st["parameters"][n]["value"] for n in names}
    cov = _cov(st, names)
    s_abs = np.abs(v[v != 0]) if v.size else np.array([1e-3, 1.0])
    grid = np.geomspace(s_abs.min() / 2, s_abs.max() * 1.5, 300)
    Fh, half = map_band(grid, model, vals, cov, st.get("dof", 1))  # the map is odd: F(−v) = −F(v)
    ax_map.fill_between(grid, Fh - half, Fh + half, color="C1", alpha=0.3, lw=0, label="95 % band")
    ax_map.plot(grid, Fh, color="C1", lw=1.2, label=f"fit ({model})")
    ax_map.plot(np.abs(v[v > 0]), F[v > 0], "o", ms=3.5, color="C0", label="data, v > 0")
    ax_map.plot(np.abs(v[v < 0]), -F[v < 0], "s", ms=3.5, mfc="none", color="C0", label="data, v < 0 (−F)")
    flagged = edge_lines(st)
    if flagged:  # parameters at a bound, or with profile intervals: said on the figure, not only in FIT.yaml
        ax_map.text(0.02, 0.02, "\n".join(flagged), transform=ax_map.transAxes, fontsize=7, va="bottom",
                    ha="left", color="C3", bbox={"boxstyle": "round", "fc": "white", "ec": "C3", "alpha": 0.85})
    ax_map.set_xscale("log")
    ax_map.set_xlabel("sliding speed |v| [m/s]")
    ax_map.set_ylabel("friction force F·sign(v) [N]")
    ax_map.set_title(title, fontsize=9)
    ax_map.legend(fontsize=7)
    res = F - map_band(v, model, vals, cov, 1)[0] if v.size else np.zeros(0)
    ax_res.plot(np.abs(v[v > 0]), res[v > 0] * 1e3, "o", ms=3.5, color="C0", label="v > 0")
    ax_res.plot(np.abs(v[v < 0]), -res[v < 0] * 1e3, "s", ms=3.5, mfc="none", color="C0", label="v < 0 (−residual)")
    ax_res.set_xscale("log")
    ax_res.axhline(0, color="k", lw=0.5)
    ax_res.set_xlabel("sliding speed |v| [m/s]")
    ax_res.set_ylabel("map residual (F − F̂)·sign(v) [mN]")
    ax_res.legend(fontsize=7)
    for a in (ax_map, ax_res):
        a.grid(True, alpha=0.3, which="both")
    if series and series[0]["name"] == "presliding":  # GMS: the presliding hysteresis F(x), fitted and measured
        s = series[0]
        t, x = (np.asarray(s["points"][k], float) for k in ("t", "x"))
        Fm, Ff = (np.asarray(s["points"][k], float) for k in ("F", "F_fit"))
        ax_p, ax_e = ax[1, 0], ax[1, 1]
        ax_p.plot(x * 1e3, Fm, ".", ms=1.5, color="C0", label="F = u − m â − F_v v̂ (measured)")
        ax_p.plot(x * 1e3, Ff, "-", lw=0.8, color="C1", label=f"{len(s['parameters'])} Maxwell-slip elements (fit)")
        for d in s.get("break_points_m") or []:
            if d is not None:
                ax_p.axvline(d * 1e3, color="0.7", lw=0.5)
        ax_p.set_xlabel("displacement x = p − p₀ [mm] (grey: break points Δ_i)")
        ax_p.set_ylabel("presliding force [N]")
        ax_p.legend(fontsize=7)
        ax_e.plot(t, (Ff - Fm) * 1e3, lw=0.8, color="C2")
        ax_e.set_xlabel("time t [s] (records one after another)")
        ax_e.set_ylabel("residual F_fit − F [mN]")
        for a in (ax_p, ax_e):
            a.grid(True, alpha=0.3)
    elif series:
        s = series[0]
        t = np.asarray(s["points"]["t"], float)
        p = np.asarray(s["points"]["p"], float)
        ps = np.asarray(s["points"]["p_sim"], float)
        ax_p, ax_e = ax[1, 0], ax[1, 1]
        ax_p.plot(t, p * 1e3, ".", ms=1.5, color="C0", label="measured p")
        ax_p.plot(t, ps * 1e3, "-", lw=1.0, color="C1", label=f"simulated p ({s['name']})")
        ax_p.set_xlabel("time t [s] (records one after another)")
        ax_p.set_ylabel("position p [mm]")
        ax_p.legend(fontsize=7)
        ax_e.plot(t, (ps - p) * 1e6, lw=0.8, color="C2")
        ax_e.set_xlabel("time t [s]")
        ax_e.set_ylabel("residual p_sim − p [µm]")
        for a in (ax_p, ax_e):
            a.grid(True, alpha=0.3)
    return fig


def _caption(doc: dict, name: str) -> str:
    fb = doc["plant"]["friction"]
    def text(v):
        return "[" + ", ".join(f"{x:.4g}" for x in v) + "]" if isinstance(v, list) else f"{v:.4g}"

    vals = ", ".join(f"{k} = {text(v)}" for k, v in fb.items() if k != "model")
    return (f"Identification {name}: {fb['model']} friction, {vals}. F–v map: data points, the fit and its 95 % "
            "band (delta method from the Jacobian covariance; a parameter at a bound is named in the box, with its "
            "profile-likelihood interval); with time series, the measured and simulated "
            "position of the pre-sliding / break-away records and their residual (GMS: the presliding force "
            "against the displacement, measured and fitted, and its residual).")


def plot_fit_document(doc: dict, fig_dir: Path, name: str) -> FigureOut | None:
    """The figure of a FIT.yaml mapping, written into ``fig_dir`` (None if it holds no map step)."""
    if not any(s.get("name") == "static map" for s in fit_steps(doc)):
        return None
    fig = _draw(doc, f"identified friction: {name}")
    return save(fig, fig_dir, f"identify_{safe_name(name)}", _caption(doc, name))


def plot_identification(ident, path: Path) -> Path:
    """``fricctl identify --figure PATH``: the figure of an identification, written to ``path``."""
    from fricctl.identify.fitfile import fit_document

    doc = fit_document(ident)
    fig = _draw(doc, f"identified friction: {Path(ident.data[0].path).name}")
    path = Path(path)
    fmt = path.suffix.lower().lstrip(".") or "png"
    from fricctl.errors import UserError

    if fmt not in ("png", "svg", "pdf"):
        raise UserError(f"--figure {path}: expected a .png, .svg or .pdf file")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format=fmt, dpi=110, metadata={"Software": None} if fmt == "png" else None)
    return path
