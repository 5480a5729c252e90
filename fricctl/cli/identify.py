"""``fricctl identify``: friction parameters from measured data, with their uncertainty (docs/identify.md)."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from fricctl.errors import UserError
from fricctl.term import echo

#: Most bootstrap replicates ``--bootstrap`` takes (each refits the model; 10⁵ takes minutes already).
MAX_BOOTSTRAP = 100_000


def _end(x: float) -> str:
    return "∞" if x == float("inf") else "−∞" if x == float("-inf") else f"{x:.5g}"


def interval_text(st, i: int) -> str:
    """``[lo, hi]`` of parameter i; an end that is the bound of its range marked ``(bound)``."""
    lo, hi = st.ci_low[i], st.ci_high[i]
    rng = st.ranges[i] if st.ranges else (None, None)
    a = _end(lo) + (" (bound)" if rng[0] is not None and lo == rng[0] and st.interval_method[i] == "profile" else "")
    b = _end(hi) + (" (bound)" if rng[1] is not None and hi == rng[1] and hi != float("inf") else "")
    return f"[{a}, {b}" + (")" if hi == float("inf") else "]")


def edge_text(st, i: int) -> str:
    """``  AT LOWER BOUND, profile`` flags of parameter i (empty for a linearised interval inside its range)."""
    out = []
    if st.at_bound and st.at_bound[i]:
        out.append(f"AT {st.at_bound[i].upper()} BOUND")
    if st.interval_method and st.interval_method[i] != "linearised":
        out.append(st.interval_method[i])
    return ("  " + ", ".join(out)) if out else ""


def print_identification(ident, out: Path) -> None:
    """Each fitted model's parameters (value, standard error, 95 % interval), residual RMS and warnings."""
    from fricctl.identify.static import unit

    for note in ident.notes:
        echo(f"note: {note}")
    if ident.selection:
        echo(f"model choice (smallest {'robust BIC' if 'robust' in ident.selection['criterion'] else 'BIC'}):")
        for m, t in ident.selection["candidates"].items():
            mark = "  <- chosen" if m == ident.chosen else ""
            echo(f"  {m:<12} k={t['k']}  AIC {t['aic']:.2f}  BIC {t['bic']:.2f}{mark}")
    mf = ident.fits[ident.chosen]
    echo(f"model {mf.model}:")
    for step in mf.steps:
        st = step.fit.stats
        echo(f"  {step.name} ({step.method}): n={st.n}, residual RMS {st.rms:.4g} {step.residual_unit}, "
                   f"{step.fit.nfev} evaluations, {step.fit.wall_time:.2f} s")
        for i, n in enumerate(st.names):
            boot = ""
            if st.bootstrap and n in st.bootstrap:
                lo, hi = st.bootstrap[n]
                boot = f"  bootstrap [{lo:.5g}, {hi:.5g}]"
            echo(f"    {n:<7} {st.values[i]:12.6g} ± {st.stderr[i]:<10.3g} 95% {interval_text(st, i)} "
                 f"{unit(n)}{boot}{edge_text(st, i)}")
        if len(st.names) > 1:
            c = st.corr
            pairs = [(abs(c[i, j]), st.names[i], st.names[j], c[i, j]) for i in range(len(st.names))
                     for j in range(i + 1, len(st.names)) if c[i, j] == c[i, j]]
            if pairs:
                _, a, b, r = max(pairs)
                echo(f"    largest correlation: {a}–{b} {r:+.3f}")
        for w in st.warnings:
            echo(f"    warning: {w}")
        shares = {k: v for k, v in step.uncertainty.items() if isinstance(v, list) and len(v) == len(st.names)
                  and k != "encoder step (m)"}
        if shares:
            echo("    standard error by source: " + "; ".join(
                f"{k} " + ", ".join(f"{x:.3g}" for x in v) for k, v in shares.items()) + " (docs/identify.md § Uncertainty)")
        ex = step.extra
        if "break_points_m" in ex:  # GMS: the break points and shares of the elements
            echo("    break points Δ_i: " + ", ".join("∞" if d is None else f"{d * 1e3:.4g} mm" for d in ex["break_points_m"])
                 + f" (largest stroke {ex['largest_stroke_m'] * 1e3:.4g} mm); shares α_i: "
                 + ", ".join(f"{a:.4g}" for a in ex["shares"]) + f" (Σ {ex['shares_sum']:.6g})")
            echo(f"    C: {ex['C']}")
        if step.fixed:
            echo("    fixed from the previous step: " + ", ".join(f"{k}={v:.6g}" for k, v in step.fixed.items()))
    for note in mf.notes:
        echo(f"  note: {note}")
    echo(f"written {out}")


