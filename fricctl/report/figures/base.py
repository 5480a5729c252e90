"""What every report figure shares: the figure object, saving as PNG + SVG, thinning long series."""

from __future__ import annotations

import io
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["FigureOut", "new_figure", "save", "safe_name", "thin", "PLOT_MAX_SAMPLES"]


@dataclass
class FigureOut:
    """A written figure: base name, PNG and SVG paths, caption, PNG bytes (for the HTML)."""

    name: str
    png: Path
    svg: Path
    caption: str
    png_bytes: bytes = field(default=b"", repr=False)


def new_figure(nrows=1, ncols=1, size=(8.0, 4.0), **kw):
    """A matplotlib Figure on the Agg canvas (no pyplot state) and its 2-D array of axes."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, axes


def save(fig, fig_dir: Path, name: str, caption: str) -> FigureOut:
    """Write ``fig`` as ``<name>.png`` and ``.svg`` into ``fig_dir`` (reproducible: no date metadata)."""
    fig_dir.mkdir(parents=True, exist_ok=True)
    png, svg = fig_dir / f"{name}.png", fig_dir / f"{name}.svg"
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, metadata={"Software": None})
    data = buf.getvalue()
    png.write_bytes(data)
    fig.savefig(svg, format="svg", metadata={"Date": None})
    return FigureOut(name=name, png=png, svg=svg, caption=caption, png_bytes=data)


def safe_name(name: str) -> str:
    """``name`` reduced to a file-name stem."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_") or "fig"


#: time series are drawn with at most this many samples (every k-th sample; the files keep all)
PLOT_MAX_SAMPLES = 6000


def thin(t, y, n: int = PLOT_MAX_SAMPLES):
    """Every k-th sample of (t, y) so that at most about ``n`` are drawn; the last sample is kept."""
    t, y = np.asarray(t), np.asarray(y)
    if t.size <= n:
        return t, y
    k = int(math.ceil(t.size / n))
    idx = np.r_[np.arange(0, t.size, k), t.size - 1] if (t.size - 1) % k else np.arange(0, t.size, k)
    return t[idx], y[idx]
