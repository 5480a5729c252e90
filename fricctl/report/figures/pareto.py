"""The compensator benchmark's Pareto figure: residual against control energy, one marker per compensator.

Residual = limit-cycle amplitude of p + |steady-state error| (``residual``), control energy = ∫u² dt
(``control_energy``), both as the median over the benchmark's mismatch and θ0 points that ran to the end
(status success), with a thin line up to the worst case; one panel per rig and friction model. Points
nearer the lower left are better; the non-dominated ones among the compensators that stabilised every
point (no other has both less residual and less energy) are ringed. A compensator with points not
stabilised is drawn hollow and its legend entry counts them; one with no point that ran to the end has
no marker (the panel's note names it).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fricctl.analysis import registry
from fricctl.report.compensators import is_benchmark, labelled, not_stabilised, panels
from fricctl.report.figures.base import FigureOut, new_figure, safe_name, save
from fricctl.report.figures.labels import legend_below, wrap

_MARKERS = "os^vD<>phX*P8H+x"


def plot_pareto(sw, fig_dir: Path) -> FigureOut | None:
    """Pareto figure of a sweep with a ``compensator`` axis (None for any other sweep)."""
    df = sw.table
    if not is_benchmark(df) or "control_energy" not in df:
        return None
    df = labelled(df, getattr(sw, "rig", "ideal"))
    groups = panels(df)
    labels = list(dict.fromkeys(df["_label"]))
    ncol = len({f for (_, f), _ in groups})
    nrow = int(np.ceil(len(groups) / ncol))
    fig, axes = new_figure(nrow, ncol, size=(4.2 * ncol, 3.6 * nrow + 0.6 + 0.22 * len(labels)))
    handles = {}
    for j, ((rig, fric), sub) in enumerate(groups):
        ax = axes[j // ncol][j % ncol]
        pts, missing = [], []
        for i, lab in enumerate(labels):
            g = sub[sub["_label"] == lab]
            if not len(g):
                continue
            ran = g[g["_ran"].to_numpy()]
            res, en = ran["residual"].astype(float).to_numpy(), ran["control_energy"].astype(float).to_numpy()
            ok = np.isfinite(res) & np.isfinite(en)
            if not ok.any():
                missing.append(lab)
                continue
            bad = not_stabilised(g)
            x, y = float(np.median(en[ok])), max(float(np.median(res[ok])), 1e-9)
            ax.plot([x, x], [y, max(float(res[ok].max()), 1e-9)], color="0.7", lw=0.8, zorder=1)
            color = f"C{i % 10}"
            h = ax.scatter([x], [y], marker=_MARKERS[i % len(_MARKERS)], s=42, zorder=3,
                           facecolors="none" if bad else color, edgecolors=color)
            handles.setdefault(lab, h)
            if not bad:
                pts.append((x, y))
        for x, y in pts:  # ring the non-dominated points (among the compensators that stabilised every point)
            if not any((a <= x and b <= y) and (a, b) != (x, y) for a, b in pts):
                ax.scatter([x], [y], s=140, facecolors="none", edgecolors="k", lw=0.8, zorder=2)
        ax.set_yscale("log")
        note = "\n" + wrap("no point ran to the end: " + ", ".join(missing), 50) if missing else ""
        ax.set_title(f"rig {rig}, friction {fric}{note}", fontsize=9)
        ax.set_xlabel(registry.label("control_energy"), fontsize=8)
        ax.set_ylabel(registry.label("residual"), fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
    for j in range(len(groups), nrow * ncol):
        axes[j // ncol][j % ncol].set_visible(False)
    counts = {lab: sum(not_stabilised(sub[sub["_label"] == lab]) for _, sub in groups) for lab in handles}
    totals = {lab: int((df["_label"] == lab).sum()) for lab in handles}
    legend_below(fig, list(handles.values()),
                 [lab + (f" ({counts[lab]}/{totals[lab]} not stabilised)" if counts[lab] else "") for lab in handles])
    cap = (f"Sweep {sw.name}: compensators per rig and friction model — residual (limit cycle + |steady-state "
           "error|) against control energy ∫u² dt; marker = median over the mismatch and θ0 points that ran to "
           "the end (status success), grey line up to the worst case; hollow = some points not stabilised (count in "
           "the legend; points that ended early are left out); ringed = not dominated by another compensator that "
           "stabilised every point.")
    return save(fig, fig_dir, safe_name(f"pareto_{sw.name}"), cap)


__all__ = ["plot_pareto"]
