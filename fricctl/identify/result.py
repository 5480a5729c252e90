"""What an identification returns: the steps of each model's fit, the fits, the model chosen."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fricctl.identify.lsq import LsqResult
from fricctl.identify.select import choose, criteria, robust_criteria
from fricctl.identify.static import fit_map


@dataclass
class Step:
    """One least-squares problem of a fit, with what a figure needs (``points``)."""

    name: str
    method: str
    data: list
    fit: LsqResult
    residual_unit: str
    fixed: dict = field(default_factory=dict)
    points: dict = field(default_factory=dict)
    blocks: list = field(default_factory=list)  # [(n_b, RSS_b)] for the information criteria
    uncertainty: dict = field(default_factory=dict)  # the shares of the covariance (output error: oecov)
    extra: dict = field(default_factory=dict)  # route-specific fields of the step in FIT.yaml (GMS: break points)


@dataclass
class ModelFit:
    model: str
    params: dict
    steps: list
    notes: list = field(default_factory=list)
    #: plant.friction of FIT.yaml when the route builds it (GMS: element lists); None: the model's fields of params
    friction: dict | None = None

    @property
    def k(self) -> int:
        return sum(len(s.fit.names) for s in self.steps)

    @property
    def blocks(self) -> list:
        return [b for s in self.steps for b in s.blocks]


@dataclass
class Identification:
    data: list
    fits: dict
    chosen: str
    mass: float | None = None
    selection: dict | None = None
    notes: list = field(default_factory=list)
    solver: dict = field(default_factory=dict)


def map_step(v, F, model, n_boot, seed, source, method, data_names, extra_points=None, sigma=None,
             **fit_options) -> Step:
    """The static-map step of ``model`` on (v, F); ``fit_options``: intervals, loss, f_scale of
    :func:`fricctl.identify.static.fit_map`."""
    r = fit_map(v, F, model, n_boot=n_boot, seed=seed, source=source, sigma=sigma, **fit_options)
    keep = np.asarray(v) != 0
    pts = {"v": np.asarray(v)[keep], "F": np.asarray(F)[keep], **(extra_points or {})}
    return Step("static map", method, data_names, r, "N", points=pts, blocks=[(r.stats.n, r.stats.rss)])


def finish(datas, fits: dict, model: str, mass, notes=(), solver=None) -> Identification:
    sel = None
    chosen = model
    if model == "auto":
        robust = {m: f.steps[0].fit.stats.loss for m, f in fits.items() if f.steps[0].fit.stats.loss}
        if robust and len(robust) == len(fits):  # a robust loss: L/σ̂² at the richest candidate's σ̂²
            ref = robust[max(fits, key=lambda m: fits[m].k)]["scale2"]
            table = {m: robust_criteria(robust[m]["objective"], ref, f.steps[0].fit.stats.n, f.k)
                     for m, f in fits.items()}
            crit = "robust bic (Machado 1993)"
        else:
            table = {m: criteria(f.blocks, f.k) for m, f in fits.items()}
            crit = "bic"
        chosen = choose(table)
        sel = {"criterion": crit, "chosen": chosen,
               "candidates": {m: {k: (round(v, 4) if isinstance(v, float) else v) for k, v in t.items()}
                              for m, t in table.items()}}
    return Identification(datas, fits, chosen, mass, sel, list(notes), solver or {})




__all__ = ["Step", "ModelFit", "Identification", "map_step", "finish"]
