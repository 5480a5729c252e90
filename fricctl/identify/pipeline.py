"""``fricctl identify`` as a function: data files → fits of each candidate model → the chosen one.

Routes (docs/identify.md):

* a friction **map** (v, F): the static map fit of :mod:`fricctl.identify.static`;
* **time series** (t, u, p [, v, F]): sliding plateaus → map points (:mod:`fricctl.identify.dynamic`)
  → the static fit; for LuGre, then σ0, σ1 by output error on the records without sliding plateaus
  (pre-sliding, break-away), with the static parameters fixed (two-step route).

With ``model="auto"`` every candidate the data can tell apart is fitted and the smallest BIC wins
(:mod:`fricctl.identify.select`).
"""

from __future__ import annotations

import numpy as np

import fricctl.physics.models.registry as registry
from fricctl.errors import UserError
from fricctl.identify.data import Data, check_mass, read_data
from fricctl.identify.dynamic import identify_series
from fricctl.identify.result import Identification, ModelFit, Step, finish, map_step
from fricctl.identify.static import MAP_PARAMS, state_params, steady_map

#: the models ``fricctl identify`` fits (their declaration's ``identifiable``)
MODELS = tuple(n for n, m in registry.MODELS.items() if m.identifiable)


def identify(paths, model: str = "auto", mass: float | None = None, n_boot: int = 0, seed: int = 0) -> Identification:
    """Identify friction from the data files ``paths`` (see the module docstring)."""
    if model not in MODELS + ("auto",):
        raise UserError(f"--model {model}: expected one of {', '.join(MODELS)}, auto")
    if mass is not None:
        check_mass(mass, paths[0])
    datas = [read_data(p) for p in paths]
    kinds = {d.kind for d in datas}
    if len(kinds) > 1:
        raise UserError(f"{datas[-1].path}: a friction map and time series cannot be fitted together; "
                        "give either map files or time-series files")
    if kinds == {"map"}:
        return _identify_maps(datas, model, n_boot, seed)
    return identify_series(datas, model, mass, n_boot, seed)


def _identify_maps(datas: list[Data], model: str, n_boot: int, seed: int) -> Identification:
    v = np.concatenate([d["v"] for d in datas])
    F = np.concatenate([d["F"] for d in datas])
    src = str(datas[0].path)
    names = [str(d.path) for d in datas]
    if model != "auto" and state_params(model):  # a model with a state: the map fixes its steady map only
        sm = steady_map(model)
        raise UserError(f"{src}: --model {model}: a steady-state map determines only the {sm} part "
                        f"({', '.join(MAP_PARAMS[sm])}), not {', '.join(q.sym for q in state_params(model))}; "
                        f"give time series with pre-sliding (configs/identify/) or use --model {sm}")
    cands = tuple(MAP_PARAMS) if model == "auto" else (model,)
    fits = {}
    for m in cands:
        st = map_step(v, F, m, n_boot, seed, src, "nonlinear least squares on the map rows", names)
        fits[m] = ModelFit(m, st.fit.stats.as_dict(), [st], notes=list(st.fit.notes))
    return finish(datas, fits, model, None)


__all__ = ["identify", "Identification", "ModelFit", "Step", "MODELS", "MAP_PARAMS"]
