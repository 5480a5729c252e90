"""``fricctl export``: a run's controller as JSON, a C99 header or a MATLAB .mat file (see docs/export.md)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Optional

import typer

from fricctl.errors import UserError
from fricctl.term import echo


def export(
    result: Path = typer.Argument(..., metavar="RESULT", help="run result file (.h5 of `fricctl run`) with an lqr or noc controller"),
    format_: str = typer.Option("json", "--format", "-f", help="json | c (C99 header) | mat (MATLAB)"),
    output: Optional[Path] = typer.Option(None, "-o", "--output",
                                          help="output file (default RESULT with .json/.h/.mat; - for stdout, json and c only)"),
    quiet: bool = typer.Option(False, "-q", "--quiet", help="print only the output path"),
    force: bool = typer.Option(False, "--force", help="replace an output file that is not an earlier export"),
    verify: bool = typer.Option(False, "--verify", help="compile the C header and close the run's sampled loop with it "
                                "(software in the loop); report the trajectory difference to the Python controller "
                                "(docs/export.md § Verify in the loop)"),
    cc: Optional[str] = typer.Option(None, "--cc", metavar="PATH", help="C compiler for --verify (default $CC, then cc, "
                                     "gcc, clang)"),
    verify_encoders: str = typer.Option("exact", "--verify-encoders", metavar="exact|run",
                                        help="encoders of the --verify loops: exact (unquantised; default) or run "
                                        "(the run's quantisation: a pass then needs bit-identical commands)"),
    verify_floor: bool = typer.Option(False, "--verify-floor", help="also run the Python loop with every command moved "
                                      "by 1 ulp: the loop's own round-off floor, reported next to the C difference"),
):
    """Export a run's state-feedback controller (gains, NOC polynomial, units, signs) for a rig."""
    from fricctl.export import FORMATS, default_output, load_controller, render, write

    fmt = format_.lower()
    if fmt not in FORMATS:
        raise UserError(f"--format {format_}: unknown format (expected one of {', '.join(FORMATS)})")
    to_stdout = output is not None and str(output) == "-"
    if to_stdout and fmt == "mat":
        raise UserError("-o -: a .mat file is binary; give a file name")
    if verify and fmt != "c":
        raise UserError(f"--verify checks the C export: use --format c (not {fmt})")
    if verify and to_stdout:
        raise UserError("--verify stores its report next to the header: give a file name, not -o -")
    if (cc is not None or verify_floor) and not verify:
        raise UserError(f"{'--cc' if cc is not None else '--verify-floor'} is an option of --verify: add --verify")
    if verify_encoders not in ("exact", "run"):
        raise UserError(f"--verify-encoders {verify_encoders}: expected exact or run")
    ctrl = load_controller(result)
    if verify:
        _export_verified(ctrl, result, output if output is not None else default_output(result, fmt), force, cc, quiet,
                         verify_encoders, verify_floor)
        return
    if to_stdout:
        sys.stdout.write(render(ctrl, fmt).decode())
        sys.stdout.flush()
        return
    out = write(ctrl, fmt, output if output is not None else default_output(result, fmt), result, force)
    if quiet:
        typer.echo(str(out))
        return
    sat = "no saturation" if ctrl.u_max is None else f"|u| <= {ctrl.u_max:g} N"
    echo(f"controller {ctrl.kind} (order {ctrl.order}, {len(ctrl.monomials()[1])} terms) on "
               f"x = [{', '.join('p - p_ref' if s == 'p' else s for s in ctrl.state_names)}], {sat}")
    echo(f"written {out}")


def _export_verified(ctrl, result: Path, out: Path, force: bool, cc, quiet: bool, encoders: str, floor: bool) -> None:
    """Check first (a missing compiler or a compile error writes nothing), then write the header and the
    report; exit 1 when the check fails (both files are kept, to look at)."""
    from fricctl.export import verify_and_write

    path, rep, rpath = verify_and_write(ctrl, out, result, force, cc, encoders=encoders, floor=floor)
    if quiet:
        typer.echo(str(path))
    else:
        echo(f"written {path}")
        echo(rep.table())
        echo(f"report {rpath}")
    if rep.status == "fail":
        raise typer.Exit(1)
