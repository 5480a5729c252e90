"""``fricctl reproduce``: every config mirroring the seed's experiments, then the report.

``reproduce`` runs every config under ``configs/paper/`` (recursively, ``*.yaml``), plus
``configs/lugre_aad.yaml`` (seed Figs. 4–5) and the sweeps under ``configs/sweeps/``, writes one result file per config into ``DIR/runs`` and
``DIR/sweeps`` and then the report into ``DIR``. Figure groups come from the file names
(``fig3_noc_lugre.yaml`` → ``fig3``; a config in ``configs/paper/fig1_noc_vs_lqr/lqr.yaml`` is
written as ``fig1_noc_vs_lqr_lqr.h5`` → ``fig1``). A config that fails (invalid, design error, an
exception in the run) is recorded in the report and does not stop the others.

``--rig`` chooses the rig: ``ideal`` (default: the configs above), ``quanser_ip02`` (instead, the
configs directly under ``configs/rig/`` whose preset it is, written as ``rig_<stem>.h5``; the rig sweeps
under ``configs/rig/sweeps/`` are not run) or ``all`` (both). The report evaluates the claims per rig.

The compensator benchmarks (sweeps under ``configs/benchmarks/`` with a ``compensator`` axis, written
as ``DIR/sweeps/benchmark_<stem>.h5``) run too, their ``rig`` axis cut to the ``--rig`` choice (``all``:
every rig of the axis); the report ranks them per rig and friction model.

``--quick`` coarsens the sweep grids (``QUICK_AXIS_POINTS`` values per numeric axis,
``QUICK_DOA_POINTS`` for domain-of-attraction grids) and caps single-run horizons at
``QUICK_T_FINAL`` s with samples at least every ``QUICK_DT_SAVE`` s (the paper configs are within
both, so their runs and hence the run-based claims are identical to the full run); it finishes in
a few minutes. A benchmark keeps every compensator and friction model but only its exact-parameter
settings (no ``estimate.scale`` ≠ 1) and its largest θ0 (:func:`quick_benchmark`), at its full
horizon: each quick point is a point of the full benchmark (same key, same numbers).
"""

from __future__ import annotations

import math
import re
import time
import traceback
from pathlib import Path

import typer

from fricctl.errors import Interrupted, UserError
from fricctl.experiment.controllers import registry as controllers
from fricctl.term import echo

#: --quick: single runs longer than this are shortened (the paper runs are 20–60 s and cost seconds, so
#: they run unchanged and give the same claims as the full run; only sweep grids are coarsened)
QUICK_T_FINAL = 60.0
QUICK_DT_SAVE = 0.002
#: --quick: numeric sweep axes are cut to this many values (endpoints kept); DOA grids keep more
QUICK_AXIS_POINTS = 3
QUICK_DOA_POINTS = 15
#: rough sweep cost per point and simulated second (batched integrator), for the up-front estimate:
#: smooth friction vs hard friction (stick/slip events) in the compiled engine
# (calibrated on a full `fricctl reproduce`: doa_lugre 20402 points × 20 s in 61 s, numba engine)
_SWEEP_RATE_SMOOTH = 0.00015
_SWEEP_RATE_HARD = 0.0001
_SWEEP_RATE_NOC = 0.0002
_SWEEP_RATE_AAD = 0.2
#: a compensator benchmark: points run one by one on scipy (continuous compensators do not batch yet);
#: measured 420 s for 90 points × 20 s on the shared box (0.23 s per point and simulated second)
_SWEEP_RATE_BENCH = 0.25

#: rough wall-time model for the up-front estimate: seconds per simulated second, per friction model (its
#: ``seconds_per_second``, fricctl/physics/models/), plus a controller's design cost (its ``design_estimate``,
#: fricctl/experiment/controllers/: the NOC's; measured on the 2-core reference box; the printed ETA is refined
#: as runs finish)
_REPORT = 20.0  # tables + figures


def discover_configs(root: Path) -> list:
    """Paper configs under ``root/paper`` (recursive) + ``root/lugre_aad.yaml``, sorted by figure.

    Parameters
    ----------
    root : Path
        The ``configs`` folder.

    Returns
    -------
    list of (Path, str)
        Config path and its result stem (sub-folders joined with ``_``).
    """
    out = []
    paper = root / "paper"
    if paper.is_dir():
        for p in sorted(paper.rglob("*.yaml")) + sorted(paper.rglob("*.yml")):
            rel = p.relative_to(paper).with_suffix("")
            out.append((p, "_".join(rel.parts)))
    aad = root / "lugre_aad.yaml"
    if aad.is_file() and not any(p.resolve() == aad.resolve() for p, _ in out):
        out.append((aad, "lugre_aad"))

    def key(item):
        m = re.match(r"fig(\d+)", item[1])
        return (int(m.group(1)) if m else 4, item[1])  # lugre_aad sits with figs 4–5

    return sorted(out, key=key)


