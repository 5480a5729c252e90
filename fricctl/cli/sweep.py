"""``fricctl sweep``: a parameter sweep, robustness grid or domain-of-attraction map (see :mod:`fricctl.sweep`)."""

from __future__ import annotations

import shlex
import sys
from pathlib import Path
from typing import List, Optional

import typer

from fricctl.errors import UserError
from fricctl.term import echo


def sweep(
    config: Path = typer.Argument(..., metavar="SWEEP|CONFIG", help="sweep YAML (configs/sweeps/*.yaml) or an experiment YAML used as the base"),
    output: Optional[Path] = typer.Option(None, "-o", "--output", help="result file (default results/sweeps/<name>.h5)"),
    axis: List[str] = typer.Option([], "--axis", metavar="KEY=VALUES", help="dotted.field=VALUES: linspace(a,b,n), logspace(a,b,n), [v1,v2] or v1,v2 (repeatable)"),
    zip_: List[str] = typer.Option([], "--zip", metavar="A,B", help="axes that vary together: a,b (repeatable)"),
    set_: List[str] = typer.Option([], "--set", metavar="KEY=VALUE", help="override a base field: dotted.key=value (repeatable)"),
    set_file: List[Path] = typer.Option([], "--set-file", metavar="FILE", help="merge a YAML fragment (a FIT.yaml) into the base "
                                        "config before --set (repeatable)"),
    workers: Optional[int] = typer.Option(None, "--workers", "-j", help="local process pool of N workers (0/1: in this process; default: every core for grids of 1000 points or more)"),
    dask: Optional[str] = typer.Option(None, "--dask", help="Dask scheduler ADDRESS, or local:N (LocalCluster of N processes), local-threads:N"),
    chunk: Optional[int] = typer.Option(None, "--chunk", help="points per batched chunk (default 256)"),
    fail_fast: bool = typer.Option(False, "--fail-fast", help="stop at the first point that fails or raises"),
    force: bool = typer.Option(False, "--force", help="recompute every point (ignore the journal and an existing file); replace an output "
                               "that holds a run, another sweep or a file fricctl did not write"),
    save_trajectories: bool = typer.Option(False, "--save-trajectories", help="store p, θ, v, ω, u of every point (downsampled)"),
    traj_samples: int = typer.Option(1001, "--traj-samples", help="samples per stored trajectory"),
    engine: Optional[str] = typer.Option(None, "--engine", help="auto | numba (batched compiled integrator) | scipy (one event-driven run per point)"),
    rtol: Optional[float] = typer.Option(None, "--rtol", help="tolerance of the batched (numba) integrator (default 1e-7)"),
    atol: Optional[float] = typer.Option(None, "--atol", help="absolute tolerance of the batched integrator (default 1e-9)"),
    method: Optional[str] = typer.Option(None, "--method", help="batched integrator: auto (by a stiffness estimate) | dopri5 "
                                         "(explicit) | rodas4 (implicit, stiff LuGre); docs/solvers.md"),
    convergence: Optional[str] = typer.Option(None, "--convergence", help="study: AXIS[:max|min] — deviation from the extreme point's trajectory"),
    doa: Optional[str] = typer.Option(None, "--doa", help="study: THETA_AXIS[,OMEGA_AXIS] — domain of attraction"),
    max_points: Optional[int] = typer.Option(None, "--max-points", help="refuse grids larger than this (default 200000)"),
    quiet: bool = typer.Option(False, "-q", "--quiet", help="no progress bar; print only the output path"),
    strict: bool = typer.Option(False, "--strict", help="treat warnings (options that change nothing) as errors"),
    dry_run: bool = typer.Option(False, "--dry-run", help="resolve and check every point, print the grid size, the "
                                 "engine and a time estimate; run nothing"),
):
    """Run a parameter sweep / robustness grid / domain-of-attraction map (resumable)."""
    from fricctl.sim.status import Status
    from fricctl.sweep import SweepInterrupted, SweepOptions, check_options, load_sweep, run_sweep, summary_lines

    check_options(workers, dask, traj_samples, chunk, max_points, rtol, atol, method)
    study = None
    if convergence:
        ax, _, ref = convergence.partition(":")
        if ref not in ("", "max", "min"):
            raise UserError(f"--convergence {convergence}: reference must be max or min")
        study = {"kind": "convergence", "axis": ax, "reference": ref or "max"}
    if doa:
        parts = [p.strip() for p in doa.split(",")]
        study = {"kind": "doa", "theta": parts[0], "omega": parts[1] if len(parts) > 1 else None}
    if set_file:
        from fricctl.identify.fitfile import fragment_overrides

        set_ = [expr for f in set_file for expr in fragment_overrides(f)] + list(set_)
    sw = load_sweep(config, axes_cli=axis, zip_cli=zip_, set_cli=set_, study_cli=study, max_points=max_points)
    from fricctl.cli.validate import check_sweep_options

    check_sweep_options(sw, strict)
    # its own folder: a sweep and a run of the same config (same name) never share a default file
    out = output or Path("results") / "sweeps" / f"{sw.name}.h5"
    if dry_run:
        for line in dry_run_lines(sw, engine, out):
            echo(line)
        return
    opts = SweepOptions(workers=workers, dask=dask, chunk=chunk, fail_fast=fail_fast, force=force,
                        save_trajectories=save_trajectories, traj_samples=traj_samples, engine=engine, rtol=rtol,
                        atol=atol, method=method, progress=not quiet)
    progress = (lambda s: None) if quiet else (lambda s: echo(s, err=True))
    try:
        outcome = run_sweep(sw, out, opts, echo=progress)
    except SweepInterrupted as exc:
        o = exc.outcome
        done = o.n_points - o.counts.get(Status.PENDING.value, 0)
        cmd = " ".join(shlex.quote(a) for a in ["fricctl", *sys.argv[1:]]) if sys.argv and "fricctl" in sys.argv[0] else "the same fricctl sweep command"
        echo(f"\nfricctl: interrupted: {done} of {o.n_points} points are kept (journal {out}.journal/, "
                   f"partial results in {out}); resume with: {cmd}", err=True)
        # not typer.Exit(130): cli.main() would add its generic "nothing partial was written" line
        raise SystemExit(130)
    if quiet:
        echo(str(out))
        return
    for line in summary_lines(outcome):
        echo(line)
    if (sw.study or {}).get("kind") in (None, "grid") and out.exists():
        table = grid_summary_table(out)
        if table:
            echo(table)
    echo(f"written {out}" + ("" if outcome.complete else " (incomplete: rerun the same command to finish)"))


