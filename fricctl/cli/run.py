"""``fricctl run``: one experiment → one HDF5 result, and the summary printed after it."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import List, Optional

import typer

from fricctl.analysis.registry import fmt, label
from fricctl.errors import DesignError, Interrupted, UserError
from fricctl.experiment.controllers import registry as controllers
from fricctl.experiment.roundoff import FOOTNOTE, flagged_keys
from fricctl.io.overwrite import check_replace
from fricctl.io.paths import check_output
from fricctl.term import echo

#: Metrics printed after a stabilisation run (the cart-pole), in this order, with their number format
#: (labels: fricctl.analysis.registry).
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

#: Metrics printed after a block or locked-cart run (identification experiments, friction benchmarks): there
#: is no pendulum to stabilise nor a reference to hold, so what the friction did: how far and how hard.
MOTION_FORMATS = [
    ("status", "{}"),
    ("max_abs_position", "{:.4g}"),
    ("final_position", "{:.4g}"),
    ("peak_force", "{:.4g}"),
    ("control_energy", "{:.6g}"),
    ("stuck_fraction", "{:.3f}"),
]


def summary_formats(cfg) -> list:
    """The metrics that apply to this kind of experiment: stabilisation ones on the cart-pole, motion ones on
    a block or a locked cart."""
    return SUMMARY_FORMATS if cfg.plant.kind == "cartpole" else MOTION_FORMATS


def identification_kind(cfg) -> str:
    """What a block / locked-cart experiment feeds ``fricctl identify`` (``""``: not an identification run)."""
    return controllers.get(cfg.controller.kind).identification(cfg.controller)


def _si(x: float, unit: str) -> str:
    return f"{x * 1e6:.4g} µ{unit}" if abs(x) < 1e-3 else f"{x * 1e3:.4g} m{unit}" if abs(x) < 1 else f"{x:.4g} {unit}"


def rig_line(cfg) -> str:
    """Which rig ran: the ideal loop, or the rig preset with its sampling rate, sensors, motor and end stops."""
    rig = cfg.rig
    parts = []
    if rig.sampled:
        rate = rig.sampling.rate_hz
        smp = f"controller sampled at {rate:g} Hz (T = {_si(1.0 / rate, 's')}, zero-order hold"
        if rig.sampling.delay_samples:
            smp += f", delay {rig.sampling.delay_samples} sample{'s' if rig.sampling.delay_samples > 1 else ''}"
        if rig.sampling.discretize == "zoh":
            smp += ", discrete design"
        parts.append(smp + ")")
    else:
        parts.append("continuous-time control")
    se = rig.sensors
    if se.resolution_p or se.resolution_theta:
        res = [_si(se.resolution_p, "m") if se.resolution_p else "exact p",
               _si(se.resolution_theta, "rad") if se.resolution_theta else "exact θ"]
        parts.append("encoders " + " and ".join(res) + " per count")
    if se.noise_p or se.noise_theta:
        parts.append(f"noise σ_p {se.noise_p:g} m, σ_θ {se.noise_theta:g} rad")
    if rig.sampled or se.velocity != "exact":
        parts.append(f"velocity {se.velocity}" + (f" {se.cutoff_hz:g} Hz" if se.velocity == "lowpass" else ""))
    if not (rig.sampled or se.resolution_p or se.resolution_theta or se.velocity != "exact"):
        parts[-1] += " on the exact state"
    parts.append(f"DC motor, |V| ≤ {rig.motor.V_max:g} V" if rig.motor.enabled else "ideal force actuator")
    if rig.track.half_length is not None:
        parts.append(f"end stops at ±{rig.track.half_length:g} m")
    return f"rig {rig.preset}: " + ", ".join(parts)


def engine_line(res) -> str:
    """Which integrator ran, its outcome and its real counters (a sampled loop integrates the plant between
    samples and does not count function evaluations: none is printed rather than a 0)."""
    s = res.sim
    o = s.options
    method = o.get("method")
    engine = o.get("engine", "scipy")
    head = f"engine {engine}" + ("" if engine == method else f" {method}")
    head += f" rtol={o.get('rtol'):g} atol={o.get('atol'):g}"
    counters = []
    if o.get("sampled"):
        T = float(o.get("sample_period", 0.0))
        head += " (the plant between samples)"
        if T > 0:
            counters.append(f"{int(-(-round(s.t_end / T, 9) // 1))} sample intervals")
        counters.append(f"{s.n_steps} steps")
    else:
        counters += [f"{s.nfev} function evaluations", f"{s.n_steps} steps"]
    counters.append(f"{s.n_switches} stick/slip switches")
    return (f"{head}: {s.status} ({s.message}); {', '.join(counters)}; "
            f"wall: solver {s.wall_time:.2f} s, whole run {res.wall_time:.2f} s")


def print_summary(res, out: Path) -> None:
    """What ran (plant, friction, controller, rig, engine) and the metrics that apply to it, one per line."""
    cfg = res.config
    c = cfg.controller
    ctrl = c.kind
    if controllers.get(c.kind).feedback:
        ctrl += f" (order {getattr(c, 'order', 1)}, design {c.design.model}"
        ctrl += f", {res.controller.attrs.get('smoothing', 'exact')})"
    echo(f"run {cfg.name}: plant {cfg.plant.kind}, friction {cfg.plant.friction.model}")  # short lines: each
    echo(f"controller {ctrl}, compensator {cfg.compensator_label}")                     # fact on one line
    echo(rig_line(cfg))
    echo(engine_line(res))
    shown = [(key, spec) for key, spec in summary_formats(cfg) if key in res.metrics]
    w = max((len(label(key)) for key, _ in shown), default=0)
    ro = res.extra.get("roundoff", {}).get("attrs", {})
    flagged = flagged_keys(ro)  # tail metrics set by round-off (fricctl.experiment.roundoff): marked ≈
    for key, spec in shown:
        echo(f"  {label(key):<{w}}  {fmt(res.metrics[key], spec)}{'  ≈' if key in flagged else ''}")
    if flagged:
        echo("  " + FOOTNOTE.format(a=ro["rtol_run"], b=ro["rtol_check"]))
    for name, grp in res.extra.items():
        table = grp.get("table")
        if table:
            echo(table)
        if grp.get("warning"):
            echo(f"warning: {grp['warning']}")
    what = identification_kind(cfg)
    if what:
        echo(f"identification experiment, {what}: `fricctl identify {out}` fits its friction (docs/identify.md)")
    echo(f"written {out}")


def run(
    config: Path = typer.Argument(..., metavar="CONFIG", help="YAML experiment config"),
    output: Optional[Path] = typer.Option(None, "-o", "--output", help="result file (default results/<name>.h5)"),
    set_: List[str] = typer.Option([], "--set", metavar="KEY=VALUE", help="override a field: dotted.key=value (repeatable)"),
    set_file: List[Path] = typer.Option([], "--set-file", metavar="FILE", help="merge a YAML fragment (e.g. a FIT.yaml of "
                                        "`fricctl identify`; its `fit` section is skipped) before --set (repeatable)"),
    quiet: bool = typer.Option(False, "-q", "--quiet", help="print only the output path"),
    strict: bool = typer.Option(False, "--strict", help="treat warnings (options that change nothing) as errors"),
    force: bool = typer.Option(False, "--force", help="replace an output that holds another result (a sweep, "
                               "another config's run) or a file fricctl did not write"),
):
    """Run one experiment and write an HDF5 result."""
    try:  # imports, the config, the checks: Ctrl-C here leaves nothing behind (nothing is written yet)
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
    except KeyboardInterrupt:
        raise Interrupted("interrupted before the run started; nothing was written") from None
    # at once on a terminal: a run takes seconds to minutes and its summary comes at the end (off a terminal
    # stderr is kept for errors, one line each)
    if not quiet and sys.stderr.isatty():
        typer.echo(f"running {cfg.name}: {cfg.simulation.t_final:g} s of simulated time, compensator "
                   f"{cfg.compensator_label} …", err=True)
    try:
        with exclusive(out):  # one writer per output: a second run on it stops at once (its pid named)
            check_replace(out, "run", cfg.name, force)  # its own earlier result is replaced; anything else: --force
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
        echo(str(out))
    else:
        print_summary(res, out)
