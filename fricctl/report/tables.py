"""The report's tables: summary columns, cell formatting, and Markdown, HTML, text and CSV tables.

Metric headers come from :mod:`fricctl.analysis.registry` (full ``label`` in the files, short ``header`` in
the terminal); the number format of each column is the table's own.
"""

from __future__ import annotations

import csv
import html
import math
from pathlib import Path

import numpy as np

from fricctl.analysis import registry

#: Descriptive columns of the summary table (key, header).
DESCRIPTION_COLUMNS = [
    ("run", "run"),
    ("group", "group"),
    ("friction", "friction model"),
    ("controller", "controller"),
    ("order", "order"),
    ("design_model", "design model"),
    ("smoothing", "smoothing"),
    ("compensator", "compensator"),
    ("rig", "rig"),
    ("theta0", "θ0 [rad]"),
]

#: Metric columns (docs/physics.md § Metrics): (key, number format); headers from the registry.
METRIC_COLUMNS = [
    ("status", "{}"),
    ("stabilized", "{}"),
    ("converged", "{}"),
    ("ise_position", "{:.4g}"),
    ("ise_angle", "{:.4g}"),
    ("cost", "{:.4g}"),
    ("control_energy", "{:.4g}"),
    ("steady_state_error", "{:.3g}"),
    ("lc_amplitude", "{:.3g}"),
    ("lc_amplitude_theta", "{:.3g}"),
    ("lc_frequency_hz", "{:.3g}"),
]

#: Every column key of the summary table, in order.
SUMMARY_COLUMNS = [k for k, _ in DESCRIPTION_COLUMNS] + [k for k, _ in METRIC_COLUMNS]

#: Compensator metrics and the round-off flag, shown as extra columns when any run has them (all stay in the
#: run files).
EXTRA_METRIC_KEYS = ["before_lc_amplitude", "after_lc_amplitude", "lc_amplitude_ratio", "before_ise_position",
                     "after_ise_position", "tail_roundoff_sensitive"]


def lc_amplitude_ratio(metrics: dict):
    """after/before limit-cycle amplitude of an AAD run (the direction of its printed table), or None.

    The run file stores the reciprocal, ``lc_amplitude_reduction`` (before/after), unchanged for files
    already written; every table shows this one."""
    b, a = registry.number(metrics.get("before_lc_amplitude")), registry.number(metrics.get("after_lc_amplitude"))
    if b is None or a is None or b <= 0:
        return None
    return a / b


def extra_metric_keys(runs) -> list:
    """Those of :data:`EXTRA_METRIC_KEYS` present in any run, in that order."""
    have = set()
    for r in runs:
        have.update(k for k, v in r.metrics.items() if isinstance(v, (int, float, np.number)))
        if lc_amplitude_ratio(r.metrics) is not None:
            have.add("lc_amplitude_ratio")
    return [k for k in EXTRA_METRIC_KEYS if k in have]


def fmt(v, spec: str = "{:.4g}") -> str:
    """Format a table cell: missing as ``–``, booleans as yes/no, integers whole, numbers with ``spec``."""
    if v is None or (isinstance(v, str) and v == ""):
        return "–"
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)) and spec == "{:.4g}":
        return str(int(v))
    if isinstance(v, (float, np.floating)) and not math.isfinite(float(v)):
        return str(float(v))
    return registry.fmt(v, spec)


def summary_row(run) -> dict:
    """One summary-table row of a :class:`~fricctl.report.collect.RunData` (raw values), keyed by
    :data:`SUMMARY_COLUMNS` (+ the extra metrics it has)."""
    out = {
        "run": run.name, "group": run.group, "friction": run.friction_model,
        "controller": run.controller_kind, "order": run.order, "design_model": run.design_model,
        "smoothing": run.smoothing, "compensator": run.compensator, "rig": run.rig, "theta0": run.theta0,
    }
    for k, _ in METRIC_COLUMNS:
        out[k] = run.metrics.get(k, "")
    for k in extra_metric_keys([run]):
        out[k] = run.metrics.get(k, "")
    if "lc_amplitude_ratio" in out:
        out["lc_amplitude_ratio"] = lc_amplitude_ratio(run.metrics)
    return out


#: Appended to a cell whose metric the round-off check flagged (report footnote: ROUNDOFF_NOTE).
ROUNDOFF_MARK = " ≈"


