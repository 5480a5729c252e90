"""Studies over a finished grid: robustness, convergence, domain of attraction; the end-of-sweep summary.

Each study groups the points by the axes it does not analyse (e.g. one group per controller) and
reduces each group to a few numbers, stored as the file's ``study`` attribute (JSON) and, for the
convergence study, as table columns (``dev_p``, ``dev_theta``, ``is_reference``).
"""

from __future__ import annotations

import numpy as np

from fricctl.sim.status import Status
from fricctl.sweep.grid import Grid


def _group_rows(grid: Grid, exclude: set, values=None) -> dict:
    """Point indices by their values on the axes other than ``exclude`` (``values``: grid.values, if at hand)."""
    groups: dict = {}
    for i, vals in enumerate(grid.values if values is None else values):
        key = tuple((k, v) for k, v in vals.items() if k not in exclude)
        groups.setdefault(key, []).append(i)
    return groups


def _metric(rows, idx, name: str, default=None) -> list:
    """Metric ``name`` of the rows ``idx`` (``default`` where a row has none): one column read of a
    streamed file (:meth:`fricctl.sweep.stream.FileRows.metric`), else row by row."""
    if hasattr(rows, "metric"):
        return rows.metric(name, idx, default)
    return [rows[i]["metrics"].get(name, default) for i in idx]


def _label(key) -> str:
    short = [k.split(".")[-1] for k, _ in key]
    names = [s if short.count(s) == 1 else ".".join(k.split(".")[-2:]) for s, (k, _) in zip(short, key)]
    return ", ".join(f"{n}={v}" for n, (_, v) in zip(names, key)) or "all"


def postprocess(grid: Grid, results) -> dict:
    """Study results (also stored as table columns ``dev_p``, ``dev_theta``); see module docstring.

    ``results``: key → row, or the rows in grid order (:class:`fricctl.sweep.stream.FileRows`)."""
    st = grid.sweep.study
    kind = st.get("kind")
    rows = [results[k] for k in grid.keys] if isinstance(results, dict) else results
    if kind == "convergence":
        return _convergence(grid, rows, st)
    if kind == "doa":
        return _doa(grid, rows, st)
    if kind == "robustness":
        return _robustness(grid, rows, st)
    return {}


def _robustness(grid: Grid, rows, st) -> dict:
    """Per variant (the axes other than the mass axes): stabilised count, limit-cycle amplitude."""
    excl = {st.get("M", "plant.M"), st.get("m", "plant.m")}
    out = {}
    for key, idx in _group_rows(grid, excl).items():
        ok = np.array([bool(v) for v in _metric(rows, idx, "stabilized", False)], dtype=bool)
        lc = np.array([float(v) for v in _metric(rows, idx, "lc_amplitude", np.nan)], dtype=float)
        ise = np.array([float(v) for v in _metric(rows, idx, "ise_position", np.nan)], dtype=float)
        fin = np.isfinite(lc)
        out[_label(key)] = {"n_points": len(idx), "n_stabilized": int(ok.sum()),
                            "lc_amplitude_median": float(np.median(lc[fin])) if fin.any() else float("nan"),
                            "lc_amplitude_max": float(np.max(lc[fin])) if fin.any() else float("nan"),
                            "ise_position_median": float(np.nanmedian(ise)) if np.isfinite(ise).any() else float("nan")}
    return {"kind": "robustness", "groups": out}