#: --rig choices; ``all`` runs the ideal configs and every rig config
RIG_CHOICES = ("ideal", "quanser_ip02", "all")


def discover_rig_configs(root: Path) -> list:
    """Configs directly under ``root/rig`` (the seed's experiments on a rig preset), stems ``rig_<stem>``."""
    d = root / "rig"
    if not d.is_dir():
        return []
    return [(p, f"rig_{p.stem}") for p in sorted(d.glob("*.yaml")) + sorted(d.glob("*.yml"))]


def _select_items(root: Path, rig: str) -> list:
    """(path, stem) of the run configs for ``--rig``; rig configs of another preset are dropped on load."""
    if rig not in RIG_CHOICES:
        raise UserError(f"--rig {rig!r}: must be one of {', '.join(RIG_CHOICES)}")
    return (discover_configs(root) if rig in ("ideal", "all") else []) + \
        (discover_rig_configs(root) if rig != "ideal" else [])


def _hard_sign(name: str) -> bool:
    """True for a friction model with a hard sign (stick/slip), False for another or an unknown name."""
    import fricctl.physics.models.registry as models

    m = models.MODELS.get(models.canonical(name))
    return m is not None and m.hard_sign


def _estimate(cfg) -> float:
    T = cfg.simulation.t_final
    rate = cfg.plant.friction.law.seconds_per_second
    est = rate * T * (1.0 + 0.002 / cfg.simulation.dt_save)
    est += controllers.get(cfg.controller.kind).design_estimate(cfg.controller)  # the NOC's design
    if any(c.kind == "aad" for c in cfg.compensators):
        est *= 4.0  # identification run + compensated run with observer states
    return est


def _fmt_s(s: float) -> str:
    s = max(0.0, s)
    return f"{s:.0f} s" if s < 120 else f"{s / 60:.1f} min"


def reproduce(
    output: Path = typer.Option(None, "-o", "--output", help="output folder (default results/reproduce[-quick])"),
    quick: bool = typer.Option(False, "--quick", help="short horizons and coarse sweep grids (a few minutes)"),
    configs: Path = typer.Option(None, "--configs", help="configs folder (default ./configs, else the package's)"),
    only: str = typer.Option(None, "--only", help="run only configs whose result name matches this regex"),
    style: str = typer.Option("notebook", "--style", help="figure style of the report: notebook or paper"),
    figsize: str = typer.Option(None, "--figsize", help="figure width in inches, W or WxH"),
    format_: str = typer.Option("svg", "--format", help="file per figure besides the PNG: svg, pdf or png"),
    rig: str = typer.Option("ideal", "--rig", help="ideal (default), quanser_ip02 (the configs/rig runs instead) "
                                                  "or all (both; claims evaluated per rig)"),
):
    """Run the configs that mirror the seed's experiments, then write the report."""
    from fricctl.report import build_report
    from fricctl.report.figures.base import FigureStyle

    fig_style = FigureStyle.from_options(style, figsize, format_)
    root = configs or _default_configs()
    if not root.is_dir():
        raise UserError(f"{root}: configs folder not found (give --configs DIR)")
    items, sweep_items = _selected(root, rig, only)
    out = output or Path("results") / ("reproduce-quick" if quick else "reproduce")
    if out.exists() and not out.is_dir():
        raise UserError(f"{out}: output path exists and is not a folder")
    runs_dir, sweeps_dir = out / "runs", out / "sweeps"
    failures: list = []
    loaded, overrides_quick = _load_runs(items, rig, quick, failures)
    est = {stem: _estimate(cfg) for _, stem, cfg in loaded}
    sweep_defs, sweep_est = _load_sweeps(sweep_items, quick, rig, failures)
    _announce(root, out, loaded, sweep_defs, sum(est.values()) + sweep_est + _REPORT, quick, rig, overrides_quick)
    t_start = time.perf_counter()
    _run_configs(loaded, est, sweep_est, runs_dir, out, failures, t_start)
    _run_sweeps(sweep_defs, sweeps_dir, runs_dir, out, failures)
    notes = _notes(root, loaded, sweep_defs, sweep_items, failures, quick, rig, overrides_quick)
    inputs = [d for d in (runs_dir, sweeps_dir) if d.is_dir()]
    echo(f"all runs finished in {_fmt_s(time.perf_counter() - t_start)}; writing the report")
    build_report(inputs, out, title="fricctl reproduce: the seed's experiments" + (" (quick)" if quick else ""),
                 notes=notes, failures=failures, strict=False, echo=echo, claims=True, style=fig_style)
    if failures:
        echo(f"{len(failures)} config(s) failed; see 'Configs that failed' in {out / 'report.md'}")


