"""Assembling a report: tables and figures written into a folder, rendered as Markdown, HTML and JSON."""

from __future__ import annotations

import base64
import csv
import datetime as _dt
import html
import json
from dataclasses import dataclass
from pathlib import Path

from fricctl.analysis import registry
from fricctl.analysis.claims import evaluate_claims_by_rig
from fricctl.errors import ResultFileError
from fricctl.report.collect import Collection, collect
from fricctl.report.figures.aad import plot_aad
from fricctl.report.figures.base import FigureStyle, figure_style
from fricctl.report.figures.block import plot_block
from fricctl.report.compensators import compensator_ranking, terminal_ranking
from fricctl.report.figures.pareto import plot_pareto
from fricctl.report.figures.identify import fit_rows, plot_fit_document
from fricctl.report.figures.sweeps import plot_sweep, sweep_incomplete
from fricctl.report.figures.timeseries import (
    claim_figures,
    plot_error_energy,
    plot_timeseries,
)
from fricctl.report.tables import (
    DESCRIPTION_COLUMNS,
    core_rows,
    html_table,
    md_table,
    summary_rows,
    text_table,
    write_csv,
)
from fricctl.version import __version__

__all__ = ["Report", "build_report", "report_json"]


@dataclass
class Report:
    """What :func:`build_report` wrote."""

    out_dir: Path
    collection: Collection
    figures: list
    claims: list
    summary_headers: list
    summary_rows: list
    files: dict  # role -> Path


def _groups(runs) -> dict:
    out: dict = {}
    for r in runs:
        out.setdefault(r.group, []).append(r)
    # big catch-all groups stay readable: at most 8 curves per figure
    final = {}
    for g, rs in out.items():
        if len(rs) <= 8:
            final[g] = rs
        else:
            for i in range(0, len(rs), 8):
                final[f"{g}_{i // 8 + 1}"] = rs[i: i + 8]
    return dict(sorted(final.items()))


