"""``fricctl identify`` as a function: data files → fits of each candidate model → the chosen one.

Routes (docs/identify.md):

* a friction **map** (v, F): the static map fit of :mod:`fricctl.identify.static`;
* **time series** (t, u, p [, v, F]), GMS: the exponential map from the plateaus, then the element stiffnesses
  of a presliding record by non-negative least squares on play operators (:mod:`fricctl.identify.gms`);
* **time series** (t, u, p [, v, F]): sliding plateaus → map points (:mod:`fricctl.identify.dynamic`)
  → the static fit; for LuGre, then σ0, σ1 by output error on the records without sliding plateaus
  (pre-sliding, break-away), with the static parameters fixed (two-step route); for Dahl (LuGre with
  F_s = F_c, σ1 = 0: its declared ``lugre_fixed``) the coulomb map, then σ0 alone by the same output error.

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
from fricctl.identify.edges import METHODS as INTERVALS
from fricctl.identify.static import LOSSES, MAP_PARAMS, map_scale, state_params, steady_map

#: the models ``fricctl identify`` fits (their declaration's ``identifiable``)
MODELS = tuple(n for n, m in registry.MODELS.items() if m.identifiable)


def identify(paths, model: str = "auto", mass: float | None = None, n_boot: int = 0, seed: int = 0,
             intervals: str = "auto", loss: str = "linear", columns: str | None = None,
             elements: int | None = None) -> Identification:
    """Identify friction from the data files ``paths`` (see the module docstring).

    ``intervals`` (``auto`` | ``profile``), ``loss`` (``linear`` | ``soft_l1`` | ``huber``, maps only):
    :func:`fricctl.identify.static.fit_map`; ``columns``: the ``--columns`` mapping of CSV columns
    (:func:`fricctl.identify.columns.parse`); ``elements``: N of ``--model gms`` (default
    :data:`fricctl.identify.gms.DEFAULT_ELEMENTS`; refused with another model).
    """
    if intervals not in INTERVALS:
        raise UserError(f"--intervals {intervals}: expected one of {', '.join(INTERVALS)}")
    if loss not in LOSSES:
        raise UserError(f"--loss {loss}: expected one of {', '.join(LOSSES)}")
    if model not in MODELS + ("auto",):
        known = registry.MODELS.get(registry.canonical(model))
        if known is not None and known.identify_note:  # a model that says how it is (to be) fitted (GMS)
            raise UserError(f"--model {model}: {known.identify_note}")
        if known is not None and known.n_states and known.steady_model in MAP_PARAMS:  # a model with a state not fitted (yet)
            raise UserError(f"--model {model}: not identified by fricctl yet; its steady-state map is the "
                            f"{known.steady_model} model (--model {known.steady_model}), and its "
                            f"{', '.join(q.sym for q in state_params(model))} need an output-error fit of "
                            "pre-sliding records, which fricctl does for the models that are LuGre with some "
                            "parameters fixed (their declared lugre_fixed) only")
        raise UserError(f"--model {model}: expected one of {', '.join(MODELS)}, auto")
    by_elements = model != "auto" and registry.get(model).identify_route == "elements"
    if elements is not None and not by_elements:
        raise UserError(f"--elements {elements}: applies to --model gms only (the number of Maxwell-slip elements)")
    if by_elements:
        from fricctl.identify.gms import DEFAULT_ELEMENTS, check_elements

        elements = check_elements(DEFAULT_ELEMENTS if elements is None else elements)
    if mass is not None:
        check_mass(mass, paths[0])
    datas = [read_data(p, columns=columns) for p in paths]
    kinds = {d.kind for d in datas}
    if len(kinds) > 1:
        raise UserError(f"{datas[-1].path}: a friction map and time series cannot be fitted together; "
                        "give either map files or time-series files")
    if kinds == {"map"}:
        return _identify_maps(datas, model, n_boot, seed, intervals, loss)
    if loss != "linear":
        raise UserError(f"{datas[0].path}: --loss {loss}: a robust loss applies to friction-map files (v, F); "
                        "the plateau means of a time series are averages already")
    if by_elements:
        from fricctl.identify.gms import identify_gms

        return identify_gms(datas, model, mass, elements, n_boot, seed, intervals)
    return identify_series(datas, model, mass, n_boot, seed, intervals)


def _identify_maps(datas: list[Data], model: str, n_boot: int, seed: int, intervals: str = "auto",
                   loss: str = "linear") -> Identification:
    v = np.concatenate([d["v"] for d in datas])
    F = np.concatenate([d["F"] for d in datas])
    src = str(datas[0].path)
    names = [str(d.path) for d in datas]
    if model != "auto" and registry.get(model).identify_route == "elements":
        raise UserError(f"{src}: --model {model}: a friction map determines only the exponential part (F_c, F_s, v_s, "
                        "F_v), not the element stiffnesses k_i and shares α_i; give time series: the velocity "
                        "staircase and a presliding record (configs/identify/staircase.yaml, gms_presliding.yaml)")
    if model != "auto" and state_params(model):  # a model with a state: the map fixes its steady map only
        sm = steady_map(model)
        raise UserError(f"{src}: --model {model}: a steady-state map determines only the {sm} part "
                        f"({', '.join(MAP_PARAMS[sm])}), not {', '.join(q.sym for q in state_params(model))}; "
                        f"give time series with pre-sliding (configs/identify/) or use --model {sm}")
    cands = tuple(MAP_PARAMS) if model == "auto" else (model,)
    opts = {"intervals": intervals, "loss": loss}
    method = "nonlinear least squares on the map rows"
    if loss != "linear":  # one scale c for every candidate (their criteria compare Σ ℓ(r) at the same c)
        opts["f_scale"] = map_scale(v, F, cands, loss)
        method = f"robust nonlinear regression ({loss} loss) on the map rows"
    fits = {}
    for m in cands:
        st = map_step(v, F, m, n_boot, seed, src, method, names, **opts)
        fits[m] = ModelFit(m, st.fit.stats.as_dict(), [st], notes=list(st.fit.notes))
    return finish(datas, fits, model, None, notes=[n for d in datas for n in d.notes])


__all__ = ["identify", "INTERVALS", "LOSSES", "Identification", "ModelFit", "Step", "MODELS", "MAP_PARAMS"]
