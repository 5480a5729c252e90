"""``fricctl report``: summary table, figures, report.md and report.html from result files."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from fricctl.cli.reproduce import QUICK_DOA_POINTS, discover_configs  # noqa: F401  (moved; kept importable here)
from fricctl.errors import UserError
from fricctl.term import echo
from fricctl.io.paths import check_output_folder

STYLE_OPTION = typer.Option("notebook", "--style", help="figure style: notebook (screen, 110 dpi) or paper "
                            "(75 % size, serif, small print, 300 dpi)")
FIGSIZE_OPTION = typer.Option(None, "--figsize", help="figure width in inches, W (aspect kept), or WxH (H: the "
                              "largest height)")
FORMAT_OPTION = typer.Option("svg", "--format", help="file per figure besides the PNG: svg, pdf, or png (PNG only)")


def report(
    results: List[Path] = typer.Argument(..., metavar="RESULT", help="run/sweep result files (.h5), FIT.yaml files of `fricctl identify`, or folders of them"),
    output: Path = typer.Option(Path("results/report"), "-o", "--output", help="output folder (default results/report)"),
    title: str = typer.Option("fricctl report", "--title", help="report title"),
    style: str = STYLE_OPTION,
    figsize: Optional[str] = FIGSIZE_OPTION,
    format_: str = FORMAT_OPTION,
):
    """Summary table, figures, report.md and self-contained report.html from result files."""
    from fricctl.report import FigureStyle, build_report, collect

    fig_style = FigureStyle.from_options(style, figsize, format_)
    col = collect(results)  # read first: nothing is written for inputs without a readable result
    if not col.runs and not col.sweeps and not col.fits:
        raise UserError(f"{', '.join(map(str, results))}: no readable fricctl results found")
    check_output_folder(output)  # a file, an unwritable or uncreatable folder: one line before any figure
    try:
        build_report(results, output, title=title, echo=echo, collection=col, style=fig_style)
    except OSError as exc:  # a full disk or a folder made read-only meanwhile: the inputs are untouched
        where = exc.filename or output
        raise UserError(f"{where}: cannot write the report ({exc.strerror or exc}); the result files are "
                        "unchanged, rerun when it can be written") from None

