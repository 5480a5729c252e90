"""What every report figure shares: the figure object, its style and size, saving (PNG plus SVG or PDF),
thinning long series."""

from __future__ import annotations

import contextlib
import contextvars
import io
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["FigureOut", "FigureStyle", "figure_style", "new_figure", "save", "safe_name", "thin", "PLOT_MAX_SAMPLES",
           "STYLES", "FORMATS"]


@dataclass
class FigureOut:
    """A written figure: base name, PNG path, vector file (SVG or PDF, None for PNG only), caption, PNG bytes
    (for the HTML)."""

    name: str
    png: Path
    vector: Path | None
    caption: str
    png_bytes: bytes = field(default=b"", repr=False)

    @property
    def svg(self) -> Path | None:
        """The SVG file, when the vector format is SVG (the default)."""
        return self.vector if self.vector is not None and self.vector.suffix == ".svg" else None


#: Figure styles: matplotlib rc settings, PNG resolution (dpi) and a scale of the default figure sizes.
#: ``notebook`` (default): screen-sized, 110 dpi; ``paper``: 75 % size, serif, small print, 300 dpi.
STYLES = {
    "notebook": ({}, 110, 1.0),
    "paper": ({"font.size": 7, "axes.titlesize": 7, "axes.labelsize": 7, "legend.fontsize": 6,
               "xtick.labelsize": 6, "ytick.labelsize": 6, "lines.linewidth": 0.9, "font.family": "serif",
               "mathtext.fontset": "dejavuserif"}, 300, 0.75),
}
#: ``--format``: the files written per figure (a PNG is always written: report.html embeds it).
FORMATS = {"png": None, "svg": "svg", "pdf": "pdf"}


@dataclass(frozen=True)
class FigureStyle:
    """How figures are drawn and written: ``style`` (a key of :data:`STYLES`), ``width`` (inches; every
    figure is scaled to it, aspect kept), ``max_height`` (inches; scaled down further to fit) and
    ``format`` (a key of :data:`FORMATS`)."""

    style: str = "notebook"
    width: float | None = None
    max_height: float | None = None
    format: str = "svg"

    def __post_init__(self):
        if self.style not in STYLES:
            raise ValueError(f"style {self.style!r}: expected one of {', '.join(STYLES)}")
        if self.format not in FORMATS:
            raise ValueError(f"format {self.format!r}: expected one of {', '.join(FORMATS)}")
        for v in (self.width, self.max_height):
            if v is not None and not (0.5 <= v <= 50):
                raise ValueError(f"figure size {v:g} in: expected 0.5 to 50 inches")

    @classmethod
    def from_options(cls, style: str = "notebook", figsize: str | None = None, fmt: str = "svg") -> "FigureStyle":
        """From the CLI's ``--style``, ``--figsize W[xH]`` and ``--format``; a bad value is a one-line UserError."""
        from fricctl.errors import UserError

        width = height = None
        if figsize:
            w, _, h = figsize.lower().replace(",", "x").partition("x")
            try:
                width, height = float(w), (float(h) if h else None)
            except ValueError:
                raise UserError(f"--figsize {figsize}: expected W or WxH in inches (e.g. 3.5 or 7x4)") from None
        try:
            return cls(style=style, width=width, max_height=height, format=fmt)
        except ValueError as exc:
            option = "--style" if "style" in str(exc) else "--format" if "format" in str(exc) else "--figsize"
            raise UserError(f"{option}: {exc}") from None

    def size(self, w: float, h: float) -> tuple[float, float]:
        """A figure's size (inches) under this style: the default ``(w, h)`` scaled, aspect kept."""
        k = self.width / w if self.width else STYLES[self.style][2]
        if self.max_height and h * k > self.max_height:
            k = self.max_height / h
        return (w * k, h * k)


_STYLE = contextvars.ContextVar("fricctl_figure_style", default=FigureStyle())


@contextlib.contextmanager
def figure_style(style: FigureStyle):
    """Draw and write the figures made inside the block with ``style``."""
    import matplotlib

    token = _STYLE.set(style)
    try:
        with matplotlib.rc_context(STYLES[style.style][0]):
            yield style
    finally:
        _STYLE.reset(token)


def new_figure(nrows=1, ncols=1, size=(8.0, 4.0), **kw):
    """A matplotlib Figure on the Agg canvas (no pyplot state) and its 2-D array of axes; ``size`` is the
    notebook-style default, scaled by the current :class:`FigureStyle`."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=_STYLE.get().size(*size), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, axes


def save(fig, fig_dir: Path, name: str, caption: str) -> FigureOut:
    """Write ``fig`` as ``<name>.png`` (+ ``.svg`` or ``.pdf``) into ``fig_dir`` (reproducible: no date metadata)."""
    style = _STYLE.get()
    fig_dir.mkdir(parents=True, exist_ok=True)
    png = fig_dir / f"{name}.png"
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=STYLES[style.style][1], metadata={"Software": None})
    data = buf.getvalue()
    png.write_bytes(data)
    fmt = FORMATS[style.format]
    vector = fig_dir / f"{name}.{fmt}" if fmt else None
    if vector is not None:
        fig.savefig(vector, format=fmt, metadata={"CreationDate": None} if fmt == "pdf" else {"Date": None})
    return FigureOut(name=name, png=png, vector=vector, caption=caption, png_bytes=data)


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
