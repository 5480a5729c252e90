"""The ``fricctl`` command: the typer app, :func:`main`, and how errors and interrupts end a command.

Every user error — bad config, missing file, unreadable result — is a :class:`fricctl.errors.FricctlError`
and ends with one line on stderr naming the file, the field and the problem, and exit code 2. An
interrupt (Ctrl-C, SIGTERM) ends with one line and exit code 130. Numerical outcomes (divergence,
solver failure) are not errors: they are written to the result with their status.

The commands live one per module (:mod:`fricctl.cli.run`, ``validate``, ``schema``, ``sweep``,
``report``, ``reproduce``) and are registered on :data:`app` by importing :mod:`fricctl.cli`.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import warnings

import typer

from fricctl.errors import FricctlError, Interrupted

# BLAS runs on one thread unless the user says so: set in fricctl/cli/__init__.py, before any command module
# is imported (numpy reads it once, when it is first imported).

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    help="Batch experiments on friction compensation for a stabilised inverted pendulum on a cart.",
)


def _print_version(value: bool) -> None:
    if value:
        from fricctl import __version__

        typer.echo(f"fricctl {__version__}")
        raise typer.Exit(0)


@app.callback()
def _options(
    version: bool = typer.Option(False, "--version", help="print the version and exit", is_eager=True,
                                 callback=_print_version),
):
    """Batch experiments on friction compensation for a stabilised inverted pendulum on a cart."""


def _redeliver_interrupts(prev):
    """A ``sys.unraisablehook`` that re-delivers an interrupt Python could not raise where the signal landed.

    Ctrl-C and SIGTERM raise KeyboardInterrupt wherever the main thread is; inside a callback that cannot
    propagate it (a finaliser, a weakref callback, numba's compile callbacks) Python prints "Exception ignored
    … KeyboardInterrupt" and goes on, so the run would ignore the user's interrupt and still print a traceback.
    This hook interrupts the main thread again instead, 10 ms later from another thread (raised at once, in the
    hook, it would be swallowed too): the KeyboardInterrupt then comes at a point that can raise it."""
    import _thread

    def hook(unraisable):
        if unraisable.exc_type is not None and issubclass(unraisable.exc_type, KeyboardInterrupt):
            threading.Timer(0.01, _thread.interrupt_main).start()
            return
        prev(unraisable)

    return hook


def main(argv: list[str] | None = None) -> int:
    """Run ``fricctl`` with ``argv`` (default ``sys.argv[1:]``); return the exit code (0, 2 user error, 130 interrupt)."""
    installed, prev_term = _sigterm_as_interrupt()
    prev_hook = sys.unraisablehook
    if installed and signal.getsignal(signal.SIGINT) is signal.default_int_handler:  # the main thread, Ctrl-C as usual
        sys.unraisablehook = _redeliver_interrupts(prev_hook)
    rc = 1
    try:
        # numpy/scipy warnings would print source lines on stderr: record them (the filters in
        # force still decide which are shown) and print them as one line each afterwards
        with warnings.catch_warnings(record=True) as caught:
            rc = _main(argv)
        return rc
    finally:
        if installed:
            signal.signal(signal.SIGTERM, prev_term if prev_term is not None else signal.SIG_DFL)
        sys.unraisablehook = prev_hook
        if rc != 2:  # an error exit stays one line
            _echo_warnings(caught if "caught" in locals() else [])


def console() -> None:
    """The ``fricctl`` command (console script, ``python -m fricctl``): :func:`main`, then a quick exit.

    When :func:`main` returns, every file it wrote is closed and every pool shut down; what an ordinary
    exit does next is tear down each imported module (numba, sympy, scipy, pydantic: 0.3 s here, for a
    command that may take 5). This exit runs what an ordinary one runs first, in its order: the threads'
    exit hooks, which join a process pool's workers (``threading._shutdown``), and the ``atexit``
    handlers; then it flushes the standard streams and ends the process with main's exit code. Callers
    of :func:`main` (tests, the Python API) keep the ordinary exit.
    """
    import atexit
    import sys

    rc = main()
    try:
        shutdown = getattr(threading, "_shutdown", None)  # CPython's, as the interpreter's exit calls it
        if shutdown is None:
            sys.exit(rc)
        shutdown()
        atexit._run_exitfuncs()
        sys.stdout.flush()
        sys.stderr.flush()
    except BaseException:  # noqa: BLE001 - anything unexpected: the ordinary exit
        sys.exit(rc)
    os._exit(rc)


def _echo_warnings(caught) -> None:
    """Each distinct warning once, as one line (numerical warnings of a diverging run are expected)."""
    seen = []
    for w in caught:
        line = f"{w.category.__name__}: {str(w.message).splitlines()[0] if str(w.message) else ''}"
        if line not in seen:
            seen.append(line)
    for line in seen[:5]:
        typer.echo(f"fricctl: warning: {line}", err=True)
    if len(seen) > 5:
        typer.echo(f"fricctl: warning: ({len(seen) - 5} more kinds of warning)", err=True)


def _sigterm_as_interrupt():
    """SIGTERM (kill, timeout, a scheduler) cleans up like Ctrl-C: temp files removed, message."""
    if threading.current_thread() is not threading.main_thread():
        return False, None

    def handler(signum, frame):
        raise KeyboardInterrupt

    try:
        return True, signal.signal(signal.SIGTERM, handler)
    except (ValueError, OSError):
        return False, None


def _main(argv: list[str] | None) -> int:
    try:  # the heavy imports (pydantic, numpy, h5py) take a second: Ctrl-C during them is an interrupt too
        import fricctl.experiment.config  # noqa: F401
        import fricctl.io.store  # noqa: F401
    except KeyboardInterrupt:
        typer.echo("fricctl: interrupted while starting; nothing was written", err=True)
        return 130
    try:
        # typer (non-standalone) turns Ctrl-C and typer.Exit(n) into a *returned* exit code
        rv = app(args=argv, standalone_mode=False)
        if isinstance(rv, int) and not isinstance(rv, bool) and rv != 0:
            if rv == 130:
                raise KeyboardInterrupt
            return rv
    except Interrupted as exc:
        typer.echo(f"fricctl: {exc}", err=True)
        return 130
    except FricctlError as exc:
        typer.echo(f"fricctl: error: {exc}", err=True)
        return 2
    except typer.Exit as exc:
        return exc.exit_code
    except typer.Abort:
        typer.echo("fricctl: aborted", err=True)
        return 130
    except KeyboardInterrupt:
        typer.echo("fricctl: interrupted", err=True)
        return 130
    except Exception as exc:  # click usage errors and the like
        if not _is_click_exception(exc):
            raise
        if type(exc).__name__ == "NoArgsIsHelpError":  # bare `fricctl`: show the help
            exc.show()
            return exc.exit_code
        ctx = getattr(exc, "ctx", None)
        sub = f" {ctx.info_name}" if ctx is not None and ctx.parent is not None else ""
        hint = f" (see `fricctl{sub} --help`)" if exc.exit_code == 2 else ""
        typer.echo(f"fricctl: error: {exc.format_message()}{hint}", err=True)
        return exc.exit_code
    return 0


def _is_click_exception(exc) -> bool:
    """Click's exceptions — typer ≥ 0.16 vendors click as ``typer._click``, so check both."""
    classes = []
    for mod in ("click.exceptions", "typer._click.exceptions"):
        try:
            classes.append(__import__(mod, fromlist=["ClickException"]).ClickException)
        except (ImportError, AttributeError):
            pass
    return isinstance(exc, tuple(classes))
