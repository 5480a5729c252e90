"""Sweep figures: convergence in a smoothing parameter, robustness heat maps, domain-of-attraction maps."""

from __future__ import annotations

import json
import math
import textwrap
from pathlib import Path

import numpy as np

from fricctl.analysis import registry
from fricctl.report.collect import SweepData
from fricctl.report.figures.base import FigureOut, new_figure, safe_name, save
from fricctl.report.figures.columns import (NOT_RUN, axis_columns, label_cols, numeric_cols, pick_col,  # noqa: F401
                                            series_label, valid_rows)
from fricctl.report.compensators import is_benchmark
from fricctl.report.figures.compensators import plot_compensator_grid
from fricctl.report.figures.grid import plot_grid
from fricctl.report.figures.rig_rate import plot_rate_resolution

__all__ = ["plot_sweep", "plot_convergence", "plot_convergence_metrics", "plot_robustness", "plot_doa",
           "sweep_incomplete", "study_of", "local_slope"]


_METRIC_PREF = ["lc_amplitude", "ise_position", "cost", "lc_amplitude_theta", "steady_state_error"]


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
    if df is None or len(df) == 0 or len(valid_rows(df)) == 0:
        return []
    if "doa" in kind or "domain" in kind or "attraction" in kind:
        out = [f for f in [plot_doa(sw, fig_dir)] if f]
    elif "robust" in kind or "mass" in kind:
        out = [f for f in [plot_robustness(sw, fig_dir)] if f]
    elif "convergence" in kind:
        out = [f for f in [plot_convergence(sw, fig_dir), plot_convergence_metrics(sw, fig_dir)] if f]
    elif is_benchmark(df):  # a compensator benchmark: one row per setting (the Pareto figure is drawn beside it)
        out = [f for f in [plot_compensator_grid(sw, fig_dir)] if f]
    else:  # a grid: drawn against its own axes (a rig study also against its sample rate)
        out = [f for f in [plot_grid(sw, fig_dir), plot_rate_resolution(sw, fig_dir)] if f]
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
            c = pick_col(df, [v, v.split(".")[-1]])
            if c is not None:
                return c
    numeric_axes = [c for c in axis_columns(sw) if registry.is_numeric_column(df[c]) and df[c].nunique() > 1]
    if numeric_axes:
        return numeric_axes[0]
    c = pick_col(df, ["value", "a", "eps", "epsilon", "param_value", "parameter_value"])
    if c is not None:
        return c
    nc = numeric_cols(df)
    return nc[0] if nc else None