def marked(run, key: str, text: str) -> str:
    """``text`` with :data:`ROUNDOFF_MARK` when ``key`` is a metric of ``run`` set by round-off."""
    return text + ROUNDOFF_MARK if key in getattr(run, "roundoff_flagged", ()) else text


def summary_rows(runs) -> tuple[list, list, list]:
    """(keys, headers, formatted rows) of the summary table."""
    extra = extra_metric_keys(runs)
    keys = SUMMARY_COLUMNS + extra
    headers = [h for _, h in DESCRIPTION_COLUMNS] + [registry.label(k) for k in keys[len(DESCRIPTION_COLUMNS):]]
    specs = ["{}"] * len(DESCRIPTION_COLUMNS) + [s for _, s in METRIC_COLUMNS] + ["{:.3g}"] * len(extra)
    specs[[k for k, _ in DESCRIPTION_COLUMNS].index("theta0")] = "{:.4g}"
    rows = []
    for r in runs:
        d = summary_row(r)
        rows.append([marked(r, k, fmt(d.get(k, ""), s)) for k, s in zip(keys, specs)])
    return keys, headers, rows


#: The core summary of report.md/html (the full table is summary.csv and summary.md): what ran and how it did.
CORE_COLUMNS = [("run", "run"), ("controller", "controller"), ("friction", "friction"), ("compensator", "compensator"),
                ("theta0", "θ0 [rad]"), ("stabilized", None), ("ise_position", None), ("control_energy", None),
                ("lc_amplitude", None)]


def controller_text(run) -> str:
    """``NOC5 (augmented: sigmoid(a=100))``, ``LQR (viscous)``, ``none``: controller, order and design model."""
    kind = run.controller_kind
    if kind not in ("lqr", "noc"):
        return kind.replace("_", " ")
    name = kind.upper() + (str(run.order) if kind == "noc" else "")
    design = run.design_model + (f": {run.smoothing}" if run.smoothing not in ("", "exact") else "")
    return f"{name} ({design})" if design else name


def core_rows(runs) -> tuple[list, list]:
    """(headers, formatted rows) of the core summary table (:data:`CORE_COLUMNS`, and a "rig" column after
    the compensator when any run is not on the ideal rig)."""
    specs = dict(METRIC_COLUMNS)
    cols = list(CORE_COLUMNS)
    if any(r.rig != "ideal" for r in runs):
        cols.insert(4, ("rig", "rig"))
    headers = [h or registry.label(k) for k, h in cols]
    rows = []
    for r in runs:
        d = summary_row(r)
        d["controller"] = controller_text(r)
        rows.append([marked(r, k, fmt(d.get(k, ""), "{:.4g}" if k == "theta0" else specs.get(k, "{}")))
                     for k, _ in cols])
    return headers, rows


def write_csv(path: Path, keys: list, runs) -> None:
    """Summary table as CSV (raw values, full precision) with the file of each run."""
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(keys + ["file"])
        for r in runs:
            d = summary_row(r)
            w.writerow([_csv_cell(d.get(k, "")) for k in keys] + [str(r.path)])


def _csv_cell(v):
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v))
    if isinstance(v, np.generic):
        return v.item()
    return v


def md_table(headers, rows) -> str:
    """A GitHub-flavoured Markdown table."""
    def esc(s):
        return str(s).replace("|", "\\|").replace("\n", " ")

    lines = ["| " + " | ".join(esc(h) for h in headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    lines += ["| " + " | ".join(esc(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def html_table(headers, rows) -> str:
    """An HTML table (cells escaped)."""
    out = ["<table>", "<thead><tr>" + "".join(f"<th>{html.escape(str(h))}</th>" for h in headers) + "</tr></thead>",
           "<tbody>"]
    for row in rows:
        out.append("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>")
    out.append("</tbody></table>")
    return "\n".join(out)


def text_table(headers, rows, max_width: int | None = 28, limit: int | None = None) -> str:
    """Fixed-width table for the terminal, within ``limit`` columns (default: the terminal's width, 100 when
    not a terminal; :mod:`fricctl.term`): cells longer than ``max_width`` (None: any that do not fit)
    are wrapped in their column, and a table still too wide is split into tables of fewer columns."""
    from fricctl.term import table

    return table(headers, rows, max_width=max_width, limit=limit)
