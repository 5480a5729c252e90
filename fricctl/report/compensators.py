"""The compensator benchmark's aggregation: setting labels and the ranking table per rig and friction model.

A benchmark sweep (``configs/benchmarks/compensators.yaml``) has a ``compensator`` axis (a mapping or a
stack per value) beside friction model, θ0, rig and the mismatch ``estimate.scale``. One ranking row is one
compensator *setting* (every given field but the mismatch scale), aggregated over the other axes:

* a point **ran to the end** when its status is ``success``. Any other status (``hit_track_limit``,
  ``diverged``, ``event_budget``, any failure) ended it early: its tail metrics describe a truncated run,
  so it is left out of every median and worst case, counted in the ``ended early`` column (with its
  statuses) and as not stabilised;
* the ranking is by the fraction of points not stabilised, then by the median residual
  (limit cycle + |steady-state error|) over the points that ran to the end.
"""

from __future__ import annotations

import json
from collections import Counter

import numpy as np

from fricctl.analysis import registry
from fricctl.report.tables import fmt

#: the ranking's metric columns, each as median and worst case over the points that ran to the end
RANKING_METRICS = ["residual", "lc_amplitude", "steady_state_error", "ise_position", "control_energy", "peak_force",
                   "settle_time_1cm", "max_abs_position"]

#: the status of a point that ran to t_final (every other status ended it early)
RAN = "success"


def _decode(value):
    if isinstance(value, str):
        try:
            return json.loads(value)
        except ValueError:
            return value
    return value


def _options(c: dict, skip=("kind",)) -> list[str]:
    """``k=v`` for the given fields of one entry (nested mappings dotted; a true flag as its bare name)."""
    out = []
    for k, v in c.items():
        if k in skip:
            continue
        if isinstance(v, dict):
            out += [f"{k}.{x}" for x in _options(v, skip=("scale",) if k == "estimate" else ())]
        elif v is True:
            out.append(str(k))
        else:
            out.append(f"{k}={registry.value_text(v) if isinstance(v, float) else v}")
    return out


def compensator_label(value) -> tuple[str, float]:
    """(label, mismatch scale) of a compensator axis value (a mapping, a list of them, or its JSON text).

    The label names each kind with the fields given beside it, except the mismatch ``estimate.scale``
    (``integral + lugre_observer``, ``dither (amplitude=1, frequency_hz=10)``,
    ``aad (sigma=0.1, bias=cancel, sign_regressor)``), so two settings never share a label; the scale
    is that of the model-based entry (1 if none).
    """
    value = _decode(value)
    if isinstance(value, str):
        return value, 1.0
    items = value if isinstance(value, list) else [value]
    names, scale = [], 1.0
    for c in items:
        if not isinstance(c, dict):
            continue
        kind = str(c.get("kind", "none"))
        opts = _options(c)
        names.append(f"{kind} ({', '.join(opts)})" if opts else kind)
        est = c.get("estimate") or {}
        if isinstance(est, dict) and est.get("scale") is not None:
            scale = float(est["scale"])
    names = [n for n in names if n != "none"] or ["none"]
    return " + ".join(names), scale


def setting_label(value) -> str:
    """:func:`compensator_label` with the mismatch: ``lugre_observer ×0.7`` (exact: the label alone)."""
    label, scale = compensator_label(value)
    return label if scale == 1.0 else f"{label} ×{scale:g}"


def rig_label(value, default: str = "ideal") -> str:
    """The rig of a point: the preset name, with any field given beside it (``quanser_ip02 (sampling.rate_hz=1000)``)."""
    value = _decode(value)
    if value is None or (isinstance(value, float) and np.isnan(value)):
        return default
    if isinstance(value, dict):
        opts = _options(value, skip=("preset",))
        name = str(value.get("preset", "ideal"))
        return f"{name} ({', '.join(opts)})" if opts else name
    return str(value)


def is_benchmark(df) -> bool:
    """Whether a sweep table is a compensator benchmark (a ``compensator`` column and the residual)."""
    return df is not None and "compensator" in df and "residual" in df


def labelled(df, rig: str = "ideal"):
    """The table with ``_label`` (setting without mismatch), ``_setting`` (with it), ``_rig`` and ``_ran``
    (status ``success``) columns."""
    rigs = [rig_label(v, rig) for v in df["rig"]] if "rig" in df else [rig] * len(df)
    status = df["status"].astype(str) if "status" in df else np.full(len(df), RAN)
    return df.assign(_label=[compensator_label(v)[0] for v in df["compensator"]],
                     _setting=[setting_label(v) for v in df["compensator"]], _rig=rigs,
                     _ran=np.asarray(status) == RAN)