def _metric_cols(df, exclude):
    nc = [c for c in numeric_cols(df) if c not in exclude]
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
    df = valid_rows(sw.table)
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
        if isinstance(g, dict) and registry.number(g.get("reference_value")) is not None:
            ref_val = registry.number(g.get("reference_value"))
    st = pick_col(pts, ["stabilized"])
    series = label_cols(pts, sw.attrs, exclude={pc})
    groups = list(pts.groupby(series)) if series else [("", pts)]
    npan = len(metrics) + (1 if has_dev else 0)
    fig, ax = new_figure(npan, 1, size=(7.8, 2.9 * npan + 0.6), sharex=True)
    for i, m in enumerate(metrics):
        a = ax[i, 0]
        for j, (key, sub) in enumerate(groups):
            lab = series_label(key, series) if series else registry.metric(m).name
            ok = sub[st].astype(bool).values if st is not None else np.ones(len(sub), bool)
            x, y = sub[pc].astype(float).values, sub[m].astype(float).values
            good = ok & np.isfinite(y)
            a.plot(x[good], y[good], marker=_MK[j % 4], ls=_LS[j % 4], ms=5 - j % 4, lw=1.2, color=f"C{j}",
                   label=lab if good.any() else None)
            lim = None
            for k in (f"limit_{m}", f"unsmoothed_{m}", f"{m}_limit"):
                if k in sw.attrs:
                    lim, how = registry.number(sw.attrs[k]), "unsmoothed limit"
            if lim is None and not lim_rows.empty and m in lim_rows:
                lim, how = float(lim_rows[m].astype(float).iloc[0]), "unsmoothed limit"
            if lim is None and ref_val is not None:
                r = sub[np.isclose(sub[pc].astype(float), float(ref_val))]
                if len(r):
                    lim, how = float(r[m].astype(float).iloc[0]), f"reference {registry.field(pc).name} {ref_val:.3g}"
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
        a.set_ylabel(registry.label(m))
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=7, loc="best")
    undrawn: list = []
    if has_dev:
        a = ax[-1, 0]
        for j, (key, sub) in enumerate(groups):
            x, y = sub[pc].astype(float).values, sub["dev_p"].astype(float).values
            good = np.isfinite(y) & (y > 0)
            if not good.any():  # e.g. the reference series itself (dev_p = 0): nothing drawn, no legend entry
                undrawn.append(series_label(key, series) if series else registry.metric("dev_p").name)
                continue
            a.loglog(x[good], y[good], marker=_MK[j % 4], ls=_LS[j % 4], ms=5 - j % 4, lw=1.1, color=f"C{j}",
                     label=series_label(key, series) if series else registry.metric("dev_p").name)
        a.set_ylabel(registry.label("dev_p"))
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=7, loc="best")
        a.set_title("deviation of p(t) from the reference trajectory", fontsize=9)
    short = pc.split(".")[-1]
    ax[-1, 0].set_xlabel(f"{registry.field_label(pc)} (log scale)")
    ax[0, 0].set_title(f"convergence in {registry.field(pc).name}")
    direction = ""
    if short == "a" and "dirac" in sw.name.lower():
        direction = " (Dirac/erf: sharper as a → 0)"
    elif short == "a":
        direction = " (sigmoid: sharper as a → ∞; Dirac: sharper as a → 0)"
    elif "eps" in short.lower():
        direction = " (|v| ≈ sqrt(v²+ε) is exact as ε → 0)"
    cap = (f"Sweep {sw.name}: {', '.join(registry.metric(m).name for m in metrics)} vs "
           f"{registry.field(pc).name}{direction}; dashed: the unsmoothed limit where stored, "
           "else the reference (sharpest) point; red crosses: not stabilised"
           + ("; bottom: deviation from the reference trajectory" if has_dev else "")
           + (f" ({'; '.join(undrawn)}: the reference itself, deviation 0, not drawn)." if undrawn else "."))
    return save(fig, fig_dir, f"{safe_name(sw.name)}_convergence", cap)


def study_of(sw: SweepData) -> dict:
    """The study stored with a sweep (its ``study`` attribute, JSON), {} if none or unreadable."""
    st = sw.attrs.get("study")
    if isinstance(st, dict):
        return st
    try:
        return json.loads(st) if isinstance(st, str) else {}
    except (TypeError, ValueError):
        return {}


def local_slope(x, y) -> float:
    """d log y / d log x between the last two points (NaN unless both are finite and positive)."""
    x, y = np.asarray(x, float)[-2:], np.asarray(y, float)[-2:]
    if x.size < 2 or not (np.isfinite(x).all() and np.isfinite(y).all() and (x > 0).all() and (y > 0).all()):
        return float("nan")
    return float(np.diff(np.log(y))[0] / np.diff(np.log(x))[0])


