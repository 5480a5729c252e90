"""FIT.yaml: the fitted friction as a config fragment, plus the statistics of the fit.

Layout::

    plant:
      friction: {model: exponential, F_c: …, F_s: …, v_s: …, F_v: …}   # usable as is: --set-file FIT.yaml
    fit:
      fricctl_version, created, data: [{file, sha256, kind, samples}], model, selection (--model auto),
      steps: [{name, method, parameters: {name: {value, unit, stderr, ci95, bootstrap95, at_bound,
               interval_method, physical_range}}, correlation, residual_rms, n, dof, warnings, nfev, wall_time,
               profile, loss}], solver

``fricctl run CFG --set-file FIT.yaml`` merges every section but ``fit`` into the config
(:func:`fragment_overrides`).
"""

from __future__ import annotations

import datetime as _dt
import math
from pathlib import Path

import numpy as np
import yaml

import fricctl.physics.models.registry as models
from fricctl.errors import ConfigError
from fricctl.identify.lsq import LSQ_OPTIONS
from fricctl.identify.static import unit
from fricctl.version import __version__

#: Friction fields each identifiable model reads: its declared parameters (the others would warn "has no
#: effect" in a config).
MODEL_FIELDS = {n: m.field_names for n, m in models.MODELS.items() if m.identifiable}


def _f(x):
    x = float(x)
    return x if math.isfinite(x) else None


def step_dict(step) -> dict:
    st = step.fit.stats
    pars = {}
    for i, n in enumerate(st.names):
        d = {"value": float(st.values[i]), "unit": unit(n), "stderr": _f(st.stderr[i]),
             "ci95": [_f(st.ci_low[i]), _f(st.ci_high[i])]}
        if st.bootstrap and n in st.bootstrap:
            d["bootstrap95"] = [float(v) for v in st.bootstrap[n]]
        # added fields (older readers ignore them): the estimate at a bound of its physical range, and
        # how ci95 was made (a profile interval at a bound is one-sided: its end there is the bound)
        d["at_bound"] = st.at_bound[i] if st.at_bound else None
        d["interval_method"] = st.interval_method[i] if st.interval_method else "linearised"
        if st.ranges:
            d["physical_range"] = [_f(x) for x in st.ranges[i]]
        pars[n] = d
    out = {"name": step.name, "method": step.method, "data": step.data, "parameters": pars,
           "fixed": {k: float(v) for k, v in step.fixed.items()},
           "correlation": {"names": list(st.names), "matrix": [[_f(c) for c in row] for row in st.corr]},
           "residual_rms": float(st.rms), "residual_unit": step.residual_unit, "n": int(st.n), "dof": int(st.dof),
           "warnings": list(st.warnings), "nfev": int(step.fit.nfev), "wall_time_s": round(step.fit.wall_time, 4)}
    out.update({k: v for k, v in step.extra.items() if k not in out})
    pts = _points(step.points)
    if pts:
        out["points"] = pts
    if step.uncertainty:
        out["uncertainty"] = {k: v for k, v in step.uncertainty.items()}
    if st.profile:
        out["profile"] = dict(st.profile)
    if st.loss:
        out["loss"] = {k: (float(v) if not isinstance(v, str) else v) for k, v in st.loss.items()}
    if st.bootstrap:
        out["bootstrap"] = {"n": st.bootstrap["n"], "seed": st.bootstrap["seed"],
                            "method": st.bootstrap.get("kind", "residual bootstrap, percentile interval")}
        draws = st.bootstrap.get("draws")
        if draws is not None and np.size(draws):  # the replicates themselves: fricctl tune samples them
            out["bootstrap"]["draws"] = {"names": list(st.names),
                                         "values": [[float(f"{x:.10g}") for x in row] for row in np.asarray(draws)]}
    return out


#: Samples of a step's data and model kept in FIT.yaml for the report's figure (every k-th beyond this).
MAX_POINTS = 1500


def _points(points: dict) -> dict:
    """The step's data for a figure as short lists (map points whole, time series thinned)."""
    if not points:
        return {}
    n = len(next(iter(points.values())))
    k = max(1, -(-n // MAX_POINTS))
    return {key: [float(f"{x:.8g}") for x in np.asarray(v)[::k]] for key, v in points.items()}


def fit_document(ident) -> dict:
    """The FIT.yaml mapping of an :class:`fricctl.identify.pipeline.Identification`."""
    mf = ident.fits[ident.chosen]
    friction = (dict(mf.friction) if mf.friction is not None
                else {"model": mf.model, **{k: float(mf.params[k]) for k in MODEL_FIELDS[mf.model]}})
    fit = {
        "fricctl_version": __version__,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "data": [{"file": str(d.path), "sha256": d.sha256, "kind": d.kind, "samples": int(d.n),
                  **({"mass_kg": float(ident.mass)} if d.kind == "series" else {})} for d in ident.data],
        "model": mf.model,
        "steps": [step_dict(s) for s in mf.steps],
        "notes": list(ident.notes) + list(mf.notes),
        "solver": {"scipy.optimize.least_squares": dict(LSQ_OPTIONS), **ident.solver},
    }
    if ident.selection:
        fit["selection"] = ident.selection
    return {"plant": {"friction": friction}, "fit": fit}


def dump(doc: dict) -> str:
    head = "# fricctl identify: fitted friction. Use with: fricctl run CONFIG --set-file THIS.yaml\n"
    return head + yaml.safe_dump(doc, sort_keys=False, allow_unicode=True, width=110)


def write_fit(path: Path, ident) -> Path:
    from fricctl.io.atomic import atomic_write_bytes

    return atomic_write_bytes(path, dump(fit_document(ident)).encode())


def fragment_overrides(path: str | Path) -> list[str]:
    """``--set`` expressions (dotted.key=value) of a YAML fragment's leaves, every section but ``fit``."""
    from fricctl.experiment.config.loading import read_yaml

    data, _ = read_yaml(path)
    out: list[str] = []

    def walk(prefix, node):
        if isinstance(node, dict) and node:
            for k, v in node.items():
                if not isinstance(k, str) or not k or "." in k or "=" in k:
                    raise ConfigError(f"{path}: key {k!r} under {prefix or '(top level)'} cannot be merged")
                walk(f"{prefix}.{k}" if prefix else k, v)
        else:
            out.append(f"{prefix}={yaml.safe_dump(node, default_flow_style=True).strip().removesuffix('...').strip()}")

    walk("", {k: v for k, v in data.items() if k != "fit"})
    return out


__all__ = ["fit_document", "write_fit", "fragment_overrides", "dump", "MODEL_FIELDS"]