def _selected(root: Path, rig: str, only: str | None) -> tuple[list, list]:
    """The run configs and sweeps under ``root`` for ``rig``, cut to the ``--only`` regex (UserError if none)."""
    items = _select_items(root, rig)
    sweep_items = (_discover_sweeps(root) if rig in ("ideal", "all") else []) + _discover_benchmarks(root)
    if only:
        try:
            rx = re.compile(only)
        except re.error as exc:
            raise UserError(f"--only {only!r}: invalid regex ({exc})") from None
        names = [it[1] for it in items + sweep_items]
        items = [it for it in items if rx.search(it[1])]
        sweep_items = [it for it in sweep_items if rx.search(it[1])]
        if names and not items and not sweep_items:
            shown = ", ".join(names[:8]) + (f", … ({len(names)} in all)" if len(names) > 8 else "")
            raise UserError(f"--only {only!r}: matches none of the {len(names)} configs under {root} ({shown})")
    if not items and not sweep_items:
        raise UserError(f"{root}: no configs found under paper/ (nor lugre_aad.yaml, sweeps/, rig/ for --rig)")
    return items, sweep_items


def _load_runs(items, rig: str, quick: bool, failures: list) -> tuple[list, list]:
    """The run configs loaded (an invalid one is a failure), shortened for ``--quick``."""
    from fricctl.experiment.config import ConfigError, load_config

    loaded, overrides_quick = [], []
    for path, stem in items:
        try:
            cfg, _ = load_config(path)
            if rig not in ("ideal", "all") and cfg.rig.preset != rig:
                continue
            if quick:
                sets = []
                if cfg.simulation.t_final > QUICK_T_FINAL:
                    sets.append(f"simulation.t_final={QUICK_T_FINAL}")
                if cfg.simulation.dt_save < QUICK_DT_SAVE:
                    sets.append(f"simulation.dt_save={QUICK_DT_SAVE}")
                if sets:
                    cfg, _ = load_config(path, sets)
                    overrides_quick.append(f"{stem}: {', '.join(sets)}")
            loaded.append((path, stem, cfg))
        except ConfigError as exc:
            failures.append((str(path), f"invalid config: {exc}"))
    return loaded, overrides_quick


def _load_sweeps(sweep_items, quick: bool, rig: str, failures: list) -> tuple[list, float]:
    """The sweep definitions (cut for ``--quick`` and the rig; an invalid one is a failure) and their time estimate."""
    sweep_defs, sweep_est = [], 0.0
    for path, stem in sweep_items:
        try:
            sd = _load_sweep_def(path, quick, rig)
            if sd is None:  # a benchmark without a point on the chosen rig
                continue
            npts = math.prod(sd.shape)
            sweep_defs.append((path, stem, sd, npts))
            sweep_est += _sweep_estimate(sd, npts)
        except KeyboardInterrupt:
            raise
        except Exception as exc:  # noqa: BLE001 - an invalid sweep is recorded, not fatal
            failures.append((str(path), f"invalid sweep: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"))
    return sweep_defs, sweep_est


def _announce(root, out, loaded, sweep_defs, total: float, quick: bool, rig: str, overrides_quick) -> None:
    """The plan and its expected time, the kernels still to compile included."""
    from fricctl.sim.batch.compiled.build import KINDS, compile_estimate

    todo, compile_s = compile_estimate(KINDS) if sweep_defs else ([], 0.0)  # the sweeps run every kind
    total += compile_s
    mode = ("quick" if quick else "full") + ("" if rig == "ideal" else f", rig {rig}")
    echo(f"reproduce ({mode}): {len(loaded)} run config(s) from {root}"
               + (f", {len(sweep_defs)} sweep(s) with {sum(d[3] for d in sweep_defs)} points" if sweep_defs else "")
               + f"; expected time ≈ {_fmt_s(total)} (rough"
               + (f", including ≈ {_fmt_s(compile_s)} to compile {len(todo)} kernel(s) once" if todo else "")
               + f"; refined as runs finish); output {out}")
    if quick:
        echo("  --quick: coarse sweep grids" + (f"; shortened runs: {'; '.join(overrides_quick)}"
                                                      if overrides_quick else "; runs unchanged"))