def build_report(paths, out_dir, *, title: str = "fricctl report", notes: list | None = None,
                 failures: list | None = None, strict: bool = True, collection: Collection | None = None,
                 echo=None, claims: bool | None = None, style: FigureStyle | None = None) -> Report:
    """Read results and write tables, figures, ``report.md`` and ``report.html`` into ``out_dir``.

    Parameters
    ----------
    paths : list of path-like
        Run/sweep files or folders.
    out_dir : path-like
        Output folder (created).
    title : str
        Report title.
    notes : list of str, optional
        Extra paragraphs for the opening section (e.g. from ``fricctl reproduce``).
    failures : list of (str, str), optional
        Configs that failed to run: (config path, one-line reason).
    strict : bool
        Raise :class:`ResultFileError` for a named file that cannot be read.
    collection : Collection, optional
        Already loaded results (skips reading ``paths``).
    echo : callable, optional
        Receives the terminal output (tables); default: nothing printed.
    claims : bool, optional
        Show the claims of the seed (table, claims.csv): True always (``fricctl reproduce``), False never,
        None (default) only when the inputs hold runs a claim is decided on.
    style : FigureStyle, optional
        Style, size and file format of the figures (default: notebook style, PNG + SVG).

    Returns
    -------
    Report
    """
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ResultFileError(f"{out_dir}: output path exists and is not a folder")
    col = collection if collection is not None else collect(paths, strict=strict)
    out_dir.mkdir(parents=True, exist_ok=True)
    fig_dir = out_dir / "figures"
    runs = col.runs
    keys, headers, rows = summary_rows(runs)
    write_csv(out_dir / "summary.csv", keys, runs)
    (out_dir / "summary.md").write_text(md_table(headers, rows) + "\n", encoding="utf-8")

    # claims per rig preset (ideal and e.g. quanser_ip02 evaluated apart); a rig column when any is not ideal
    claims_all = evaluate_claims_by_rig(runs, col.sweeps, failed=[str(c) for c, _ in (failures or [])])
    undecided, every = [], list(claims_all)
    if claims is None:  # fricctl report: the claims these inputs decide, and one line on the rest
        shown = [c for c in claims_all if not c.verdict.startswith("not evaluated")]
        undecided = [c for c in claims_all if c.verdict.startswith("not evaluated")] if shown else []
        claims_all = shown
        claims = bool(shown)
    claims = claims_all if claims else []
    undecided_line = undecided_claims_line(undecided)
    by_rig = bool(claims) and any(c.rig != "ideal" for c in every)
    claim_headers = ["claim"] + (["rig"] if by_rig else []) + ["seed statement", "verdict", "deciding numbers",
                                                               "cost", "criterion"]

    def claim_row(c):
        return [c.key] + ([c.rig] if by_rig else []) + [c.statement, c.verdict, c.evidence, c.cost or "–", c.criterion]

    claim_rows = [claim_row(c) for c in claims]
    if claims:  # every claim, the undecided ones with what they miss
        with open(out_dir / "claims.csv", "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(claim_headers)
            w.writerows(claim_row(c) for c in (every if undecided else claims))

    with figure_style(style or FigureStyle()):
        figures = _figures(col, fig_dir)

    blocks = _blocks(title, col, claims, claim_headers, claim_rows, headers, rows, figures, notes or [],
                     failures or [], undecided_line)
    (out_dir / "report.md").write_text(_render_md(blocks), encoding="utf-8")
    (out_dir / "report.html").write_text(_render_html(title, blocks), encoding="utf-8")
    if echo is not None:
        if claims:
            echo("Claims of the seed")
            echo(text_table(["claim"] + (["rig"] if by_rig else []) + ["verdict", "deciding numbers"],
                            [[c.key] + ([c.rig] if by_rig else []) + [c.verdict, c.evidence] for c in claims],
                            max_width=None))
            if undecided_line:
                echo(undecided_line)
            echo("")
        nd = len(DESCRIPTION_COLUMNS)
        if rows:  # only sweeps given: their tables are in the report, no run table to print
            echo("Summary: runs")
            echo(text_table(headers[:nd], [r[:nd] for r in rows], max_width=None))  # labels whole (stacks)
            echo("")
            echo("Summary: metrics (docs/physics.md § Metrics; units and full headers in summary.md)")
            echo(text_table(["run"] + [registry.header(k) for k in keys[nd:]], [[r[0]] + r[nd:] for r in rows]))
        else:
            echo(f"no run files among the inputs ({len(col.sweeps)} sweep file(s)): no run summary")
        for sw in col.sweeps:
            for rig, fric, rh, rr in compensator_ranking(sw.table, sw.rig):
                echo("")
                echo(f"Compensator ranking, {sw.name}: rig {rig}, friction {fric} (medians over the points that ran "
                     "to the end; every column in report.md)")
                echo(text_table(*terminal_ranking(rh, rr), max_width=None))
        for p, why in col.skipped:
            echo(f"skipped {p}: {why}")
        echo(f"written {out_dir / 'report.md'}, {out_dir / 'report.html'}, {len(figures)} figures in {fig_dir}")
    files = {"md": out_dir / "report.md", "html": out_dir / "report.html", "csv": out_dir / "summary.csv",
             "summary_md": out_dir / "summary.md"}
    if claims:
        files["claims_csv"] = out_dir / "claims.csv"
    return Report(out_dir=out_dir, collection=col, figures=figures, claims=claims, summary_headers=headers,
                  summary_rows=rows, files=files)


def _figures(col: Collection, fig_dir: Path) -> list:
    """Every figure of the report: per group of runs, per claim comparison, per AAD run, per sweep."""
    figures: list = []
    for g, rs in _groups(col.runs).items():
        for fn in (plot_timeseries, plot_error_energy, plot_block):
            f = fn(g, rs, fig_dir)
            if f:
                figures.append(f)
    figures.extend(claim_figures(col.runs, fig_dir))
    for r in col.runs:
        f = plot_aad(r, fig_dir)
        if f:
            figures.append(f)
    for path, doc in col.fits:
        f = plot_fit_document(doc, fig_dir, Path(path).name.removesuffix(".yaml"))
        if f:
            figures.append(f)
    for sw in col.sweeps:
        try:
            figures.extend(plot_sweep(sw, fig_dir))
            f = plot_pareto(sw, fig_dir)
            if f:
                figures.append(f)
        except (KeyError, ValueError, TypeError, IndexError) as exc:
            col.skipped.append((sw.path, f"sweep figure failed ({type(exc).__name__}: {exc})"))
    return figures


def undecided_claims_line(undecided) -> str:
    """One line on the claims a report leaves out because its inputs cannot decide them."""
    if not undecided:
        return ""
    keys = sorted({c.key for c in undecided})
    return (f"Not decided by these inputs: claim{'s' if len(keys) > 1 else ''} {', '.join(f'({k})' for k in keys)} "
            "(the runs each needs: claims.csv); `fricctl reproduce --quick` runs them all.")


def _blocks(title, col, claims, claim_headers, claim_rows, headers, rows, figures, notes, failures,
            undecided_line=""):
    b = [("h1", title)]
    now = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    commits = sorted({str(r.attrs.get("git_commit", ""))[:10] for r in col.runs if r.attrs.get("git_commit")})
    b.append(("p", f"Generated {now} by fricctl {__version__} from {len(col.runs)} run file(s) and "
                   f"{len(col.sweeps)} sweep file(s)" + (f"; runs written at commit(s) {', '.join(commits)}" if commits
                                                        else "") + "."))
    for n in notes:
        b.append(("p", n))
    if claims:
        b.append(("h2", "Claims of the seed"))
        b.append(("p", "For each claim: whether the results given support it, the number that decides it, and "
                       "what the deciding runs spend (control energy ∫u² dt, peak force |u|)."
                       + ("" if undecided_line else " 'not evaluated' means the inputs needed are missing from "
                          "this report's files.")))
        if "rig" in claim_headers:
            b.append(("p", "Each claim is evaluated on each rig alone (column 'rig': the preset of the runs' stored "
                           "config; docs/rig.md § Claims per rig)."))
        b.append(("table", claim_headers, claim_rows))
        if undecided_line:
            b.append(("p", undecided_line))
    if failures:
        b.append(("h2", "Configs that failed"))
        b.append(("table", ["config", "error"], [[str(c), str(e)] for c, e in failures]))
    if col.skipped:
        b.append(("h2", "Files skipped"))
        b.append(("table", ["file", "reason"], [[str(p), str(w)] for p, w in col.skipped]))
    b.append(("h2", "Summary of runs"))
    b.append(("p", "One row per run: what ran, whether it was stabilised, the energy of the position error "
                   "∫(p_ref−p)² dt, the control energy ∫u² dt and the limit-cycle half peak-to-peak amplitude of p "
                   "over the tail (docs/physics.md § Metrics). Every metric (∫θ² dt, cost J, steady-state error, "
                   "limit-cycle frequency, …) is in summary.csv and summary.md."))
    if rows:
        b.append(("table", *core_rows(col.runs)))
        note = roundoff_note(col.runs)
        if note:
            b.append(("p", note))
    else:
        b.append(("p", "No run files were given."))
    if col.sweeps:
        b.append(("h2", "Sweeps"))
        b.append(("table", ["sweep", "kind", "points", "complete", "file"],
                  [[s.name, s.sweep_kind, str(len(s.table)), sweep_incomplete(s) or "yes", str(s.path)]
                   for s in col.sweeps]))
        for sw in col.sweeps:
            b.extend(convergence_blocks(sw))
    ranked = [(sw, r) for sw in col.sweeps for r in compensator_ranking(sw.table, sw.rig)]
    if ranked:
        b.append(("h2", "Compensator ranking"))
        b.append(("p", "Per rig and friction model, one row per compensator setting, ranked by the fraction of its "
                       "points not stabilised, then by the median residual (limit cycle + |steady-state error|, m). "
                       "Every metric is the median and the worst case over the sweep's other axes (parameter "
                       "mismatch, θ0), taken over the points that ran to the end (status success). Stabilised: "
                       "points stabilised / points. Ended early: points stopped before t_final (end stop, "
                       "divergence, event budget, solver failure), with their statuses; they count as not "
                       "stabilised and are left out of the medians. A time to stay within 1 cm that never comes "
                       "counts as inf (docs/compensators.md)."))
        for sw, (rig, fric, headers, rows) in ranked:
            b.append(("h3", f"{sw.name}: rig {rig}, friction {fric}"))
            b.append(("table", headers, rows))
    if col.fits:
        b.append(("h2", "Identification results"))
        b.append(("p", "Friction fitted by `fricctl identify` (docs/identify.md): value, standard error and 95 % "
                       "interval per parameter and step, the residual RMS and the warnings of each fit."))
        b.append(("table", *fit_rows(col.fits)))
    b.append(("h2", "Figures"))
    if not figures:
        b.append(("p", "No figures (no time series in the inputs)."))
    for i, f in enumerate(figures, 1):
        b.append(("figure", f, i))
    return b


def convergence_blocks(sw) -> list:
    """The text of a convergence study with ``metrics:`` (lugre_sigma0): per group a table of each metric's
    reference value, its value and |value − reference| at the two ends of the axis, the fitted log-log slope
    over the fit range and the local slope between the two largest axis values; [] for other sweeps."""
    import math

    from fricctl.analysis import registry
    from fricctl.report.figures.sweeps import local_slope, study_of

    st = study_of(sw)
    groups = {g: d for g, d in (st.get("groups") or {}).items() if isinstance(d, dict) and d.get("metrics")}
    if st.get("kind") != "convergence" or not groups:
        return []
    axn = st.get("axis", "")
    short = registry.field(axn).name.split()[-1]  # the symbol: "bristle stiffness σ0" → σ0
    ref = st.get("reference")
    ref_text = ", ".join(f"{k} = {v}" for k, v in ref.items()) if isinstance(ref, dict) else str(ref)

    def g4(v):
        x = registry.number(v)
        return "—" if x is None else f"{x:.4g}"

    out = [("h3", f"Convergence study {sw.name}")]
    for g, d in groups.items():
        x = [float(v) for v in d["values"]]
        fit = d.get("fit") or {}
        lo, hi = float(fit.get("min", -math.inf)), float(fit.get("max", math.inf))
        out.append(("p", f"{'[' + g + '] ' if len(groups) > 1 else ''}Along {axn} ({registry.field(axn).name}, "
                         f"{x[0]:.3g} … {x[-1]:.3g}); "
                         f"reference runs: {ref_text}. Slope: least-squares d log|metric − reference| / d log {short} "
                         f"over {short} ∈ [{lo:.3g}, {hi:.3g}] (points where the distance is 0 or undefined left out); "
                         f"local: between the two largest {short}."))
        rows = []
        items = list(d["metrics"].items()) + [("dev_p", {"values": d["dev_p"], "reference": [0.0] * len(x),
                                                         "abs_dev": d["dev_p"], "slope": d.get("slope_vs_reference")})]
        for k, md in items:
            r = [v for v in md["reference"] if registry.number(v) is not None]
            rows.append([registry.label(k), g4(r[0]) if r else "—", g4(md["values"][0]), g4(md["values"][-1]),
                         g4(md["abs_dev"][0]), g4(md["abs_dev"][-1]), g4(md.get("slope")),
                         g4(local_slope(x, md["abs_dev"]))])
        out.append(("table", ["metric", "reference", f"at {short} = {x[0]:.3g}", f"at {x[-1]:.3g}",
                              f"|Δ| at {x[0]:.3g}", f"|Δ| at {x[-1]:.3g}", "fitted slope", "local slope"], rows))
    return out


def roundoff_note(runs) -> str:
    """The footnote of the ≈ marks: which runs' tail metrics are set by round-off, at which tolerances."""
    items = []
    for r in runs:
        if r.roundoff_flagged:
            ro = r.roundoff
            items.append(f"{r.name} ({', '.join(sorted(r.roundoff_flagged))}: rtol {float(ro['rtol_run']):g} vs "
                         f"{float(ro['rtol_check']):g})")
    if not items:
        return ""
    return ("≈: set by round-off, not a finding — the value differs by more than max(floor, 10 %) between two "
            "integrator tolerances (simulation.roundoff_check, docs/physics.md § Round-off sensitivity; both "
            "values in the run file's /roundoff): " + "; ".join(items) + ".")


def _md_figure(f, i) -> str:
    vec = f" (vector: [figures/{f.vector.name}](figures/{f.vector.name}))" if f.vector is not None else ""
    return f"![Figure {i}: {f.name}](figures/{f.png.name})\n\n*Figure {i}.* {f.caption}{vec}\n"


def _html_figure(f, i) -> str:
    data = base64.b64encode(f.png_bytes or f.png.read_bytes()).decode("ascii")
    return (f'<figure><img alt="Figure {i}: {html.escape(f.name)}" src="data:image/png;base64,{data}">'
            f"<figcaption><b>Figure {i}.</b> {html.escape(f.caption)}</figcaption></figure>")


#: How each kind of block is written, per output format.
_MD = {"h1": lambda t: f"# {t}\n", "h2": lambda t: f"## {t}\n", "h3": lambda t: f"### {t}\n", "p": lambda t: f"{t}\n",
       "table": lambda h, r: md_table(h, r) + "\n", "figure": _md_figure}
_HTML = {"h1": lambda t: f"<h1>{html.escape(t)}</h1>", "h2": lambda t: f"<h2>{html.escape(t)}</h2>",
         "h3": lambda t: f"<h3>{html.escape(t)}</h3>",
         "p": lambda t: f"<p>{html.escape(t)}</p>", "table": html_table, "figure": _html_figure}


def _render(blocks, writers: dict) -> list:
    return [writers[blk[0]](*blk[1:]) for blk in blocks if blk[0] in writers]


def _render_md(blocks) -> str:
    return "\n".join(_render(blocks, _MD))


_CSS = """
body{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:1em 0;font-size:0.85em}
th,td{border:1px solid #bbb;padding:3px 6px;text-align:left;vertical-align:top}
th{background:#eee} figure{margin:1.5em 0} figure img{max-width:100%;border:1px solid #ddd}
figcaption{font-size:0.9em;color:#444}
"""


def _render_html(title, blocks) -> str:
    head = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
            f"<title>{html.escape(title)}</title>", f"<style>{_CSS}</style></head><body>"]
    return "\n".join(head + _render(blocks, _HTML) + ["</body></html>"]) + "\n"


def report_json(rep: Report) -> str:
    """Machine-readable digest (claims and figure list)."""
    return json.dumps({
        "claims": [c.__dict__ for c in rep.claims],
        "figures": [str(f.png) for f in rep.figures],
        "runs": [str(r.path) for r in rep.collection.runs],
    }, indent=2, default=str)
