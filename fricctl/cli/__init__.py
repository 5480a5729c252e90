"""Command-line interface (typer): the app and :func:`main` in :mod:`fricctl.cli.app`, one module per command.

This is the one place that puts the commands on the app, in the order ``fricctl --help`` lists them.
"""

from __future__ import annotations

from fricctl.cli import cache, export, identify, report, reproduce, run, schema, sweep, validate
from fricctl.cli.app import app, console, main
from fricctl.errors import Interrupted, UserError  # noqa: F401  (re-exported)

for _command in (run.run, validate.validate, schema.schema, sweep.sweep, report.report, reproduce.reproduce, export.export,
                 identify.identify):
    app.command()(_command)
app.add_typer(cache.cache_app, name="cache")


def _register_optional() -> None:
    """Kept for callers written when sweep/report were optional: every command is registered on import."""


__all__ = ["app", "console", "main"]