def _run_configs(loaded, est: dict, sweep_est: float, runs_dir: Path, out: Path, failures: list, t_start: float):
    """Each run config to ``runs_dir/STEM.h5``, one line each with its outcome and the refined ETA."""
    from fricctl.experiment.run import run_experiment
    from fricctl.io.store import write_run

    done_est = done_wall = 0.0
    n = len(loaded)
    for i, (path, stem, cfg) in enumerate(loaded, 1):
        t0 = time.perf_counter()
        echo(f"[{i}/{n}] {stem} ({cfg.plant.friction.model}, {cfg.controller.kind}"
                   f"{', ' + cfg.compensator_label if cfg.compensators else ''}) ...", nl=False)
        try:
            res = run_experiment(cfg)
            write_run(runs_dir / f"{stem}.h5", res)
            m = res.metrics
            msg = (f" {res.sim.status}, stabilized={m.get('stabilized')}, ise_p={m.get('ise_position', float('nan')):.4g},"
                   f" lc={m.get('lc_amplitude', float('nan')):.3g} m")
        except KeyboardInterrupt:
            echo("")
            raise _interrupted(f"during run {stem}", runs_dir, out) from None
        except Exception as exc:  # noqa: BLE001 - a failing config is recorded, not fatal
            line = str(exc).splitlines()[0] if str(exc) else ""
            failures.append((str(path), f"{type(exc).__name__}: {line} (at {_where(exc)})"))
            msg = f" FAILED ({type(exc).__name__}: {line})"
        wall = time.perf_counter() - t0
        done_est += est[stem]
        done_wall += wall
        scale = done_wall / done_est if done_est > 0 else 1.0
        remaining = (sum(est.values()) - done_est) * scale + sweep_est * scale
        echo(f"{msg} [{wall:.1f} s; elapsed {_fmt_s(time.perf_counter() - t_start)}, "
                   f"ETA {_fmt_s(remaining)}]")


def _run_sweeps(sweep_defs, sweeps_dir: Path, runs_dir: Path, out: Path, failures: list) -> None:
    """Each sweep to ``sweeps_dir/STEM.h5`` (resumable), one line each."""
    from fricctl.sweep import SweepInterrupted

    for j, (path, stem, sd, npts) in enumerate(sweep_defs, 1):
        t0 = time.perf_counter()
        echo(f"[sweep {j}/{len(sweep_defs)}] {stem}: {npts} points ...")
        try:
            line = _run_sweep(sd, sweeps_dir / f"{stem}.h5", lambda s: echo(s, err=True))
            echo(f"[sweep {j}/{len(sweep_defs)}] {stem}: {line} [{time.perf_counter() - t0:.1f} s]")
        except (KeyboardInterrupt, SweepInterrupted):
            raise _interrupted(f"during sweep {stem}", runs_dir, out) from None
        except Exception as exc:  # noqa: BLE001 - a failing sweep is recorded, not fatal
            line = str(exc).splitlines()[0] if str(exc) else ""
            failures.append((str(path), f"{type(exc).__name__}: {line} (at {_where(exc)})"))
            echo(f"[sweep {j}/{len(sweep_defs)}] {stem}: FAILED ({type(exc).__name__}: {line})")


