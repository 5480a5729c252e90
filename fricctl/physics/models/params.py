"""The friction parameters every model draws from, declared once (docs/physics.md § Friction, Table 1).

A model lists the ones it reads in its ``params`` (tightening a bound where its law needs it, as LuGre's
F_c > 0); :class:`fricctl.physics.friction.FrictionParams` takes its defaults from here and the config
model ``plant.friction`` its fields, units, bounds and descriptions.
"""

from __future__ import annotations

from fricctl.physics.models.base import SHARED_NAMES, Param

F_c = Param("F_c", "N", 0.431, "Coulomb (sliding) friction level")
F_s = Param("F_s", "N", 0.844, "static (break-away) friction level, ≥ F_c (exponential, LuGre)", at_least="F_c",
            at_least_note="no Stribeck drop in these data (v_s is then undetermined); the coulomb model may fit "
                          "as well (try --model auto)")
v_s = Param("v_s", "m/s", 0.105, "Stribeck velocity: L(v) = F_c + (F_s − F_c) exp(−(v/v_s)²)", strict=True)
F_v = Param("F_v", "N s/m", 3.0, "viscous coefficient (σ2 of LuGre)")
sigma0 = Param("sigma0", "N/m", 121.0, "bristle (presliding) stiffness σ0 of LuGre and Dahl (GMS: Σk_i when k is not given)", strict=True,
               symbol="σ0")
sigma1 = Param("sigma1", "N s/m", 70.0, "LuGre bristle damping σ1", symbol="σ1")
# the generalized Maxwell-slip model's own (fricctl/physics/models/gms.py): N elements, per-element lists
elements = Param("elements", "", 4, "number N of GMS elements (with k and alpha not given: equal k_i = σ0/N, "
                 "α_i ∝ i)", lower=1, upper=20, shape="count",
                 why="the GMS model declares 1 to 20 elements, one state z_i each")
k = Param("k", "N/m", (), "GMS element stiffnesses k_1..k_N (a list; default N equal k_i = σ0/N)", strict=True,
          shape="per_element", count="elements")
alpha = Param("alpha", "", (), "GMS element shares α_1..α_N of the Stribeck curve, summing to 1 (a list; "
              "default α_i = 2i/(N(N+1)))", strict=True, upper=1, shape="per_element", count="elements", symbol="α")
C = Param("C", "N/s", 100.0, "GMS attraction rate: a slipping element's force tends to α_i s(v) sign(v) at "
          "dF_i/dt = C (α_i sign(v) − F_i/s(v)), time constant s(v)/C", strict=True)

#: the parameters every model draws from, carried by the compiled engine's fixed columns of P
#: (fricctl/sim/batch/compiled/record.py); any other scalar a model declares is one of its own per-row numbers
#: (:meth:`fricctl.physics.models.base.FrictionModel.row_param_names`)
#: every declared parameter by name, in the order of the parameter record
PARAMS = {q.name: q for q in (F_c, F_s, v_s, F_v, sigma0, sigma1, elements, k, alpha, C)}

SHARED = tuple(PARAMS[n] for n in SHARED_NAMES)

__all__ = ["PARAMS", "SHARED", "F_c", "F_s", "v_s", "F_v", "sigma0", "sigma1", "elements", "k", "alpha", "C"]
