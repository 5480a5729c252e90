"""``fricctl report``: summary table, figures, report.md and report.html from result files."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from fricctl.cli.reproduce import QUICK_DOA_POINTS, discover_configs  # noqa: F401  (moved; kept importable here)
from fricctl.errors import UserError


def report(
    results: List[Path] = typer.Argument(..., help="run/sweep result files (.h5) or folders of them"),
    output: Path = typer.Option(Path("results/report"), "-o", "--output", help="output folder (default results/report)"),
    title: str = typer.Option("fricctl report", "--title", help="report title"),
    style: str = typer.Option("notebook", "--style", help="figure style: notebook (screen, 110 dpi) or paper "
                              "(75 % size, serif, small print, 300 dpi)"),
    figsize: Optional[str] = typer.Option(None, "--figsize", help="figure width in inches, W (aspect kept), or "
                                          "WxH (H: the largest height)"),
    format_: str = typer.Option("svg", "--format", help="file per figure besides the PNG: svg, pdf, or png (PNG only)"),
):
    """Summary table, figures, report.md and self-contained report.html from result files."""
    from fricctl.report import build_report, collect

    fig_style = figure_style_option(style, figsize, format_)
    col = collect(results)  # read first: nothing is written for inputs without a readable result
    if not col.runs and not col.sweeps:
        raise UserError(f"{', '.join(map(str, results))}: no readable fricctl results found")
    build_report(results, output, title=title, echo=typer.echo, collection=col, style=fig_style)


def figure_style_option(style: str, figsize: str | None, fmt: str):
    """The :class:`~fricctl.report.figures.base.FigureStyle` of ``--style``, ``--figsize`` and ``--format``."""
    from fricctl.report.figures.base import FigureStyle

    width = height = None
    if figsize:
        w, _, h = figsize.lower().replace(",", "x").partition("x")
        try:
            width, height = float(w), (float(h) if h else None)
        except ValueError:
            raise UserError(f"--figsize {figsize}: expected W or WxH in inches (e.g. 3.5 or 7x4)") from None
    try:
        return FigureStyle(style=style, width=width, max_height=height, format=fmt)
    except ValueError as exc:
        option = "--style" if "style" in str(exc) else "--format" if "format" in str(exc) else "--figsize"
        raise UserError(f"{option}: {exc}") from None