def _notes(root, loaded, sweep_defs, sweep_items, failures, quick: bool, rig: str, overrides_quick) -> list[str]:
    """The report's notes: what ran, what --quick cut, the plant-parameter assumption, the rig."""
    flags = (" --quick" if quick else "") + (f" --rig {rig}" if rig != "ideal" else "")
    notes = [f"Produced by `fricctl reproduce{flags}` from {root}: {len(loaded)} run "
             f"config(s), {len(sweep_defs)} sweep(s), {len(failures)} failure(s)."]
    if quick:
        msg = "Quick mode: sweeps on coarse grids"
        if overrides_quick:
            msg += (f"; run horizons capped at {QUICK_T_FINAL:g} s and dt_save ≥ {QUICK_DT_SAVE:g} s for "
                    f"{'; '.join(overrides_quick)} (limit-cycle metrics use the last quarter of the horizon, so "
                    "they are less precise than in the full run)")
        notes.append(msg + ".")
    notes.append("Plant parameters are those of a Quanser IP02 teaching rig (docs/physics.md § Plant), an assumption: "
                 "the seed's own cart-pole numbers are not available, so numbers are not expected to match the "
                 "seed's figures; the claims are checked qualitatively with the criteria stated.")
    if rig != "ideal":
        notes.append("Rig runs (rig_*): the seed's experiments on the rig preset of configs/rig/ (docs/rig.md § "
                     "Claims per rig); the claims are evaluated on each rig alone.")
    if not sweep_items and rig in ("ideal", "all"):
        notes.append(f"No sweep configs found under {root / 'sweeps'}.")
    if quick and sweep_defs:
        notes.append(f"Quick mode: numeric sweep axes cut to at most {QUICK_AXIS_POINTS} values "
                     f"({QUICK_DOA_POINTS} for domain-of-attraction grids), endpoints kept.")
    if quick and any(_is_benchmark(sd) for _, _, sd, _ in sweep_defs):
        notes.append("Quick mode: the compensator benchmark runs every compensator and friction model with exact "
                     "parameters only, from its largest θ0, at its full horizon (each point is one of the full "
                     "benchmark's); the mismatch columns (worst case) need the full run.")
    return notes


def _interrupted(where: str, runs_dir: Path, out: Path) -> Interrupted:
    """The exception that ends an interrupted reproduce (one line, exit 130, via cli.main)."""
    return Interrupted(f"reproduce interrupted {where}; finished runs are kept in {runs_dir}, no report was written "
                       f"(`fricctl report {runs_dir} -o {out}` writes one from them)")


def _where(exc: BaseException) -> str:
    """``file:line`` of the deepest traceback frame inside fricctl (else the deepest frame)."""
    frames = traceback.extract_tb(exc.__traceback__)
    pkg = str(Path(__file__).resolve().parent.parent)  # fricctl/
    own = [f for f in frames if str(Path(f.filename).resolve()).startswith(pkg)]
    f = (own or frames or [None])[-1]
    return f"{Path(f.filename).name}:{f.lineno}" if f is not None else "?"


def _default_configs() -> Path:
    here = Path("configs")
    if (here / "paper").is_dir():
        return here
    return Path(__file__).resolve().parent.parent / "configs"


def _discover_sweeps(root: Path) -> list:
    d = root / "sweeps"
    if not d.is_dir():
        return []
    return [(p, "_".join(p.relative_to(d).with_suffix("").parts)) for p in sorted(d.rglob("*.yaml"))]


def _discover_benchmarks(root: Path) -> list:
    """(path, ``benchmark_<stem>``) of the sweep files directly under ``root/benchmarks`` with a compensator axis."""
    from fricctl.experiment.config import read_yaml

    d = root / "benchmarks"
    out = []
    for p in sorted(d.glob("*.yaml")) if d.is_dir() else []:
        try:
            data, _ = read_yaml(p)
        except Exception:  # noqa: BLE001 - an unreadable file is the validator's to report
            continue
        if "compensator" in (data.get("axes") or {}):
            out.append((p, f"benchmark_{p.stem}"))
    return out


def _is_benchmark(sd) -> bool:
    return any(ax.name == "compensator" for ax in getattr(sd, "axes", []))


def _exact(value) -> bool:
    """Whether a compensator axis value (a mapping or a stack) assumes the exact parameters (scale 1)."""
    items = value if isinstance(value, list) else [value]
    return all(float(((c.get("estimate") or {}).get("scale", 1.0)) if isinstance(c, dict) else 1.0) == 1.0
               for c in items)


def quick_benchmark(sd):
    """A compensator benchmark for ``--quick``: the exact-parameter compensator settings only (every kind and
    stack is kept) and the largest initial angle; friction models, rigs and the horizon unchanged."""
    for ax in sd.axes:
        if ax.name == "compensator":
            ax.values = [v for v in ax.values if _exact(v)] or ax.values[:1]
        elif ax.name == "plant.initial.theta" and ax.values:
            ax.values = [max(ax.values, key=lambda v: abs(float(v)))]
    return sd


