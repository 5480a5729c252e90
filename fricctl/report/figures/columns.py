"""Reading a sweep table for its figures: which columns are axes, series, metrics, and which rows ran."""

from __future__ import annotations

from fricctl.analysis import registry
from fricctl.report.collect import SweepData, decode
from fricctl.sim.status import Status

#: Statuses of sweep points without results to draw: not computed yet, no controller, an error, or a
#: solver that gave up (the other failures -- nonfinite, event budget, timeout -- still carry metrics).
NOT_RUN = frozenset(s.value for s in (Status.PENDING, Status.ERROR, Status.DESIGN_ERROR, Status.FAILED))

def numeric_cols(df):
    import pandas as pd

    return [c for c in df.columns if pd.api.types.is_numeric_dtype(df[c]) and not pd.api.types.is_bool_dtype(df[c])]


def pick_col(df, candidates):
    """First candidate that is a column: exact names first, then case-insensitive."""
    cols = [str(c) for c in df.columns]
    for c in candidates:
        if c in cols:
            return c
    for c in candidates:
        hits = [x for x in cols if x.lower() == c.lower()]
        if len(hits) == 1:
            return hits[0]
    return None


def label_cols(df, attrs: dict | None = None, exclude=()):
    """Columns describing which series a row belongs to (non-numeric sweep axes, controller, …)."""
    out = []
    names = list(decode((attrs or {}).get("axis_names", [])) or [])
    for n in names:
        c = pick_col(df, [str(n)])
        if c is not None and c not in exclude and not registry.is_numeric_column(df[c]) and df[c].nunique() > 1:
            out.append(c)
    if out:
        return out
    cands = ["controller", "controller_kind", "smoothing", "sign", "series", "label", "design", "variant", "model"]
    return [c for c in (pick_col(df, [x]) for x in cands)
            if c is not None and c not in exclude and df[c].nunique() > 1]


def series_label(key, cols) -> str:
    key = key if isinstance(key, tuple) else (key,)
    return registry.series_label(cols, key)


def axis_columns(sw: SweepData) -> list:
    """The sweep's axes (attrs ``axis_names``) that are columns of its table, in axis order."""
    names = [str(n) for n in (decode(sw.attrs.get("axis_names", [])) or [])]
    return [c for c in (pick_col(sw.table, [n]) for n in names) if c is not None]


def valid_rows(df):
    """Drop points that have not run (status pending/error) from a sweep table."""
    st = pick_col(df, ["status"])
    if st is None:
        return df
    bad = df[st].astype(str).isin(NOT_RUN)
    return df[~bad]
