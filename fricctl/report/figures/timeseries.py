"""Time-series figures: p(t) and θ(t) per group, the error energy E(t), and the runs a claim compares."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fricctl.analysis.claims import comparison_runs
from fricctl.report.figures.base import FigureOut, new_figure, safe_name, save, thin

__all__ = ["cum_trapz", "plot_timeseries", "plot_error_energy", "claim_figures"]


def cum_trapz(y, t):
    r"""Cumulative trapezoid :math:`E_k = \sum_{i<k} \tfrac12 (y_i + y_{i+1})(t_{i+1} - t_i)`, :math:`E_0 = 0`."""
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
    fig, ax = new_figure(2 if has_theta else 1, 1, size=(8.5, 6.0 if has_theta else 3.5), sharex=True)
    for r in runs:
        ax[0, 0].plot(*thin(r.t, r.state("p")), lw=1.2, label=r.label())
        if has_theta and r.state("theta") is not None:
            ax[1, 0].plot(*thin(r.t, r.state("theta")), lw=1.2, label=r.label())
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
    return save(fig, fig_dir, f"{safe_name(group)}_timeseries", cap)


def plot_error_energy(group: str, runs, fig_dir: Path) -> FigureOut | None:
    """Cumulative energy of the position error ∫₀ᵗ (p_ref − p)² dt (seed Fig. 1b)."""
    runs = [r for r in runs if r.t.size > 1 and r.state("p") is not None]
    if not runs:
        return None
    fig, ax = new_figure(1, 1, size=(8.0, 3.8))
    a = ax[0, 0]
    for r in runs:
        e = r.p_ref - r.state("p")
        a.plot(*thin(r.t, cum_trapz(e**2, r.t)), lw=1.3, label=r.label())
    a.set_xlabel("time t [s]")
    a.set_ylabel("∫₀ᵗ (p_ref − p)² dt [m² s]")
    a.set_title(f"{group}: energy of the error signal")
    a.grid(True, alpha=0.3)
    a.legend(fontsize=7, loc="best")
    cap = (f"Group {group}: energy of the error signal E(t) = ∫₀ᵗ (p_ref − p)² dt (seed Fig. 1b); "
           "the end value is the ise_position column of the summary table.")
    return save(fig, fig_dir, f"{safe_name(group)}_error_energy", cap)


def claim_figures(runs, fig_dir: Path) -> list:
    """Side-by-side runs that a claim compares across figure groups (claims (b) and (e))."""
    out = []
    for key, title, rs in comparison_runs(runs):
        cap = f"Claim ({key[0]}): {title} — the runs the verdict compares ({', '.join(r.name for r in rs)})."
        f = plot_timeseries(f"claim_{key}", rs, fig_dir, title=title, caption=cap)
        if f:
            out.append(f)
    return out
