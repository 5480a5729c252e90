"""The compensator benchmark's grid figure: every point's residual, one row per compensator setting.

One panel per rig and friction model; each row is a setting of the ``compensator`` axis with its
mismatch (``lugre_observer ×0.7``), its label written whole (wrapped) at the left; one marker per θ0
at the point's residual (limit cycle + |steady-state error|, log scale). Filled: stabilised; hollow: ran
to t_final without holding the pole; a red cross at the panel's left edge: the point ended early
(end stop, divergence, event budget, failure), so it has no residual to draw. It replaces the generic
grid figure for a benchmark sweep, whose one line per axis combination cannot be read.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.ticker import NullFormatter

from fricctl.analysis import registry
from fricctl.report.compensators import is_benchmark, labelled, panels
from fricctl.report.figures.base import FigureOut, new_figure, safe_name, save
from fricctl.report.figures.labels import legend_below, wrap

__all__ = ["plot_compensator_grid"]

_THETA = "plant.initial.theta"


def plot_compensator_grid(sw, fig_dir: Path) -> FigureOut | None:
    """Residual of every point of a benchmark sweep (see the module docstring); None for another sweep."""
    df = sw.table
    if not is_benchmark(df):
        return None
    df = labelled(df, getattr(sw, "rig", "ideal"))
    groups = panels(df)
    settings = list(dict.fromkeys(df["_setting"]))
    thetas = sorted(df[_THETA].astype(float).unique()) if _THETA in df else [None]
    ncol = len({f for (_, f), _ in groups})
    nrow = int(np.ceil(len(groups) / ncol))
    fig, axes = new_figure(nrow, ncol, size=(3.6 * ncol + 2.6, 0.22 * len(settings) * nrow + 1.4 * nrow + 0.8),
                           sharey=True)
    stab = df["stabilized"].astype(bool) if "stabilized" in df else np.ones(len(df), bool)
    handles, names = [], []
    for j, ((rig, fric), sub) in enumerate(groups):
        ax = axes[j // ncol][j % ncol]
        for k, th in enumerate(thetas):
            pts = sub if th is None else sub[np.isclose(sub[_THETA].astype(float), th)]
            y = np.array([settings.index(s) for s in pts["_setting"]], dtype=float) + (k - (len(thetas) - 1) / 2) * 0.22
            ran = pts["_ran"].to_numpy()
            ok = ran & stab[pts.index].to_numpy()
            res = np.maximum(pts["residual"].astype(float).to_numpy(), 1e-9)
            mk = "os^vD"[k % 5]
            h = ax.scatter(res[ok], y[ok], marker=mk, s=22, color=f"C{k}", zorder=3)
            ax.scatter(res[ran & ~ok], y[ran & ~ok], marker=mk, s=22, facecolors="none", edgecolors=f"C{k}", zorder=3)
            if (~ran).any():
                ax.scatter(np.full((~ran).sum(), 0.02), y[~ran], marker="x", color="C3", s=22, zorder=4,
                           transform=ax.get_yaxis_transform())
            if j == 0:
                handles.append(h)
                names.append(f"θ0 = {th:.4g} rad" if th is not None else "points")
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())  # decade labels only: minor ones overlap on a short range
        ax.set_title(f"rig {rig}, friction {fric}", fontsize=9)
        ax.set_xlabel(registry.label("residual"), fontsize=8)
        ax.grid(True, which="both", axis="x", alpha=0.3)
    axes[0][0].set_yticks(range(len(settings)), [wrap(s, 38) for s in settings])
    axes[0][0].invert_yaxis()
    for r in range(nrow):
        axes[r][0].tick_params(axis="y", labelsize=6.5)
    for j in range(len(groups), nrow * ncol):
        axes[j // ncol][j % ncol].set_visible(False)
    bad = ax.scatter([], [], marker="x", color="C3", s=22)
    hollow = ax.scatter([], [], marker="o", s=22, facecolors="none", edgecolors="0.3")
    legend_below(fig, handles + [hollow, bad], names + ["hollow: ran to the end, not stabilised",
                                                        "red cross: ended early (no residual)"])
    cap = (f"Sweep {sw.name}: residual (limit cycle + |steady-state error|) of every point, one row per compensator "
           "setting (×k: the estimate's friction levels and σ0/σ1 scaled by k), one panel per rig and friction "
           "model, one marker per initial angle; filled = stabilised, hollow = ran to t_final without holding "
           "the pole, red cross = ended early (end stop, divergence, event budget or failure; no residual).")
    return save(fig, fig_dir, f"{safe_name(sw.name)}_grid", cap)
