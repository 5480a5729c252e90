"""``fricctl report``: summary table, figures, report.md and report.html from result files."""

from __future__ import annotations

from pathlib import Path
from typing import List

import typer

from fricctl.cli.reproduce import QUICK_DOA_POINTS, discover_configs  # noqa: F401  (moved; kept importable here)
from fricctl.errors import UserError


def report(
    results: List[Path] = typer.Argument(..., help="run/sweep result files (.h5) or folders of them"),
    output: Path = typer.Option(Path("results/report"), "-o", "--output", help="output folder (default results/report)"),
    title: str = typer.Option("fricctl report", "--title", help="report title"),
):
    """Summary table, figures, report.md and self-contained report.html from result files."""
    from fricctl.report import build_report, collect

    col = collect(results)  # read first: nothing is written for inputs without a readable result
    if not col.runs and not col.sweeps:
        raise UserError(f"{', '.join(map(str, results))}: no readable fricctl results found")
    build_report(results, output, title=title, echo=typer.echo, collection=col)