def _convergence(grid: Grid, rows, st) -> dict:
    """Deviation of each point's p(t), θ(t) from a reference run, per group of the other axes.

    ``reference: max | min``: the run at the largest / smallest value of the axis (the sharpest
    approximation; the most extreme *successful* run if that one failed). ``reference: {axis:
    value}``: the run at the same axis value with that other axis at ``value`` — e.g. the exact
    plant (``plant.friction.smooth_plant.sign: exact``) against the smoothed one. dev_p =
    max_t |p(t) − p_ref(t)| on the stored trajectory grid; NaN when either run did not succeed.
    The rate is the least-squares slope of log dev against log(axis value) over the non-reference
    points; ``slope_successive`` uses max_t |p_{k+1} − p_k| between neighbouring axis values
    instead (no reference needed).

    ``metrics: [name, …]`` also compares those metrics of each point with its reference run's: per group
    and metric, the values, the reference's, |value − reference| and its log-log slope. ``fit: {min, max}``
    limits every fitted slope to the axis values in [min, max] (where the deviation is a power law).
    """
    ax = st["axis"]
    ref_mode = st.get("reference", "max")
    dev_p = np.full(grid.n, np.nan)
    dev_th = np.full(grid.n, np.nan)
    ok = [r["status"] == Status.SUCCESS and r.get("traj") is not None for r in rows]
    is_ref = np.zeros(grid.n, bool)

    def dev(i, j):
        a, b = rows[i]["traj"][0], rows[j]["traj"][0]
        return float(np.nanmax(np.abs(a[:, 0] - b[:, 0]))), float(np.nanmax(np.abs(a[:, 1] - b[:, 1])))

    groups_out = {}
    ref_of: dict = {}  # point → its reference point (both succeeded or not)
    excl = {ax} | (set(ref_mode) if isinstance(ref_mode, dict) else set())
    for key, idx in _group_rows(grid, excl).items():
        if isinstance(ref_mode, dict):
            cand = [i for i in idx if all(grid.values[i][k] == v for k, v in ref_mode.items())]
            is_ref[cand] = True
            test = [i for i in idx if i not in cand]
            by_val = {grid.values[i][ax]: i for i in cand}
            for i in test:
                j = by_val.get(grid.values[i][ax])
                if j is not None:
                    ref_of[i] = j
                if j is not None and ok[i] and ok[j]:
                    dev_p[i], dev_th[i] = dev(i, j)
            idx = test
            ref_value = None
            tested = {k: sorted({str(grid.values[i][k]) for i in test}) for k in ref_mode}
        vals = np.array([float(grid.values[i][ax]) for i in idx])
        order = np.argsort(vals)
        idx = [idx[o] for o in order]
        vals = vals[order]
        if not isinstance(ref_mode, dict):
            tested = {}
            good = [i for i in idx if ok[i]]
            ref = (good[-1] if ref_mode == "max" else good[0]) if good else None
            ref_value = float(grid.values[ref][ax]) if ref is not None else None
            if ref is not None:
                is_ref[ref] = True
            for i in idx:
                if ref is not None:
                    ref_of[i] = ref
                if ref is not None and ok[i]:
                    dev_p[i], dev_th[i] = dev(i, ref)
        succ = np.array([dev(i, j)[0] if ok[i] and ok[j] and not isinstance(ref_mode, dict) else np.nan
                         for i, j in zip(idx[:-1], idx[1:])])
        mid = np.sqrt(vals[:-1] * vals[1:]) if np.all(vals > 0) else (vals[:-1] + vals[1:]) / 2
        lo, hi = (float((st.get("fit") or {}).get(k, d)) for k, d in (("min", -np.inf), ("max", np.inf)))
        fit = [k for k, i in enumerate(idx) if (isinstance(ref_mode, dict) or float(grid.values[i][ax]) != ref_value)
               and lo <= vals[k] <= hi]
        groups_out[_label(key)] = {
            "axis": ax, "values": vals.tolist(), "reference": ref_mode if isinstance(ref_mode, dict) else ref_mode,
            "reference_value": ref_value,
            "dev_p": [float(dev_p[i]) for i in idx], "dev_theta": [float(dev_th[i]) for i in idx],
            "successive_dev_p": succ.tolist(), "slope_successive": _loglog_slope(mid, succ),
            "slope_vs_reference": _loglog_slope(vals[fit], dev_p[np.array(idx, int)[fit]] if idx else []),
            "slope_theta_vs_reference": _loglog_slope(vals[fit], dev_th[np.array(idx, int)[fit]] if idx else []),
            "status": [rows[i]["status"] for i in idx],
            "fit": {"min": lo, "max": hi, "values": vals[fit].tolist()},
            "tested": tested,
        }
        if st.get("metrics"):
            groups_out[_label(key)]["metrics"] = _metric_convergence(rows, idx, ref_of, ok, vals, fit, st["metrics"])
    return {"kind": "convergence", "axis": ax, "reference": ref_mode, "groups": groups_out,
            "columns": {"dev_p": dev_p, "dev_theta": dev_th, "is_reference": is_ref}}


def _metric_convergence(rows, idx, ref_of, ok, vals, fit, names) -> dict:
    """Per metric: its value at the points ``idx`` (sorted along the axis), their reference runs' value,
    |value − reference| and the log-log slope of that against the axis values ``vals[fit]`` (NaN where
    either run did not succeed or a metric is missing)."""
    refs = [ref_of.get(i) for i in idx]
    out = {}
    for name in names:
        mine = [float(x) if registry_number(x) is not None else np.nan for x in _metric(rows, idx, name, np.nan)]
        have = [j for j in refs if j is not None]
        rv = dict(zip(have, _metric(rows, have, name, np.nan))) if have else {}
        ref = [float(rv[j]) if j is not None and ok[j] and registry_number(rv[j]) is not None else np.nan for j in refs]
        mine = [m if ok[i] else np.nan for m, i in zip(mine, idx)]
        d = np.abs(np.array(mine, float) - np.array(ref, float)) if idx else np.zeros(0)
        out[name] = {"values": mine, "reference": ref, "abs_dev": d.tolist(),
                     "slope": _loglog_slope(vals[fit], d[fit]) if idx else float("nan")}
    return out


