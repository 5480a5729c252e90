"""Command-line interface (typer): the app and :func:`main` in :mod:`fricctl.cli.app`, one module per command.

This is the one place that puts the commands on the app, in the order ``fricctl --help`` lists them.
"""

from __future__ import annotations

import os

# One BLAS thread unless the user says so. The matrices here are small (n ≤ a few thousand monomials);
# multithreaded BLAS costs 20–35 ms per LAPACK call on a busy 2-core machine instead of 0.5 ms. And the numbers
# depend on it: the AAD's identification fit over a window of 15 000 samples or more (configs/lugre_aad.yaml)
# differs at round-off between one and two threads, and the adapted run after it by up to 1e-5 relative.
# OpenBLAS reads the variable once, when numpy is first imported: so it is set here, before any command module
# is imported (none of them imports numpy at import time: tests/test_api.py::test_import_fricctl_is_light).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from fricctl.cli import cache, export, identify, report, reproduce, run, schema, sweep, tune, validate
from fricctl.cli.app import app, console, main
from fricctl.errors import Interrupted, UserError  # noqa: F401  (re-exported)

for _command in (run.run, validate.validate, schema.schema, sweep.sweep, report.report, reproduce.reproduce, export.export,
                 identify.identify, tune.tune):
    app.command()(_command)
app.add_typer(cache.cache_app, name="cache")


def _register_optional() -> None:
    """Kept for callers written when sweep/report were optional: every command is registered on import."""


__all__ = ["app", "console", "main"]