def plot_convergence_metrics(sw: SweepData, fig_dir: Path) -> FigureOut | None:
    """A convergence study's ``metrics`` against its axis (a study with ``reference: {axis: value}`` and
    ``metrics:``, e.g. lugre_sigma0): left each metric with its reference run's value dashed, right
    |metric − reference| on log-log axes with the fitted power law over the study's fit range (slope in
    the legend); last row the trajectory deviation dev_p."""
    st = study_of(sw)
    groups = {g: d for g, d in (st.get("groups") or {}).items() if isinstance(d, dict) and d.get("metrics")}
    if st.get("kind") != "convergence" or not groups:
        return None
    names = []
    for d in groups.values():
        for k, md in d["metrics"].items():
            if k not in names and np.isfinite(np.asarray(md["values"], float)).any():
                names.append(k)
    if not names:
        return None
    axn = st.get("axis", "")
    fig, ax = new_figure(len(names) + 1, 2, size=(10.0, 2.3 * (len(names) + 1) + 0.6), sharex=True)
    slopes = []
    for j, (g, d) in enumerate(groups.items()):
        x = np.asarray(d["values"], float)
        fit = d.get("fit") or {}
        lo, hi = float(fit.get("min", -np.inf)), float(fit.get("max", np.inf))
        infit = (x >= lo) & (x <= hi)
        rows = [(k, d["metrics"].get(k)) for k in names] + [("dev_p", {"abs_dev": d["dev_p"],
                                                                      "slope": d.get("slope_vs_reference")})]
        for i, (k, md) in enumerate(rows):
            if md is None:
                continue
            gl = "" if len(groups) == 1 else f"{g}: "
            if k != "dev_p":
                a = ax[i, 0]
                y = np.asarray(md["values"], float)
                good = np.isfinite(y)
                tested = ", ".join(f"{registry.field(a_).name} {'/'.join(map(registry.value_text, v))}"
                                   for a_, v in (d.get("tested") or {}).items()) or "tested"
                a.plot(x[good], y[good], marker=_MK[j % 4], ls=_LS[j % 4], ms=4, lw=1.1, color=f"C{j}",
                       label=f"{gl}{tested}")
                ref = np.asarray(md["reference"], float)
                if np.isfinite(ref).any():
                    a.axhline(float(ref[np.isfinite(ref)][0]), color=f"C{j}", ls="--", lw=0.9,
                              label=f"{gl}reference ({_ref_text(st.get('reference'))})")
                a.set_xscale("log")
                if good.any() and (y[good] > 0).all() and y[good].max() / max(y[good].min(), 1e-300) > 20:
                    a.set_yscale("log")
                a.set_ylabel(textwrap.fill(registry.label(k), 26), fontsize=8)
                a.grid(True, which="both", alpha=0.3)
                a.legend(fontsize=6, loc="best")
            a = ax[i, 1]
            dv = np.asarray(md["abs_dev"], float)
            good = np.isfinite(dv) & (dv > 0)
            slope = registry.number(md.get("slope"))
            if good.any():
                lab = f"{gl}slope {slope:.2f} (fit {axn.split('.')[-1]} ∈ [{lo:.3g}, {hi:.3g}])" if slope is not None \
                    else f"{gl}no fit"
                a.loglog(x[good], dv[good], marker=_MK[j % 4], ls="none", ms=4, color=f"C{j}", label=lab)
                use = good & infit
                if slope is not None and use.sum() >= 2:
                    c = np.polyfit(np.log(x[use]), np.log(dv[use]), 1)
                    xx = np.array([x[use].min(), x[use].max()])
                    a.loglog(xx, np.exp(np.polyval(c, np.log(xx))), color=f"C{j}", lw=0.9, ls="-")
                a.legend(fontsize=6, loc="best")
            a.set_ylabel(textwrap.fill(f"|Δ {registry.metric(k).short or k}|" if k != "dev_p" else
                                       registry.label("dev_p"), 26), fontsize=8)
            a.grid(True, which="both", alpha=0.3)
            slopes.append(f"{gl}{registry.metric(k).name} {slope:.2f}" if slope is not None else
                          f"{gl}{registry.metric(k).name} —")
    ax[-1, 0].axis("off")
    ax[-1, 0].text(0.02, 0.5, textwrap.fill("fitted log-log slopes of |metric − reference|: " + "; ".join(slopes), 60),
                   fontsize=7, va="center", transform=ax[-1, 0].transAxes)
    for c in (0, 1):
        ax[-1, c].set_xlabel(f"{registry.field_label(axn)} (log scale)")
    ax[0, 0].set_title(f"{sw.name}: metrics vs {registry.field(axn).name}", fontsize=9)
    ax[0, 1].set_title("|metric − reference|, fitted power law", fontsize=9)
    cap = (f"Sweep {sw.name}: each metric of the study against {registry.field(axn).name} (left; dashed: the "
           f"reference run, {_ref_text(st.get('reference'))}) and its distance from the reference (right, log-log, "
           f"with the least-squares power law over the fit range). Fitted slopes: {'; '.join(slopes)}. "
           "A metric missing on the left at some values is undefined there (e.g. no breakaway).")
    return save(fig, fig_dir, f"{safe_name(sw.name)}_convergence_metrics", cap)


def _ref_text(ref) -> str:
    if isinstance(ref, dict):
        return ", ".join(f"{registry.field(k).name} {registry.value_text(v, k)}" for k, v in ref.items())
    return f"{ref} of the axis" if ref else "reference"