def registry_number(x):
    """A metric value as a finite float, or None (bool counts as a number: 0/1)."""
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if np.isfinite(v) else None


def _loglog_slope(x, y) -> float:
    x, y = np.asarray(x, float), np.asarray(y, float)
    m = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    if m.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(x[m]), np.log(y[m]), 1)[0])


def _doa(grid: Grid, rows, st) -> dict:
    tax, oax = st["theta"], st.get("omega")
    groups_out = {}
    values = list(grid.values)  # each point's axis values, computed once
    for key, idx in _group_rows(grid, {tax, oax} - {None}, values).items():
        th = np.array([float(values[i][tax]) for i in idx])
        om = np.array([float(values[i][oax]) for i in idx]) if oax else np.zeros(len(idx))
        ok = np.array([bool(v) for v in _metric(rows, idx, "stabilized", False)], dtype=bool)
        om0 = om[np.argmin(np.abs(om))]
        line = np.isclose(om, om0)
        thl, okl = th[line], ok[line]
        max_any = float(np.max(np.abs(thl[okl]))) if okl.any() else 0.0
        # contiguous: largest r with every grid θ0, |θ0| ≤ r (at ω0 ≈ 0), stabilised
        order = np.argsort(np.abs(thl))
        r = 0.0
        for o in order:
            if not okl[o]:
                break
            r = float(abs(thl[o]))
        groups_out[_label(key)] = {"n_points": len(idx), "n_stabilized": int(ok.sum()),
                                   "fraction": float(ok.mean()) if ok.size else 0.0, "omega0_line": float(om0),
                                   "max_stabilized_abs_theta0": max_any, "contiguous_abs_theta0": r}
    return {"kind": "doa", "theta": tax, "omega": oax, "groups": groups_out}



def summary_lines(outcome) -> list[str]:
    """Human-readable end-of-sweep summary (counts and study figures) of a :class:`fricctl.sweep.execute.SweepOutcome`."""
    lines = []
    c = ", ".join(f"{k} {v}" for k, v in sorted(outcome.counts.items(), key=lambda kv: -kv[1]))
    lines.append(f"sweep: {outcome.n_points} points ({outcome.n_kept} kept, {outcome.n_run} run) in "
                 f"{outcome.wall_time:.1f} s: {c}")
    st = outcome.study or {}
    if st.get("kind") == "convergence":
        for g, d in st["groups"].items():
            rv = d["reference_value"]
            rdesc = (", ".join(f"{k}={v}" for k, v in d["reference"].items()) if isinstance(d["reference"], dict)
                     else f"{d['axis']} = {rv:g}" if rv is not None else "none succeeded")
            lines.append(f"convergence [{g}] along {d['axis']} (reference: {rdesc}):")
            for v, dp, dt, s in zip(d["values"], d["dev_p"], d["dev_theta"], d["status"]):
                lines.append(f"  {v:>12.4g}  max|p − p_ref| {dp:10.3e}  max|θ − θ_ref| {dt:10.3e}  {s}")
            lines.append(f"  log-log slope d log(dev) / d log({d['axis'].split('.')[-1]}): max|p − p_ref| "
                         f"{d['slope_vs_reference']:.3f}, max|θ − θ_ref| {d['slope_theta_vs_reference']:.3f}; "
                         f"successive differences max|p_k+1 − p_k|: {d['slope_successive']:.3f}")
            for name, md in (d.get("metrics") or {}).items():
                ref = [r for r in md["reference"] if np.isfinite(r)]
                vals = " ".join(f"{x:.4g}" for x in md["values"])
                lines.append(f"  {name}: reference {ref[0] if ref else float('nan'):.6g}; values {vals}; "
                             f"slope of |value − reference| {md['slope']:.3f}")
    elif st.get("kind") == "robustness":
        lines.append("robustness (true-plant masses varied, design nominal):")
        for g, d in st["groups"].items():
            lines.append(f"  [{g}] stabilised {d['n_stabilized']}/{d['n_points']}; limit cycle |p| median "
                         f"{d['lc_amplitude_median']:.4g} m, max {d['lc_amplitude_max']:.4g} m; "
                         f"∫p² dt median {d['ise_position_median']:.4g}")
    elif st.get("kind") == "doa":
        lines.append(f"domain of attraction over {st['theta']}" + (f" × {st['omega']}" if st.get("omega") else "") + ":")
        for g, d in st["groups"].items():
            lines.append(f"  [{g}] stabilised {d['n_stabilized']}/{d['n_points']} ({d['fraction']:.0%}); at ω0 = "
                         f"{d['omega0_line']:g}: largest stabilised |θ0| {d['max_stabilized_abs_theta0']:.4g} rad, "
                         f"all stabilised up to |θ0| = {d['contiguous_abs_theta0']:.4g} rad")
    return lines
