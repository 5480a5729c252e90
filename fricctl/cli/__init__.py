"""Command-line interface (typer).

Every user error — bad config, missing file, unreadable result — ends with one line on stderr
naming the file, the field and the problem, and exit code 2. Numerical outcomes (divergence,
solver failure) are not errors: they are written to the result with their status.
"""

from __future__ import annotations

from fricctl.errors import UserError, Interrupted  # noqa: F401  (re-exported)
import json
import os
import signal
import sys
import threading
import warnings
from pathlib import Path
from typing import List, Optional

import typer

# The matrices here are small (n ≤ a few thousand monomials); multithreaded BLAS costs 20–35 ms
# per LAPACK call on a busy 2-core machine instead of 0.5 ms. One thread unless the user says so.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="Batch experiments on friction compensation for a stabilised inverted pendulum on a cart.",
)


def fail(msg: str, code: int = 2):
    typer.echo(f"fricctl: error: {msg}", err=True)
    raise typer.Exit(code)


SUMMARY_KEYS = [
    ("status", "status", "{}"),
    ("stabilized", "stabilized", "{}"),
    ("converged", "converged to the origin", "{}"),
    ("ise_position", "∫(p_ref−p)² dt  [m² s]", "{:.6g}"),
    ("ise_angle", "∫θ² dt  [rad² s]", "{:.6g}"),
    ("cost", "cost J", "{:.6g}"),
    ("predicted_cost", "predicted V(x0)", "{:.6g}"),
    ("control_energy", "∫u² dt  [N² s]", "{:.6g}"),
    ("steady_state_error", "steady-state error [m]", "{:.4g}"),
    ("lc_amplitude", "limit cycle p  [m]", "{:.4g}"),
    ("lc_amplitude_theta", "limit cycle θ  [rad]", "{:.4g}"),
    ("lc_frequency_hz", "limit-cycle freq [Hz]", "{:.4g}"),
    ("stuck_fraction", "time stuck (fraction)", "{:.3f}"),
]


def _fmt(v, spec):
    try:
        return spec.format(v)
    except (ValueError, TypeError):
        return str(v)


def print_summary(res, out: Path) -> None:
    cfg = res.config
    c = cfg.controller
    ctrl = c.kind
    if c.kind in ("lqr", "noc"):
        ctrl += f" (order {getattr(c, 'order', 1)}, design {c.design.model}"
        ctrl += f", {res.controller.attrs.get('smoothing', 'exact')})"
    typer.echo(f"run {cfg.name}: plant {cfg.plant.kind}, friction {cfg.plant.friction.model}, controller {ctrl}, "
               f"compensator {cfg.compensator.kind}")
    s = res.sim
    typer.echo(f"solver {s.options.get('method')} rtol={s.options.get('rtol'):g} atol={s.options.get('atol'):g}: "
               f"{s.status} ({s.message}); nfev={s.nfev}, stick/slip switches={s.n_switches}; "
               f"wall: solver {s.wall_time:.2f} s, whole run {res.wall_time:.2f} s")
    w = max(len(lbl) for _, lbl, _ in SUMMARY_KEYS)
    for key, lbl, spec in SUMMARY_KEYS:
        if key in res.metrics:
            typer.echo(f"  {lbl:<{w}}  {_fmt(res.metrics[key], spec)}")
    for name, grp in res.extra.items():
        table = grp.get("table")
        if table:
            typer.echo(table)
    typer.echo(f"written {out}")


@app.command()
def run(
    config: Path = typer.Argument(..., help="YAML experiment config"),
    output: Optional[Path] = typer.Option(None, "-o", "--output", help="result file (default results/<name>.h5)"),
    set_: List[str] = typer.Option([], "--set", help="override a field: dotted.key=value (repeatable)"),
    quiet: bool = typer.Option(False, "-q", "--quiet", help="print only the output path"),
):
    """Run one experiment and write an HDF5 result."""
    from fricctl.experiment.config import load_config
    from fricctl.experiment.run import DesignError, run_experiment
    from fricctl.io.store import write_run

    cfg, _ = load_config(config, set_)
    out = output or Path("results") / f"{cfg.name}.h5"
    if out.exists() and out.is_dir():
        raise UserError(f"{out}: output path is a directory")
    try:  # refuse an unwritable output before spending the run on it
        out.parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise UserError(f"{out}: a parent of the output path is a file, not a folder") from None
    except OSError as exc:
        raise UserError(f"{out}: cannot create the output folder ({exc.strerror or exc})") from None
    if not os.access(out.parent, os.W_OK):
        raise UserError(f"{out.parent}: output folder is not writable")
    if out.exists() and out.resolve() == Path(config).resolve():
        raise UserError(f"{out}: the output path is the config file itself")
    try:
        res = run_experiment(cfg)
        write_run(out, res)
    except DesignError as exc:
        raise UserError(f"{config}: {exc}") from None
    except MemoryError:
        raise UserError(f"{config}: not enough memory for this run (simulation.t_final/dt_save too large?)") from None
    except OSError as exc:
        raise UserError(f"{out}: cannot write the result ({exc.strerror or exc}); nothing was written under this name") from None
    except KeyboardInterrupt:
        kept = "the previous result there is unchanged" if out.exists() else "nothing was written"
        raise Interrupted(f"interrupted; {out}: {kept} (a run is not resumable: rerun the same command)") from None
    if quiet:
        typer.echo(str(out))
    else:
        print_summary(res, out)


@app.command()
def validate(
    config: Path = typer.Argument(..., help="YAML experiment config"),
    set_: List[str] = typer.Option([], "--set", help="override a field: dotted.key=value"),
):
    """Check a config (no simulation); print one line on success. `fricctl schema --markdown` lists every field."""
    from fricctl.experiment.config import load_config

    cfg, _ = load_config(config, set_)
    typer.echo(f"{config}: ok ({cfg.plant.kind}, friction {cfg.plant.friction.model}, controller {cfg.controller.kind})")


@app.command()
def schema(markdown: bool = typer.Option(False, "--markdown", help="print the field reference as Markdown")):
    """Print the JSON Schema of experiment configs (or the Markdown field reference)."""
    from fricctl.experiment.config import config_reference_markdown, json_schema

    if markdown:
        typer.echo(config_reference_markdown())
    else:
        typer.echo(json.dumps(json_schema(), indent=2))


def _register_optional():
    """Commands that live in their own modules (sweep, report, reproduce)."""
    for mod in ("cli.sweep", "cli.report"):
        try:
            __import__(f"fricctl.{mod}")
        except ModuleNotFoundError as exc:
            if exc.name != f"fricctl.{mod}":
                raise


def main(argv: list[str] | None = None) -> int:
    installed, prev_term = _sigterm_as_interrupt()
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
        if rc != 2:  # an error exit stays one line
            _echo_warnings(caught if "caught" in locals() else [])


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
    try:  # the heavy imports (scipy, sympy) take seconds: Ctrl-C during them is an interrupt too
        from fricctl.experiment.config import ConfigError
        from fricctl.io.store import ResultFileError

        _register_optional()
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
    except (ConfigError, UserError, ResultFileError) as exc:
        typer.echo(f"fricctl: error: {exc}", err=True)
        return 2
    except typer.Exit as exc:
        return exc.exit_code
    except typer.Abort:
        typer.echo("fricctl: aborted", err=True)
        return 130
    except Interrupted as exc:
        typer.echo(f"fricctl: {exc}", err=True)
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


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