def dry_run_lines(sw, engine: str | None, out: Path) -> list:
    """What ``--dry-run`` prints: grid shape and size, the engine of the points, a rough time estimate."""
    import math

    from fricctl.cli.reproduce import _fmt_s, _sweep_estimate
    from fricctl.sweep import resolve
    from fricctl.sweep.engines import engine_choice

    eng = engine_choice(engine or sw.batch.get("engine"), "--engine" if engine else "batch.engine")
    grid = resolve(sw)  # every point validated, as the real run does first
    batched = 0 if eng == "scipy" else sum(g >= 0 for g in grid.groups)
    if eng in ("auto", "numba"):
        try:
            import numba  # noqa: F401
            integrator = "numba (compiled Dormand–Prince)"
        except ImportError:
            integrator = "numpy (RK4)" if eng == "auto" else "numba (not installed: the run will fail)"
    else:
        integrator = {"numpy": "numpy (RK4)", "scipy": "scipy (one run per point)"}[eng]
    shape = " × ".join(f"{len(d[0])} {'+'.join(a.name for a in d)}" for d in sw.dims) or "1"
    single = grid.n - batched
    how = (f"{batched} batched with {integrator}" if batched else "") + \
        (f"{', ' if batched else ''}{single} one by one (scipy)" if single else "")
    est = _sweep_estimate(sw, math.prod(sw.shape) if sw.shape else 1)
    compile_note = ""
    if batched and eng != "scipy":
        from fricctl.experiment.batching import kernel_kinds
        from fricctl.sim.batch.compiled.build import compile_estimate

        keys, first = set(), {}
        for i, g in enumerate(grid.groups):  # one point per batch group: a group shares its structure
            if g >= 0:
                first.setdefault(g, i)
        for i in first.values():
            keys |= kernel_kinds(grid.configs[i])
        todo, secs = compile_estimate(keys)
        if todo:
            est += secs
            compile_note = f", including ≈ {_fmt_s(secs)} to compile the {', '.join(todo)} kernel(s) once"
    return [f"sweep {sw.name}: {grid.n} points ({shape}), study {(sw.study or {}).get('kind', 'none')}",
            f"engine: {eng}: {how}",
            f"expected time ≈ {_fmt_s(est)} in one process (rough{compile_note}); output {out}; nothing was run "
            "(--dry-run)"]


#: Metrics of the end-of-sweep table of a plain grid (headers from the metric registry).
GRID_SUMMARY = ("ise_position", "control_energy", "lc_amplitude")


def grid_summary_table(path: Path) -> str:
    """A short table of a finished plain grid: one row per combination of its non-numeric axes, with the
    stabilised count and the range (min … max) of the main metrics over the numeric axes."""
    import h5py

    from fricctl.analysis import registry
    from fricctl.report.tables import text_table
    from fricctl.sweep import load_table

    df = load_table(path)
    with h5py.File(path, "r") as f:
        axes = [a.decode() if isinstance(a, bytes) else str(a) for a in f.attrs.get("axis_names", [])]
    axes = [a for a in axes if a in df.columns]
    if not axes or "status" not in df.columns:
        return ""
    cats = [a for a in axes if not registry.is_numeric_column(df[a]) and df[a].nunique() > 1]
    metrics = [m for m in GRID_SUMMARY if m in df.columns]
    groups = list(df.groupby(cats)) if cats else [((), df)]
    rows = []
    for key, sub in groups:
        key = key if isinstance(key, tuple) else (key,)
        stab = int(sub["stabilized"].astype(bool).sum()) if "stabilized" in sub else 0
        cells = [registry.series_label(cats, key) or "all points", f"{stab}/{len(sub)}"]
        for m in metrics:
            v = sub[m].astype(float)
            cells.append(f"{v.min():.3g} … {v.max():.3g}" if v.notna().any() else "–")
        rows.append(cells)
    return text_table(["points", "stabilised"] + [registry.label(m) for m in metrics], rows, max_width=40)
