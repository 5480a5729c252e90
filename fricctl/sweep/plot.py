"""The figure of :meth:`fricctl.sweep.result.Sweep.plot`: a metric against a sweep axis, or a map over two.

Labels come from the metric registry (:mod:`fricctl.analysis.registry`). Figures are made with
:class:`matplotlib.figure.Figure` (no pyplot state), so they work under Agg and in notebooks.
"""

from __future__ import annotations

import numpy as np

from fricctl.analysis.registry import field_label, label, series_label
from fricctl.errors import UserError


def _column(sw, name: str, what: str) -> str:
    """The table column of an axis or metric given by dotted name or short alias."""
    df = sw.table
    if what == "axis":
        if name in sw.axis_names:
            return name
        matches = [a for a in sw.axis_names if name in (a.split(".")[-1], _short(a))
                   or (name in ("theta0", "omega0") and a == f"plant.initial.{name[:-1]}")]
        if len(matches) == 1:
            return matches[0]
    elif name in df:
        return name
    known = ", ".join(sw.axis_names) if what == "axis" else ", ".join(c for c in df.columns if df[c].dtype.kind in "fib")
    raise UserError(f"{sw.path}: no {what} {name!r} in this sweep (known: {known})")


def _short(axis: str) -> str:
    """A legend name for an axis: ``controller.kind`` → ``controller``, else the last component."""
    parts = axis.split(".")
    return parts[-2] if parts[-1] == "kind" and len(parts) > 1 else parts[-1]


def _numeric(values) -> bool:
    return np.asarray(values).dtype.kind in "fiub"


def plot_sweep_table(sw, metric: str, x: str | None = None, *, by: str | None = None, y: str | None = None,
                     ax=None, logx: bool | None = None):
    """Lines of ``metric`` over ``x`` grouped by ``by``, or a map over ``x`` × ``y``; returns the Figure.

    A ``dev_*`` metric of a convergence sweep leaves out the reference runs (their deviation is 0 by
    definition); an axis left constant is not a group. x (y) is logarithmic when its values are
    positive and span two decades or more; y too, and always for a convergence sweep's positive metric.
    """
    from matplotlib.figure import Figure

    df = sw.table
    metric = _column(sw, metric, "metric")
    axes = sw.axis_names
    if not axes:
        raise UserError(f"{sw.path}: the sweep has no axis to plot against")
    if x is None and y is None and sw.kind == "doa":
        x, y = sw.study.get("theta") or axes[0], sw.study.get("omega") or (axes[1] if len(axes) > 1 else None)
    x = _column(sw, x or sw.attrs.get("parameter") or axes[0], "axis")
    y = _column(sw, y, "axis") if y else None
    if ax is None:
        fig = Figure(figsize=(6.4, 4.4), layout="constrained")
        ax = fig.subplots()
    else:
        fig = ax.figure
    if metric.startswith("dev_") and "is_reference" in df:  # a deviation from the reference runs: not of them
        df = df[~df["is_reference"].astype(bool)]
    vals = df[metric].astype(float)
    if y is not None:
        grid = df.assign(_m=vals).pivot_table(index=y, columns=x, values="_m", aggfunc="mean")
        mesh = ax.pcolormesh(grid.columns.to_numpy(), grid.index.to_numpy(), grid.to_numpy(), shading="auto")
        fig.colorbar(mesh, ax=ax, label=label(metric))
        ax.set_ylabel(field_label(y))
    else:
        others = ([a for a in axes if a != x and a in df and df[a].nunique() > 1] if by is None
                  else [_column(sw, by, "axis")])
        groups = df.assign(_m=vals).groupby(others, sort=False) if others else [((), df.assign(_m=vals))]
        for key, g in groups:
            g = g.sort_values(x)
            key = key if isinstance(key, tuple) else (key,)
            name = series_label(others, key)
            ax.plot(g[x], g["_m"], marker="o", ms=3, label=name or None)
        if others:
            ax.legend(fontsize="small")
        ax.set_ylabel(label(metric))
        pos = vals[np.isfinite(vals) & (vals > 0)]
        span = pos.max() / pos.min() if len(pos) > 1 else 1.0
        if len(pos) == vals.notna().sum() and (span >= 100 or (sw.kind == "convergence" and span > 1)):
            ax.set_yscale("log")  # a convergence rate reads as a slope on log-log axes
    xs = df[x]
    if logx is None:
        logx = bool(_numeric(xs) and (xs > 0).all() and xs.max() / xs.min() >= 100)
    if logx:
        ax.set_xscale("log")
    ax.set_xlabel(field_label(x))
    ax.set_title(f"{sw.name} ({sw.kind})")
    ax.grid(True, alpha=0.3)
    return fig


__all__ = ["plot_sweep_table"]
