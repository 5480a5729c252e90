"""Time-series figures: p(t), θ(t) and u(t) per group (with a zoom on the initial transient), the error energy E(t), and the runs a claim compares."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fricctl.analysis.claims import comparison_runs
from fricctl.report.collect import legend_labels
from fricctl.report.figures.base import FigureOut, new_figure, safe_name, save, thin

__all__ = ["cum_trapz", "transient_window", "plot_timeseries", "plot_error_energy", "claim_figures"]


def cum_trapz(y, t):
    r"""Cumulative trapezoid :math:`E_k = \sum_{i<k} \tfrac12 (y_i + y_{i+1})(t_{i+1} - t_i)`, :math:`E_0 = 0`."""
    if t.size < 2:
        return np.zeros_like(t)
    inc = 0.5 * (y[1:] + y[:-1]) * np.diff(t)
    return np.concatenate([[0.0], np.cumsum(inc)])


#: A run's initial transient is over once |u| (or |θ|) stays below this fraction of its peak.
TRANSIENT_LEVEL = 0.2
#: Zoom windows (s) offered for an initial transient; the smallest that holds it (with a margin) is used.
_WINDOWS = (0.5, 1.0, 2.0, 5.0, 10.0, 20.0)


def transient_window(runs) -> float | None:
    """Length (s) of a zoom on the runs' initial transient, or None when the horizon shows it well.

    The transient ends at the last time |u| (else |θ|) exceeds :data:`TRANSIENT_LEVEL` × its peak.
    A zoom is drawn when that is within the first fifth of a horizon of at least 10 s.
    """
    T = min(float(r.t[-1]) for r in runs)
    if T < 10.0:
        return None
    ends = []
    for r in runs:
        y = np.abs(r.u) if r.u.size == r.t.size and np.any(r.u) else np.abs(r.state("theta") if r.state("theta")
                                                                            is not None else r.state("p"))
        if y.size and y.max() > 0:
            ends.append(float(r.t[np.nonzero(y > TRANSIENT_LEVEL * y.max())[0][-1]]))
    t_tr = max(ends, default=0.0)
    if t_tr <= 0 or t_tr > T / 5:
        return None
    return next((w for w in _WINDOWS if w >= 1.2 * t_tr and w < T), None)


def plot_timeseries(group: str, runs, fig_dir: Path, title: str | None = None,
                    caption: str | None = None) -> FigureOut | None:
    """Cart position, pole angle and applied force vs time, overlaying ``runs``; a zoom column on the
    initial transient when a long horizon would squash it (:func:`transient_window`)."""
    runs = [r for r in runs if r.t.size and r.state("p") is not None]
    if not runs:
        return None
    rows = [("p", "cart position p [m]")]
    if any(r.state("theta") is not None for r in runs):
        rows.append(("theta", "pole angle θ [rad]"))
    if any(r.u.size == r.t.size and np.any(r.u) for r in runs):
        rows.append(("u", "applied force u [N]"))
    zoom = transient_window(runs)
    ncol = 2 if zoom else 1
    fig, ax = new_figure(len(rows), ncol, size=(8.5 + 3.0 * (ncol - 1), 2.3 * len(rows) + 0.7), sharex="col",
                         **({"gridspec_kw": {"width_ratios": [3, 1]}} if zoom else {}))
    labels = legend_labels(runs)
    for j, (r, lab) in enumerate(zip(runs, labels)):
        for i, (key, _) in enumerate(rows):
            y = r.u if key == "u" else r.state(key)
            if y is None or y.size != r.t.size:
                continue
            ax[i, 0].plot(*thin(r.t, y), lw=1.2, color=f"C{j}", label=lab)
            if zoom:
                k = r.t <= zoom
                ax[i, 1].plot(r.t[k], y[k], lw=1.2, color=f"C{j}")
    for i, (_, ylabel) in enumerate(rows):
        ax[i, 0].set_ylabel(ylabel)
    what = " and ".join(["cart position", "pole angle", "force"][: len(rows)]) if len(rows) < 3 else \
        "cart position, pole angle and force"
    ax[0, 0].set_title(title or f"{group}: {what}", fontsize=10)
    if zoom:
        ax[0, 1].set_title(f"first {zoom:g} s", fontsize=9)
        ax[-1, 1].set_xlabel("time t [s]")
        ax[-1, 1].set_xlim(0.0, zoom)
    ax[-1, 0].set_xlabel("time t [s]")
    for a in ax.ravel():
        a.grid(True, alpha=0.3)
        a.axhline(0.0, color="k", lw=0.5)
    ax[0, 0].legend(fontsize=7, loc="best")
    names = ", ".join(r.name for r in runs)
    cap = caption or (f"Group {group}: cart position p(t), pole angle θ(t) and applied force u(t) of {names}"
                      + (f"; right: the first {zoom:g} s" if zoom else "") + ". Initial angle θ0 per run in the "
                      "summary table.")
    return save(fig, fig_dir, f"{safe_name(group)}_timeseries", cap)


def plot_error_energy(group: str, runs, fig_dir: Path) -> FigureOut | None:
    """Cumulative energy of the position error ∫₀ᵗ (p_ref − p)² dt (seed Fig. 1b)."""
    runs = [r for r in runs if r.t.size > 1 and r.state("p") is not None]
    if not runs:
        return None
    fig, ax = new_figure(1, 1, size=(8.0, 3.8))
    a = ax[0, 0]
    for r, lab in zip(runs, legend_labels(runs)):
        e = r.p_ref - r.state("p")
        a.plot(*thin(r.t, cum_trapz(e**2, r.t)), lw=1.3, label=lab)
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
