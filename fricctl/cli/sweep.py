"""``fricctl sweep``: a parameter sweep, robustness grid or domain-of-attraction map (see :mod:`fricctl.sweep`)."""

from __future__ import annotations

import shlex
import sys
from pathlib import Path
from typing import List, Optional

import typer

from fricctl.errors import UserError


def sweep(
    config: Path = typer.Argument(..., help="sweep YAML (configs/sweeps/*.yaml) or an experiment YAML used as the base"),
    output: Optional[Path] = typer.Option(None, "-o", "--output", help="result file (default results/<name>.h5)"),
    axis: List[str] = typer.Option([], "--axis", help="dotted.field=VALUES: linspace(a,b,n), logspace(a,b,n), [v1,v2] or v1,v2 (repeatable)"),
    zip_: List[str] = typer.Option([], "--zip", help="axes that vary together: a,b (repeatable)"),
    set_: List[str] = typer.Option([], "--set", help="override a base field: dotted.key=value (repeatable)"),
    workers: int = typer.Option(0, "--workers", "-j", help="local process pool of N workers (0/1: in this process)"),
    dask: Optional[str] = typer.Option(None, "--dask", help="Dask scheduler ADDRESS, or local:N (LocalCluster of N processes), local-threads:N"),
    chunk: Optional[int] = typer.Option(None, "--chunk", help="points per batched chunk (default 256)"),
    fail_fast: bool = typer.Option(False, "--fail-fast", help="stop at the first point that fails or raises"),
    force: bool = typer.Option(False, "--force", help="recompute every point (ignore the journal and an existing file)"),
    save_trajectories: bool = typer.Option(False, "--save-trajectories", help="store p, θ, v, ω, u of every point (downsampled)"),
    traj_samples: int = typer.Option(1001, "--traj-samples", help="samples per stored trajectory"),
    engine: Optional[str] = typer.Option(None, "--engine", help="auto | numba (batched compiled integrator) | scipy (one event-driven run per point)"),
    rtol: Optional[float] = typer.Option(None, "--rtol", help="tolerance of the batched (numba) integrator (default 1e-7)"),
    atol: Optional[float] = typer.Option(None, "--atol", help="absolute tolerance of the batched integrator (default 1e-9)"),
    convergence: Optional[str] = typer.Option(None, "--convergence", help="study: AXIS[:max|min] — deviation from the extreme point's trajectory"),
    doa: Optional[str] = typer.Option(None, "--doa", help="study: THETA_AXIS[,OMEGA_AXIS] — domain of attraction"),
    max_points: Optional[int] = typer.Option(None, "--max-points", help="refuse grids larger than this (default 200000)"),
    quiet: bool = typer.Option(False, "-q", "--quiet", help="no progress bar; print only the output path"),
):
    """Run a parameter sweep / robustness grid / domain-of-attraction map (resumable)."""
    from fricctl.sim.status import Status
    from fricctl.sweep import SweepInterrupted, SweepOptions, check_options, load_sweep, run_sweep, summary_lines

    check_options(workers, dask, traj_samples, chunk, max_points)
    study = None
    if convergence:
        ax, _, ref = convergence.partition(":")
        if ref not in ("", "max", "min"):
            raise UserError(f"--convergence {convergence}: reference must be max or min")
        study = {"kind": "convergence", "axis": ax, "reference": ref or "max"}
    if doa:
        parts = [p.strip() for p in doa.split(",")]
        study = {"kind": "doa", "theta": parts[0], "omega": parts[1] if len(parts) > 1 else None}
    sw = load_sweep(config, axes_cli=axis, zip_cli=zip_, set_cli=set_, study_cli=study, max_points=max_points)
    out = output or Path("results") / f"{sw.name}.h5"
    opts = SweepOptions(workers=workers, dask=dask, chunk=chunk, fail_fast=fail_fast, force=force,
                        save_trajectories=save_trajectories, traj_samples=traj_samples, engine=engine, rtol=rtol,
                        atol=atol, progress=not quiet)
    echo = (lambda s: None) if quiet else (lambda s: typer.echo(s, err=True))
    try:
        outcome = run_sweep(sw, out, opts, echo=echo)
    except SweepInterrupted as exc:
        o = exc.outcome
        done = o.n_points - o.counts.get(Status.PENDING.value, 0)
        cmd = " ".join(shlex.quote(a) for a in ["fricctl", *sys.argv[1:]]) if sys.argv and "fricctl" in sys.argv[0] else "the same fricctl sweep command"
        typer.echo(f"\nfricctl: interrupted: {done} of {o.n_points} points are kept (journal {out}.journal/, "
                   f"partial results in {out}); resume with: {cmd}", err=True)
        # not typer.Exit(130): cli.main() would add its generic "nothing partial was written" line
        raise SystemExit(130)
    if quiet:
        typer.echo(str(out))
        return
    for line in summary_lines(outcome):
        typer.echo(line)
    typer.echo(f"written {out}" + ("" if outcome.complete else " (incomplete: rerun the same command to finish)"))
