"""Comparison reports: summary tables, figures, Markdown and self-contained HTML.

``build_report(paths, out_dir)`` reads run and sweep result files (files or folders of them),
and writes into ``out_dir``::

    summary.csv, summary.md          one row per run, every column (description + docs/physics.md § Metrics)
    claims.csv                       the seed's claims with verdict, deciding number and cost (only when a
                                     claim is decided by the inputs, always in ``fricctl reproduce``)
    figures/<name>.png, .svg         every figure as PNG and SVG (``style``: PDF or PNG only, paper style, size)
    report.md                        core summary table (9 columns), claims, figures (relative links)
    report.html                      self-contained: figures embedded as base64 PNG, inline CSS,
                                     no external resources

Figures
-------
Titles, axis labels and legends name what is shown (metric and config-field names with units from
:mod:`fricctl.analysis.registry`), never a dotted key or a file name; captions name the runs.

* ``<group>_timeseries``: cart position p(t), pole angle θ(t) and applied force u(t), overlaying the
  runs of a group (a group is the ``figN`` prefix of a run's file or run name, e.g. ``fig3_lugre`` →
  ``fig3``; runs without such a prefix form the group ``runs``), with a zoom column on the initial
  transient when a long horizon would squash it.
* ``<group>_error_energy``: energy of the error signal E(t) = ∫₀ᵗ (p_ref − p)² dt (seed Fig. 1b).
* ``<group>_block``: block-plant runs: x(t), v(t), friction force F(t) and the F(v) hysteresis loop.
* ``<run>_aad``: for runs with an ``/aad`` group, in two columns, whatever of these exists: position
  without/with AAD, true and estimated disturbance (seed Fig. 4), spectrum with the picked
  frequencies, amplitude and phase estimates (θ(t) itself when those are missing).
* sweeps (root attr ``kind="sweep"``): a plain grid against its own axes (``<sweep>_grid``); metric vs
  swept parameter on a log axis with the unsmoothed limit (convergence); robustness heat maps over
  the (M, m) scales; domain-of-attraction maps over (θ0, ω0), one panel per controller.

Reading is defensive: a dataset that does not exist is skipped, never an error. A file that is
not a readable fricctl result raises :class:`fricctl.errors.ResultFileError` (one line, exit 2)
when it was named explicitly; inside a folder it is listed as skipped in the report.

Modules: :mod:`~fricctl.report.collect` (result files → RunData/SweepData), :mod:`~fricctl.report.tables`
(summary rows; Markdown, HTML, text and CSV tables), :mod:`~fricctl.report.figures` (time series, AAD,
sweeps) and :mod:`~fricctl.report.render` (:func:`build_report`, Markdown/HTML/JSON output).
"""

from fricctl.report.collect import Collection, RunData, SweepData, collect, figure_group, load_run, load_sweep
from fricctl.report.figures import FigureOut, plot_aad, plot_sweep
from fricctl.report.figures.base import FigureStyle
from fricctl.report.render import Report, build_report, report_json
from fricctl.report.tables import DESCRIPTION_COLUMNS, METRIC_COLUMNS, SUMMARY_COLUMNS, summary_rows

__all__ = ["build_report", "collect", "report_json", "load_run", "load_sweep", "figure_group", "Report",
           "Collection", "RunData", "SweepData", "FigureOut", "FigureStyle", "plot_aad", "plot_sweep", "summary_rows",
           "DESCRIPTION_COLUMNS", "METRIC_COLUMNS", "SUMMARY_COLUMNS"]
