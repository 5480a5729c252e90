"""``fricctl run``: one experiment → one HDF5 result, and the summary printed after it."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from fricctl.analysis.registry import fmt, label
from fricctl.errors import DesignError, Interrupted, UserError
from fricctl.experiment.roundoff import FOOTNOTE, flagged_keys
from fricctl.io.paths import check_output

#: Metrics printed after a run, in this order, with their number format (labels: fricctl.analysis.registry).
SUMMARY_FORMATS = [
    ("status", "{}"),
    ("stabilized", "{}"),
    ("converged", "{}"),
    ("ise_position", "{:.6g}"),
    ("ise_angle", "{:.6g}"),
    ("cost", "{:.6g}"),
    ("predicted_cost", "{:.6g}"),
    ("control_energy", "{:.6g}"),
    ("steady_state_error", "{:.4g}"),
    ("lc_amplitude", "{:.4g}"),
    ("lc_amplitude_theta", "{:.4g}"),
    ("lc_frequency_hz", "{:.4g}"),
    ("stuck_fraction", "{:.3f}"),
]


def print_summary(res, out: Path) -> None:
    """What ran (plant, friction, controller, solver) and its metrics, one per line."""
    cfg = res.config
    c = cfg.controller
    ctrl = c.kind
    if c.kind in ("lqr", "noc"):
        ctrl += f" (order {getattr(c, 'order', 1)}, design {c.design.model}"
        ctrl += f", {res.controller.attrs.get('smoothing', 'exact')})"
    typer.echo(f"run {cfg.name}: plant {cfg.plant.kind}, friction {cfg.plant.friction.model}, controller {ctrl}, "
               f"compensator {cfg.compensator_label}")
    s = res.sim
    typer.echo(f"solver {s.options.get('method')} rtol={s.options.get('rtol'):g} atol={s.options.get('atol'):g}: "
               f"{s.status} ({s.message}); nfev={s.nfev}, stick/slip switches={s.n_switches}; "
               f"wall: solver {s.wall_time:.2f} s, whole run {res.wall_time:.2f} s")
    shown = [(key, spec) for key, spec in SUMMARY_FORMATS if key in res.metrics]
    w = max((len(label(key)) for key, _ in shown), default=0)
    ro = res.extra.get("roundoff", {}).get("attrs", {})
    flagged = flagged_keys(ro)  # tail metrics set by round-off (fricctl.experiment.roundoff): marked ≈
    for key, spec in shown:
        typer.echo(f"  {label(key):<{w}}  {fmt(res.metrics[key], spec)}{'  ≈' if key in flagged else ''}")
    if flagged:
        typer.echo("  " + FOOTNOTE.format(a=ro["rtol_run"], b=ro["rtol_check"]))
    for name, grp in res.extra.items():
        table = grp.get("table")
        if table:
            typer.echo(table)
        if grp.get("warning"):
            typer.echo(f"warning: {grp['warning']}")
    typer.echo(f"written {out}")


def run(
    config: Path = typer.Argument(..., help="YAML experiment config"),
    output: Optional[Path] = typer.Option(None, "-o", "--output", help="result file (default results/<name>.h5)"),
    set_: List[str] = typer.Option([], "--set", help="override a field: dotted.key=value (repeatable)"),
    set_file: List[Path] = typer.Option([], "--set-file", help="merge a YAML fragment (e.g. a FIT.yaml of "
                                        "`fricctl identify`; its `fit` section is skipped) before --set (repeatable)"),
    quiet: bool = typer.Option(False, "-q", "--quiet", help="print only the output path"),
    strict: bool = typer.Option(False, "--strict", help="treat warnings (options that change nothing) as errors"),
):
    """Run one experiment and write an HDF5 result."""
    from fricctl.cli.validate import warn
    from fricctl.experiment.config import load_config
    from fricctl.experiment.run import run_experiment
    from fricctl.io.lock import exclusive
    from fricctl.io.store import write_run

    merged = list(set_)
    if set_file:  # imported only when used: the interrupt window of a plain run stays as it was
        from fricctl.identify.fitfile import fragment_overrides

        merged = [expr for f in set_file for expr in fragment_overrides(f)] + merged
    cfg, _ = load_config(config, merged, strict=strict, warn=warn)
    out = output or Path("results") / f"{cfg.name}.h5"
    check_output(out, config)
    try:
        with exclusive(out):  # one writer per output: a second run on it stops at once (its pid named)
            res = run_experiment(cfg)
            write_run(out, res)
    except DesignError as exc:
        raise UserError(f"{config}: {exc}") from None
    except MemoryError:
        raise UserError(f"{config}: not enough memory for this run (simulation.t_final/dt_save or rig.sampling.rate_hz too large?)") from None
    except OSError as exc:
        raise UserError(f"{out}: cannot write the result ({exc.strerror or exc}); nothing was written under this name") from None
    except KeyboardInterrupt:
        kept = "the previous result there is unchanged" if out.exists() else "nothing was written"
        raise Interrupted(f"interrupted; {out}: {kept} (a run is not resumable: rerun the same command)") from None
    if quiet:
        typer.echo(str(out))
    else:
        print_summary(res, out)
