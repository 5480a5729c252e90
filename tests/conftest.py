"""Shared fixtures: call the CLI in-process and capture what a user would see."""

from __future__ import annotations

import contextlib
import io
from dataclasses import dataclass

import pytest


@dataclass
class CliResult:
    rc: int
    out: str
    err: str


def invoke(*argv) -> CliResult:
    """Run ``fricctl.cli.main(argv)`` in this process; return exit code, stdout, stderr."""
    from fricctl.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main([str(a) for a in argv])
    return CliResult(rc, out.getvalue(), err.getvalue())


@pytest.fixture
def cli():
    """``cli(*argv) -> CliResult`` (stateless, so safe inside hypothesis tests too)."""
    return invoke