def _rig_name(value) -> str:
    return str(value.get("preset", "ideal")) if isinstance(value, dict) else str(value)


def _for_rig(sd, rig: str):
    """The benchmark with its ``rig`` axis cut to ``--rig`` (``all``: unchanged); None when no point is left.
    A benchmark without a rig axis runs on its base's rig, for ``--rig ideal`` and ``all``."""
    if rig == "all":
        return sd
    for ax in sd.axes:
        if ax.name == "rig":
            ax.values = [v for v in ax.values if _rig_name(v) == rig]
            return sd if ax.values else None
    return sd if rig == "ideal" else None


def _coarsen(values: list, n: int) -> list:
    """At most ``n`` values of a numeric axis, endpoints kept (non-numeric axes untouched)."""
    if len(values) <= n or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return values
    import numpy as np

    idx = sorted({int(round(i)) for i in np.linspace(0, len(values) - 1, n)})
    return [values[i] for i in idx]


def _load_sweep_def(path: Path, quick: bool, rig: str = "ideal"):
    """The sweep definition, its numeric axes coarsened under --quick; a benchmark cut to ``rig`` and, under
    --quick, to :func:`quick_benchmark` (None: no point on that rig)."""
    from fricctl.sweep import load_sweep

    sd = load_sweep(path)
    if _is_benchmark(sd):
        sd = _for_rig(sd, rig)
        return quick_benchmark(sd) if quick and sd is not None else sd
    if quick:
        n = QUICK_DOA_POINTS if (getattr(sd, "study", None) or {}).get("kind") == "doa" else QUICK_AXIS_POINTS
        for ax in sd.axes:
            ax.values = _coarsen(list(ax.values), n)
    return sd


def _axis_fraction(sd, field: str, value: str, base_value) -> float:
    """Fraction of grid points whose ``field`` equals ``value`` (1/0 from the base if not an axis)."""
    for ax in getattr(sd, "axes", []):
        if ax.name == field and ax.values:
            return sum(str(v) == value for v in ax.values) / len(ax.values)
    return 1.0 if str(base_value) == value else 0.0


def _sweep_estimate(sd, npts: int) -> float:
    """Rough wall time (s) of a sweep from its size, horizon, friction model(s), controller and compensator.

    Rates (s per point and simulated second, measured on the shared 2-core box): batched LQR with
    smooth friction 1.5e-4, batched NOC 2e-4, hard friction (stick/slip) 1e-4, AAD points
    (run one by one) 0.2.
    """
    base = sd.base if isinstance(getattr(sd, "base", None), dict) else {}
    T = float((base.get("simulation") or {}).get("t_final", 20.0) or 20.0)
    models = {str(((base.get("plant") or {}).get("friction") or {}).get("model", "none"))}
    for ax in getattr(sd, "axes", []):
        if ax.name == "plant.friction.model":
            models |= {str(v) for v in ax.values}
    hard = any(_hard_sign(m) for m in models)
    f_noc = _axis_fraction(sd, "controller.kind", "noc", (base.get("controller") or {}).get("kind", "lqr"))
    f_aad = _axis_fraction(sd, "compensator.kind", "aad", (base.get("compensator") or {}).get("kind", "none"))
    rate = _SWEEP_RATE_HARD if hard else (1 - f_noc) * _SWEEP_RATE_SMOOTH + f_noc * _SWEEP_RATE_NOC
    rate += f_aad * _SWEEP_RATE_AAD
    if _is_benchmark(sd):
        rate = _SWEEP_RATE_BENCH
    return 5.0 + rate * npts * T


def _run_sweep(sd, out: Path, echo) -> str:
    """Run one sweep definition through :func:`fricctl.sweep.run_sweep`; returns a one-line summary."""
    from fricctl.sweep import SweepOptions, run_sweep
    from fricctl.sweep.execute import usable_cpus

    # a benchmark's points run one by one on scipy (seconds each): a pool of every core pays for its start-up
    # even at a few dozen points (the default pools only grids of 1000 points or more)
    workers = usable_cpus() if _is_benchmark(sd) else None
    outcome = run_sweep(sd, out, SweepOptions(progress=True, workers=workers), echo=echo)
    if not out.exists():
        raise RuntimeError(f"sweep wrote no file at {out}")
    counts = ", ".join(f"{k} {v}" for k, v in sorted(getattr(outcome, "counts", {}).items()))
    return f"{getattr(outcome, 'n_points', '?')} points ({counts})"
