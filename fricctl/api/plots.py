"""The figure of :meth:`fricctl.api.Run.plot`: position, angle and force against time.

Figures are made with :class:`matplotlib.figure.Figure` (no pyplot state, no GUI backend), so they
work under Agg, in threads and in notebooks (a returned Figure is displayed there).
"""

from __future__ import annotations


def _panels(cols) -> list[tuple[str, ...]]:
    """Columns per panel: cart-pole p / θ / u, block x / v / u with the friction force."""
    if "theta" in cols:
        return [("p",), ("theta",), ("u", "u_compensator")]
    pos = "x" if "x" in cols else cols[0]
    return [(pos,), ("v",), ("u", "friction")]


_SYMBOLS = {"theta": "θ", "omega": "ω"}


def plot_run(run, axes=None):
    """Three stacked panels against t (s); returns the Figure."""
    from matplotlib.figure import Figure

    df = run.timeseries
    units = df.attrs.get("units", {})
    panels = _panels(list(df.columns))
    if axes is None:
        fig = Figure(figsize=(7.0, 6.0), layout="constrained")
        axes = fig.subplots(len(panels), 1, sharex=True)
    else:
        fig = axes[0].figure
    t = df.index.to_numpy()
    for ax, cols in zip(axes, panels):
        for col in cols:
            if col not in df:
                continue
            y = df[col].to_numpy()
            if col == "u_compensator" and not y.any():
                continue  # no compensator: nothing to show
            ax.plot(t, y, lw=1.2 if col == cols[0] else 0.9, label=col)
        main = cols[0]
        sym = _SYMBOLS.get(main, main) if len(ax.get_lines()) == 1 or main != "u" else "force"
        ax.set_ylabel(f"{sym} [{units[main]}]" if units.get(main) else sym)
        p_ref = (run.config_dict.get("metrics") or {}).get("p_ref") or 0.0
        if main == "p" and p_ref:
            ax.axhline(p_ref, color="0.5", lw=0.8, ls="--", label="p_ref")
        if len(ax.get_lines()) > 1:
            ax.legend(loc="upper right", fontsize="small")
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(f"{run.name}: {run.metrics.get('status', '')}"
                      f"{', stabilized' if run.metrics.get('stabilized') else ''}")
    return fig


__all__ = ["plot_run"]