def panels(df):
    """``[((rig, friction model), sub-table), …]`` of a :func:`labelled` table: rig by rig, the friction
    models within each in table order."""
    fcol = "plant.friction.model" if "plant.friction.model" in df else None
    rigs = list(dict.fromkeys(df["_rig"]))
    frics = list(dict.fromkeys(df[fcol].astype(str))) if fcol else ["all"]
    out = []
    for rg in rigs:
        for fric in frics:
            sub = df[(df["_rig"] == rg).to_numpy() & ((df[fcol].astype(str) == fric).to_numpy() if fcol else True)]
            if len(sub):
                out.append(((str(rg), fric), sub))
    return out


def not_stabilised(g) -> int:
    """Points of a group not stabilised: ended early, or ran to the end without holding the pole."""
    stab = g["stabilized"].astype(bool).to_numpy() if "stabilized" in g else np.ones(len(g), bool)
    return int(np.sum(~(stab & g["_ran"].to_numpy())))


def ended_early_text(g) -> str:
    """``0``, or the count of points that ended early with their statuses: ``3 (hit_track_limit)``."""
    bad = g.loc[~g["_ran"], "status"].astype(str) if "status" in g else []
    if not len(bad):
        return "0"
    c = Counter(bad)
    return f"{len(bad)} (" + ", ".join(f"{s} {n}" if len(c) > 1 else s for s, n in c.most_common()) + ")"


def _worst(key, vals):
    # worst = largest, except steady-state error: largest magnitude; a settling time that never comes: inf
    vals = np.abs(vals) if key == "steady_state_error" else vals
    if not vals.size:
        return None
    if key == "settle_time_1cm":
        return float(np.max(vals))
    return float(np.nanmax(vals)) if np.isfinite(vals).any() else float("nan")


def _median(key, vals):
    if not vals.size:
        return None  # no point ran to the end: shown as –
    return float(np.median(np.abs(vals) if key == "steady_state_error" else vals))


def compensator_ranking(df, rig: str = "ideal") -> list:
    """Ranking tables of a compensator benchmark sweep: ``[(rig, friction model, headers, rows), …]``.

    One table per rig (column ``rig``, else ``rig``: the sweep's own) and friction model (column
    ``plant.friction.model``), one row per compensator setting (:func:`compensator_label`), ranked by the
    fraction of its points not stabilised, then by the median residual. Every metric is the median and the
    worst case over the points that ran to the end (status success); the points that ended early are
    only counted (module docstring). A settling time that never comes (inf; NaN in older tables) counts as
    the worst. Empty when the table is not a benchmark (:func:`is_benchmark`).
    """
    if not is_benchmark(df):
        return []
    df = labelled(df, rig)
    out = []
    for (rg, fric), sub in panels(df):
        rows = []
        for lab, g in sub.groupby("_label", sort=False):
            ran = g[g["_ran"].to_numpy()]
            n_bad = not_stabilised(g)
            cells = [lab, f"{len(g) - n_bad}/{len(g)}", ended_early_text(g)]
            med_res = _median("residual", ran["residual"].astype(float).to_numpy())
            med_res = float("nan") if med_res is None else med_res
            for key in RANKING_METRICS:
                vals = ran[key].astype(float).to_numpy() if key in ran else np.full(len(ran), np.nan)
                if key == "settle_time_1cm":
                    vals = np.where(np.isfinite(vals), vals, np.inf)
                cells += [fmt(_median(key, vals), "{:.3g}"), fmt(_worst(key, vals), "{:.3g}")]  # None: –
            rows.append(((n_bad / len(g), not np.isfinite(med_res), med_res if np.isfinite(med_res) else 0.0), cells))
        rows.sort(key=lambda r: r[0])
        headers = ["rank", "compensator", "stabilised", "ended early"]
        for key in RANKING_METRICS:
            headers += [f"{registry.label(key)} median", "worst"]
        out.append((rg, fric, headers, [[str(i)] + c for i, (_, c) in enumerate(rows, 1)]))
    return out


#: the metrics of the ranking printed in the terminal (key, with its worst case); the report has them all
TERMINAL_METRICS = [("residual", True), ("lc_amplitude", False), ("steady_state_error", False),
                    ("control_energy", False)]


def terminal_ranking(headers, rows) -> tuple[list, list]:
    """(headers, rows) of a ranking table cut to its first four columns and :data:`TERMINAL_METRICS`."""
    idx = list(range(4))
    for key, worst in TERMINAL_METRICS:
        i = headers.index(f"{registry.label(key)} median")
        idx += [i, i + 1] if worst else [i]
    return [headers[i] for i in idx], [[r[i] for i in idx] for r in rows]


__all__ = ["RANKING_METRICS", "compensator_label", "setting_label", "rig_label", "is_benchmark", "labelled", "panels",
           "not_stabilised", "ended_early_text", "compensator_ranking", "terminal_ranking"]
