"""Shared fixtures: call the CLI in-process and capture what a user would see."""

from __future__ import annotations

import contextlib
import io
import os
import signal
from dataclasses import dataclass
from pathlib import Path

import pytest

# Output is fitted to the terminal's width (fricctl.term): the tests read it at the width of a pipe, whatever
# COLUMNS the developer's shell or a test runner (pytest-xdist's workers) exports.
os.environ["COLUMNS"] = "100"

# The interrupt tests send SIGINT to fricctl processes they start. A suite started with SIGINT ignored (a
# background job of a non-interactive shell, nohup) passes SIG_IGN on to every child, whose Python then
# never raises KeyboardInterrupt: those tests would see a finished run instead of an interrupted one. A
# handler (not SIG_IGN) here makes the children start with the default disposition again.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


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


RUN_DATASETS = ("config", "timeseries/time", "timeseries/state", "timeseries/u", "timeseries/u_controller",
                "timeseries/u_compensator", "timeseries/friction", "timeseries/stuck")


def check_complete_run(path) -> dict:
    """Open a run file as a user's reader would and check the whole layout; return /metrics and /solver attrs."""
    from fricctl.io.store import open_result, read_attrs

    with open_result(path, expect="run") as f:
        for name in RUN_DATASETS:
            assert name in f, f"{path}: missing {name}"
        n = f["timeseries/time"].shape[0]
        for name in RUN_DATASETS[2:]:
            assert f[name].shape[0] == n, f"{path}: {name} has {f[name].shape[0]} rows, time has {n}"
        for grp in ("controller", "metrics", "solver"):
            assert grp in f, f"{path}: missing /{grp}"
        met, sol = read_attrs(f["metrics"]), read_attrs(f["solver"])
    assert "stabilized" in met and "status" in sol and "message" in sol
    return {"metrics": met, "solver": sol}


@pytest.fixture
def complete_run():
    """``complete_run(path) -> {"metrics": ..., "solver": ...}`` or an AssertionError."""
    return check_complete_run


# ------------------------------------------------------------------ one worker per shared module fixture

@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """Under pytest-xdist (``--dist loadgroup``, pyproject's addopts) the tests of a module that share one of
    its module-scoped fixtures (a tune, a sweep, a report computed once) go to one worker: with plain ``load``
    scheduling each of the two workers computed the fixture again (``tests/test_tune.py``'s tune twice, 18 s
    each). Autouse module fixtures (bookkeeping) do not group. Tests without such a fixture are spread as before."""
    for item in items:
        info = getattr(item, "_fixtureinfo", None)
        if info is None or item.get_closest_marker("xdist_group"):
            continue
        for name in info.names_closure:
            defs = info.name2fixturedefs.get(name) or ()
            d = defs[-1] if defs else None
            if d is None or d.scope != "module" or getattr(d, "_autouse", False) or not str(d.baseid).endswith(".py"):
                continue
            item.add_marker(pytest.mark.xdist_group(d.baseid))
            break


# ------------------------------------------------------------------ the suite writes only to temporary folders

#: Files the test tools themselves keep in the checkout (caches); anything else new is a test writing there.
_TOOL_CACHES = ("__pycache__", ".pytest_cache", ".hypothesis", ".egg-info", ".benchmarks")


def _checkout_status(root) -> set | None:
    """New paths of ``git status --porcelain --ignored`` (untracked ``??`` and ignored ``!!``), None outside git.

    Modified tracked files are left out: a developer may edit while the suite runs."""
    import subprocess

    try:
        out = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--ignored", "--untracked-files=all"],
                             capture_output=True, text=True, timeout=60, check=True).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    return {ln[3:] for ln in out.splitlines() if ln[:2] in ("??", "!!") and not any(c in ln for c in _TOOL_CACHES)}


def _checkout_root():
    return Path(__file__).resolve().parent.parent


def _whole_suite(config) -> bool:
    """A run of the whole suite (no file or test named), not a developer's single file."""
    root = _checkout_root()
    args = [a for a in config.args if not a.startswith("-")]
    return all(Path(a).resolve() in (root, root / "tests") for a in args) if args else True


def _precompile(config) -> None:
    """Compile the batched integrator's missing kernels first, all at once (one child process per core),
    instead of one after another inside the first tests that need them: on a fresh machine that is
    about 80 s instead of 150 s (benchmarks/compile_time.py). ``FRICCTL_TEST_PRECOMPILE=0`` skips it."""
    if os.environ.get("FRICCTL_TEST_PRECOMPILE", "1") == "0" or hasattr(config, "workerinput"):
        return
    if not _whole_suite(config):
        return
    from fricctl.sim.batch.compiled import build

    keys = list(build.KINDS)  # every kind, the implicit method's too
    if build.missing([build.KINDS[k] for k in keys]):
        build.prepare(keys)


def pytest_sessionstart(session):
    session.config._fricctl_status_before = _checkout_status(_checkout_root())
    _precompile(session.config)


def pytest_sessionfinish(session, exitstatus):
    """After the suite: nothing new in the checkout (results/, report folders, stray files); else the run fails."""
    before = getattr(session.config, "_fricctl_status_before", None)
    if before is None or getattr(session.config.option, "collectonly", False):
        return
    after = _checkout_status(_checkout_root())
    new = sorted((after or set()) - before)
    if new:
        import sys

        sys.stderr.write("\nthe test suite wrote into the checkout (tests must write only to temporary folders):\n"
                         + "".join(f"  {p}\n" for p in new[:20]))
        session.exitstatus = 1
