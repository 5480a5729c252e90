"""``fricctl tune``: every candidate design on every sample of a fit's uncertainty, on the rig; ranked (docs/tune.md)."""

from __future__ import annotations

import math
import shlex
import sys
from pathlib import Path
from typing import List, Optional

import typer

from fricctl.term import echo


def tune(
    fit: Path = typer.Argument(..., metavar="FIT.yaml", help="fit of `fricctl identify` (with stderr/correlation or "
                               "bootstrap draws)"),
    output: Optional[Path] = typer.Option(None, "-o", "--output", help="result file (default results/tune/<FIT>.h5); "
                                          "the Pareto figure and chosen.yaml are written beside it"),
    rig: Optional[str] = typer.Option(None, "--rig", help="rig preset (quanser_ip02, the default without --config) or "
                                      "ideal"),
    config: Optional[Path] = typer.Option(None, "--config", metavar="BASE.yaml", help="base run config (plant, rig, "
                                          "simulation, metrics); its friction is replaced by the fit's"),
    set_: List[str] = typer.Option([], "--set", metavar="KEY=VALUE", help="override a base field (repeatable)"),
    candidates: Optional[Path] = typer.Option(None, "--candidates", metavar="FILE.yaml", help="YAML list of {name?, "
                                              "controller, compensator} (default: the benchmark's designs, docs/tune.md)"),
    samples: int = typer.Option(200, "-n", "--samples", help="uncertainty samples drawn from the fit"),
    seed: int = typer.Option(0, "--seed", help="seed of the draws"),
    t_final: Optional[float] = typer.Option(None, "--t-final", help="horizon of each run [s] (default 10 s, or the "
                                            "config's)"),
    objective: str = typer.Option("lc_amplitude:p90", "--objective", metavar="METRIC:STAT",
                                  help="minimised; STAT median|p90|worst|mean (docs/tune.md: the metrics)"),
    constraint: List[str] = typer.Option([], "--constraint", metavar="METRIC[:STAT]<=VALUE",
                                         help="e.g. V_peak<=10, fail_fraction<=0 (STAT default worst; repeatable)"),
    saturation_limit: float = typer.Option(0.05, "--saturation-limit", help="a sample whose command is clipped on "
                                           "more than this share of the samples fails (saturation)"),
    failed: str = typer.Option("inf", "--failed", help="a failed sample in the statistics: inf (counts as +∞) or "
                               "exclude"),
    unbatched: str = typer.Option("skip", "--unbatched", help="a candidate the batched engine refuses on this rig "
                                  "(the sampled AAD): skip (listed with the reason) or run (one scipy run per sample)"),
    workers: Optional[int] = typer.Option(None, "-j", "--workers", help="process pool of N workers (default: every "
                                          "core, at most one per candidate's chunk; 1: this process)"),
    export: Optional[str] = typer.Option(None, "--export", metavar="c|json|mat", help="also export the chosen "
                                         "controller (one run of chosen.yaml, then `fricctl export`)"),
    force: bool = typer.Option(False, "--force", help="recompute every point; replace an output holding another "
                               "result"),
    quiet: bool = typer.Option(False, "-q", "--quiet", help="no progress; print the table and the paths only"),
):
    """Rank controller × compensator designs over the uncertainty of an identified friction fit, on the rig."""
    from fricctl.sweep import SweepInterrupted
    from fricctl.tune.run import TuneSettings, run_tune

    st = TuneSettings(fit=fit, output=output, rig=rig, config=config, set_=list(set_), candidates=candidates,
                      samples=samples, seed=seed, t_final=t_final, objective=objective, constraints=list(constraint),
                      saturation_limit=saturation_limit, failed=failed, unbatched=unbatched, workers=workers,
                      export=export, force=force, progress=not quiet)
    progress = (lambda s: None) if quiet else (lambda s: echo(s, err=True))
    try:
        res = run_tune(st, echo=progress)
    except SweepInterrupted as exc:
        o = exc.outcome
        cmd = " ".join(shlex.quote(a) for a in ["fricctl", *sys.argv[1:]]) if sys.argv and "fricctl" in sys.argv[0] \
            else "the same fricctl tune command"
        echo(f"\nfricctl: interrupted: {o.n_points - o.counts.get('pending', 0)} of {o.n_points} points are kept; "
             f"resume with: {cmd}", err=True)
        raise SystemExit(130)
    for line in report_lines(res):
        echo(line)


