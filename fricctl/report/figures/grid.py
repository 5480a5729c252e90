"""A plain grid sweep (no study) drawn against its own axes.

One numeric axis: each metric against it, one line per combination of the other (category) axes.
Two or more numeric axes: a heat map of the first metric over the first two, one panel per
combination of the others. Only category axes: grouped bars. Points that ended unstabilised are
marked (red crosses), so a number from a diverged run is never read as a result.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from fricctl.analysis import registry
from fricctl.report.collect import SweepData
from fricctl.report.figures.base import FigureOut, new_figure, safe_name, save
from fricctl.report.figures.columns import pick_col, series_label, valid_rows, axis_columns
from fricctl.report.figures.labels import wrap

__all__ = ["plot_grid", "GRID_METRICS"]

#: Metrics a grid figure draws, those the table has, in this order.
GRID_METRICS = ("ise_position", "control_energy", "lc_amplitude")


def _groups(df, cols):
    return list(df.groupby(cols)) if cols else [((), df)]


def plot_grid(sw: SweepData, fig_dir: Path) -> FigureOut | None:
    """Metrics of a grid sweep against its axes (see the module docstring)."""
    df = valid_rows(sw.table)
    axes = [c for c in axis_columns(sw) if df[c].nunique() > 1]
    metrics = [m for m in GRID_METRICS if m in df.columns]
    if not axes or not metrics or len(df) == 0:
        return None
    numeric = [c for c in axes if registry.is_numeric_column(df[c])]
    cats = [c for c in axes if c not in numeric]
    stab = pick_col(df, ["stabilized"])
    ok = df[stab].astype(bool) if stab is not None else np.ones(len(df), bool)
    if len(numeric) >= 2:
        return _heat_maps(sw, df, numeric[:2], cats + numeric[2:], metrics[0], ok, fig_dir)
    x = numeric[0] if numeric else None
    fig, ax = new_figure(len(metrics), 1, size=(7.0, 2.4 * len(metrics) + 0.5), sharex=True)
    for i, m in enumerate(metrics):
        a = ax[i, 0]
        if x is None:  # categories only: one bar per combination
            groups = _groups(df, cats)
            labels = [wrap(series_label(k, cats), 40) for k, _ in groups]
            vals = [float(sub[m].astype(float).mean()) for _, sub in groups]
            bad = [not bool(ok[sub.index].all()) for _, sub in groups]
            a.bar(range(len(vals)), vals, color=["C3" if b else "C0" for b in bad])
            a.set_xticks(range(len(vals)), labels, rotation=20, ha="right", fontsize=7)
        else:
            for j, (key, sub) in enumerate(_groups(df, cats)):
                sub = sub.sort_values(x)
                xs, ys, good = sub[x].astype(float).values, sub[m].astype(float).values, ok[sub.index].values
                lab = wrap(series_label(key, cats), 60) if cats else registry.metric(m).name
                a.plot(xs[good], ys[good], marker="osv^"[j % 4], lw=1.2, color=f"C{j}", label=lab)
                if (~good).any():
                    a.scatter(xs[~good], np.full((~good).sum(), 0.04), marker="x", color="C3", s=40, zorder=5,
                              transform=a.get_xaxis_transform(), label="not stabilised" if j == 0 else None)
            xv = df[x].astype(float)
            if (xv > 0).all() and xv.max() / xv.min() > 50:
                a.set_xscale("log")
            if i == 0:
                a.legend(fontsize=7, loc="best")
        a.set_ylabel(registry.label(m), fontsize=8)
        a.grid(True, alpha=0.3)
    if x is not None:
        ax[-1, 0].set_xlabel(registry.field_label(x))
    against = registry.field(x).name if x is not None else ", ".join(registry.field(c).name for c in cats)
    ax[0, 0].set_title(f"metrics against {against}", fontsize=10)
    cap = (f"Grid sweep {sw.name}: {', '.join(registry.metric(m).name for m in metrics)} against {against}"
           + (f", one line per {', '.join(registry.field(c).name for c in cats)}" if x is not None and cats else "")
           + "; red: not stabilised.")
    return save(fig, fig_dir, f"{safe_name(sw.name)}_grid", cap)


def _heat_maps(sw, df, xy, series, m, ok, fig_dir) -> FigureOut | None:
    cx, cy = xy
    groups = _groups(df, series)
    ncol = min(len(groups), 3)
    nrow = int(math.ceil(len(groups) / ncol))
    fig, ax = new_figure(nrow, ncol, size=(4.2 * ncol + 0.8, 3.5 * nrow + 0.4), sharex=True, sharey=True)
    vals = df[m].astype(float)[ok]
    vmin, vmax = (float(vals.min()), float(vals.max())) if len(vals) else (0.0, 1.0)
    im = None
    for j, (key, sub) in enumerate(groups):
        a = ax[j // ncol, j % ncol]
        sub = sub.copy()
        sub.loc[~ok[sub.index], m] = np.nan
        piv = sub.pivot_table(index=cy, columns=cx, values=m, aggfunc="mean", dropna=False)
        im = a.pcolormesh(piv.columns.values.astype(float), piv.index.values.astype(float), piv.values.astype(float),
                          shading="nearest", cmap="viridis", vmin=vmin, vmax=vmax)
        bad = sub[~ok[sub.index]]
        if len(bad):
            a.plot(bad[cx].astype(float), bad[cy].astype(float), "rx", ms=7, mew=1.5)
        a.set_xlabel(registry.field_label(cx), fontsize=8)
        a.set_ylabel(registry.field_label(cy), fontsize=8)
        a.set_title(series_label(key, series) if series else "", fontsize=9)
    for j in range(len(groups), nrow * ncol):
        ax[j // ncol, j % ncol].set_visible(False)
    if im is not None:
        fig.colorbar(im, ax=ax.ravel().tolist(), label=registry.label(m))
    fig.suptitle(f"{registry.metric(m).name} over {registry.field(cx).name} and {registry.field(cy).name}",
                 fontsize=10)
    cap = (f"Grid sweep {sw.name}: {registry.metric(m).name} over {registry.field(cx).name} × "
           f"{registry.field(cy).name}; red crosses: not stabilised.")
    return save(fig, fig_dir, f"{safe_name(sw.name)}_grid", cap)