def plot_robustness(sw: SweepData, fig_dir: Path) -> FigureOut | None:
    """Heat map of a metric over the (M scale, m scale) grid, one panel per controller/compensator."""
    df = valid_rows(sw.table)
    cx = pick_col(df, ["cart_mass_scale", "M_scale", "scale_M"])
    cy = pick_col(df, ["pole_mass_scale", "m_scale", "scale_m"])
    if cx is None or cy is None or cx == cy:
        nc = numeric_cols(df)
        if len(nc) < 3:
            return None
        cx, cy = nc[0], nc[1]
    metrics = [m for m in ("lc_amplitude", "ise_position", "cost") if m in df.columns] or _metric_cols(df, {cx, cy})
    stab = pick_col(df, ["stabilized", "stable"])
    series = label_cols(df, sw.attrs, exclude={cx, cy})
    groups = list(df.groupby(series)) if series else [("", df)]
    m = metrics[0]
    ok_all = df[stab].astype(bool) if stab is not None else np.ones(len(df), bool)
    vals = df[m].astype(float)[ok_all]
    vmin, vmax = (float(vals.min()), float(vals.max())) if len(vals) else (0.0, 1.0)
    ncol = min(len(groups), 2 if len(groups) == 4 else 3)
    nrow = int(math.ceil(len(groups) / ncol))
    fig, ax = new_figure(nrow, ncol, size=(4.6 * ncol + 0.8, 3.9 * nrow + 0.3), sharex=True, sharey=True)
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
        a.set_xlabel(registry.field_label("cart_mass_scale"))
        a.set_ylabel(registry.field_label("pole_mass_scale"))
        a.set_title(series_label(key, series) if series else "", fontsize=9)
    for j in range(len(groups), nrow * ncol):
        ax[j // ncol, j % ncol].set_visible(False)
    if im is not None:
        fig.colorbar(im, ax=ax.ravel().tolist(), label=registry.label(m))
    fig.suptitle("robustness to the true plant's masses", fontsize=10)
    cap = (f"Robustness sweep {sw.name}: {registry.metric(m).name} over the (M, m) scale grid of the true plant relative to the "
           "design model (common colour scale); red crosses: not stabilised.")
    return save(fig, fig_dir, f"{safe_name(sw.name)}_robustness", cap)


#: Characters of a 9 pt panel title per line on a domain-of-attraction panel (4.3 in wide).
TITLE_CHARS = 52


def plot_doa(sw: SweepData, fig_dir: Path) -> FigureOut | None:
    """Domain-of-attraction maps over (θ0, ω0), one panel per controller/series.

    A full rectangular grid is drawn as cells (green stabilised, red not); scattered points as
    markers.
    """
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    df = valid_rows(sw.table)
    cx = pick_col(df, ["theta0", "theta_0", "initial_theta", "plant.initial.theta", "theta"])
    cy = pick_col(df, ["omega0", "omega_0", "initial_omega", "plant.initial.omega", "omega"])
    st = pick_col(df, ["stabilized", "stable", "converged"])
    if cx is None or st is None or len(df) == 0:
        return None
    series = label_cols(df, sw.attrs, exclude={cx, cy})
    groups = list(df.groupby(series)) if series else [("", df)]
    ncol = min(len(groups), 2 if len(groups) == 4 else 3)
    nrow = int(math.ceil(len(groups) / ncol))
    fig, ax = new_figure(nrow, ncol, size=(4.3 * ncol + 0.6, 3.6 * nrow + 0.9), sharex=True, sharey=True)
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
        a.set_xlabel(registry.field_label("plant.initial.theta"))
        a.set_ylabel(registry.field_label("plant.initial.omega"))
        lab = series_label(key, series) if series else ""
        frac = float(ok.mean()) if ok.size else 0.0
        # the series label wrapped to the panel's width (≈ 60 characters of 9 pt on 4.3 in), the fraction
        # on a line of its own: a long label (three axes) is not cut off at the panel's or figure's edge
        head = textwrap.wrap(lab + ":", TITLE_CHARS) if lab else []
        a.set_title("\n".join(head + [f"{frac:.0%} of {ok.size} stabilised"]), fontsize=9)
        a.grid(True, alpha=0.3)
    for j in range(len(groups), nrow * ncol):
        ax[j // ncol, j % ncol].set_visible(False)
    fig.legend(handles=[Patch(color="#2ca02c", label="stabilised"), Patch(color="#d62728", label="not stabilised")],
               loc="outside lower center", ncols=2, fontsize=8)
    ctrl = pick_col(df, ["controller"])
    extra = (f", controller {registry.value_text(df[ctrl].iloc[0])}" if ctrl is not None and df[ctrl].nunique() == 1
             else "")
    fig.suptitle(f"domain of attraction{extra}", fontsize=10)
    cap = (f"Domain of attraction ({sw.name}{extra}): initial states (θ0, ω0) from which the loop is "
           "stabilised (green) or not (red); panel titles give the stabilised fraction of the grid.")
    return save(fig, fig_dir, f"{safe_name(sw.name)}_doa", cap)