def _g(v) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    if isinstance(v, float) and math.isinf(v):
        return "∞"
    return f"{v:.3g}"


def report_lines(res) -> list[str]:
    """The terminal output: sampling, the ranked table, the skipped candidates, the choice, the files."""
    from fricctl.term import table
    from fricctl.tune.objective import FAIL

    s = res.sampling
    lines = [f"sampling: {s['n']} draws of {', '.join(s['names'])} from {s['fit']}: {s['distribution']}, seed "
             f"{s['seed']}" + (f", {s['rejected']} rejected at the bounds" if s.get("rejected") else ", none rejected"
                               if "drawn" in s else "")
             + (f" ({s['n_draws']} bootstrap draws, {'with' if s.get('with_replacement') else 'without'} replacement)"
                if "n_draws" in s else "")]
    lines += [f"  note: {n}" for n in s.get("notes", [])]
    lines.append("design: every candidate designed on the nominal identified friction; the plant's friction is "
                 "each sample's")
    obj = res.objective
    from fricctl.tune.objective import METRICS

    #: the summary's metrics, each as "median / p90 / worst" in one cell; the objective's and the constraints'
    #: statistics (when another) in columns of their own
    triple = ["lc_amplitude", "sse", "effort", "V_peak"]
    cols = [c for c in [obj.column, *(c.column for c in res.constraints)]
            if c != FAIL and c.split(":")[0] not in triple or c.split(":")[-1] == "mean"]
    cols = list(dict.fromkeys(cols))

    def head(m):
        unit = METRICS[m][1]
        return f"{m}{f' [{unit}]' if unit else ''}"

    headers = ["#", "candidate", "fail (stop/div/sat)", *[head(m) for m in triple], *cols] + \
        (["constraints"] if res.constraints else [])
    body = []
    for i in res.order:
        r = res.rows[i]
        fails = f"{r[FAIL]:.0%}"
        if r[FAIL] > 0:
            fails += f" ({r['n_endstop']}/{r['n_diverged'] + r['n_other']}/{r['n_saturation']})"
        eng = "" if str(r.get("engine", "")).startswith("batch") else f" ({r.get('engine')})"
        body.append([str(r["rank"]), r["name"] + eng + (" *" if i == res.chosen else ""), fails,
                     *["/".join(_g(r.get(f"{m}:{st}")) for st in ("median", "p90", "worst")) for m in triple],
                     *[_g(r.get(c)) for c in cols]]
                    + (["ok" if not r["broken"] else "breaks " + ", ".join(r["broken"])] if res.constraints else []))
    lines.append(f"per candidate over its {s['n']} samples: median/p90/worst of each metric (∞: a failed sample)")
    lines.append(table(headers, body, max_width=24))
    skipped = [c for c in res.candidates if c.skipped]
    for c in skipped:
        lines.append(f"skipped: {c.name}: {c.skipped}")
    how = "+∞ in the statistics" if res.settings is None or res.settings.failed == "inf" else \
        "left out of the statistics"
    lim = res.settings.saturation_limit if res.settings is not None else 0.05
    lines.append(f"objective: minimise {obj.text}" + (f"; constraints: {', '.join(c.text for c in res.constraints)}"
                                                      if res.constraints else "; no constraints")
                 + f"; a failed sample (end stop, divergence, command clipped on > {lim:g} of the samples) counts as "
                 + how)
    if res.chosen is None:
        lines.append("no candidate meets the constraints: nothing chosen, no chosen config written")
    else:
        lines.append(f"chosen: {res.rows[res.chosen]['name']} ({obj.text} = {_g(res.rows[res.chosen][obj.column])}); "
                     f"config {res.chosen_config}")
    for p in res.exports[1:]:
        lines.append(f"exported {p} (from the run {res.exports[0]})")
    lines += [f"note: {n}" for n in res.notes]
    if res.figure:
        lines.append(f"figure {res.figure}")
    t = res.timing
    lines.append(f"written {res.output} ({res.n_points} points; {t['total_s']:.1f} s: preparing {t['prepare_s']:.1f} s, "
                 f"the sweep {t['sweep_s']:.1f} s, summary, figure, chosen config{' and export' if res.exports else ''} "
                 f"{t['post_s']:.1f} s)")
    return lines