def identify(
    data: List[Path] = typer.Argument(..., metavar="DATA", help="CSV (header row, SI units) or fricctl run result; several "
                                      "time series: the two-step LuGre route"),
    model: str = typer.Option("auto", "--model", help="coulomb | exponential | lugre | dahl | gms | auto (smallest BIC; "
                              "dahl and gms by name only)"),
    elements: Optional[int] = typer.Option(None, "--elements", help="--model gms: number N of Maxwell-slip elements "
                                           "(1-20, default 4; the last one the spring the strokes never break)"),
    mass: Optional[float] = typer.Option(None, "--mass", help="moving mass of a time series (kg); a run file carries it"),
    output: Optional[Path] = typer.Option(None, "-o", "--output", help="FIT.yaml (default results/<data>.fit.yaml)"),
    n_boot: int = typer.Option(0, "--bootstrap", help="residual-bootstrap replicates for percentile intervals (0: none)"),
    seed: int = typer.Option(0, "--seed", help="random seed of the bootstrap"),
    intervals: str = typer.Option("auto", "--intervals", help="auto: linearised 95 % intervals, profile-likelihood "
                                  "ones for parameters at or near a bound | profile: profile likelihood for every "
                                  "parameter of the static map"),
    loss: str = typer.Option("linear", "--loss", help="linear (least squares) | soft_l1 | huber: robust to outliers "
                             "in a friction map"),
    columns: Optional[str] = typer.Option(None, "--columns", help="CSV columns of the quantities, with a unit or "
                                          "factor to SI: v=speed:mm/s,F=load*9.80665 (docs/identify.md)"),
    figure: Optional[Path] = typer.Option(None, "--figure", help="also draw the fit (F–v map, p and v with residuals) "
                                          "to this file (.png/.svg/.pdf)"),
    quiet: bool = typer.Option(False, "-q", "--quiet", help="print only the output path"),
    force: bool = typer.Option(False, "--force", help="replace an output file that is not an earlier FIT file"),
):
    """Fit friction parameters (Coulomb, Stribeck, LuGre, Dahl, GMS) to measured data; write FIT.yaml."""
    from fricctl.identify.fitfile import write_fit
    from fricctl.identify.pipeline import identify as run_identify
    from fricctl.io.paths import check_output

    if not 0 <= n_boot <= MAX_BOOTSTRAP:
        raise UserError(f"--bootstrap {n_boot}: must be between 0 and {MAX_BOOTSTRAP} (a 95 % interval needs "
                        "about 1000-10000 replicates)")
    out = output or Path("results") / f"{Path(data[0]).stem}.fit.yaml"
    for d in data:
        check_output(out, d, what="data file")
    from fricctl.io.overwrite import check_replace_file

    check_replace_file(out, "identify", "a FIT file", force)  # before the fit: a result never, another file with --force
    ident = run_identify([Path(d) for d in data], model.lower(), mass, n_boot, seed, intervals=intervals.lower(),
                         loss=loss.lower(), columns=columns, elements=elements)
    if figure is not None:
        from fricctl.report.figures.identify import plot_identification

        check_output(figure, data[0], what="data file")
        plot_identification(ident, figure)
    try:
        write_fit(out, ident)
    except OSError as exc:
        raise UserError(f"{out}: cannot write ({exc.strerror or exc}); nothing was written") from None
    if quiet:
        echo(str(out))
    else:
        print_identification(ident, out)
