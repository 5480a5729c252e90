"""Compensator configs → blocks: the one registry of kind → builder (docs/compensators.md).

``BUILDERS[kind](cfg, comp, ctrl, info)`` returns the block of one compensator config ``comp`` of
the run ``cfg`` (its controller block ``ctrl`` and design ``info``). The AAD is not built here: it
needs two runs (identification, then adaptation), :mod:`fricctl.experiment.aad`.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from fricctl.control.compensators import AdaptiveCoulomb, Dither, IntegralAction, LuGreObserver, ModelFeedforward
from fricctl.errors import DesignError
from fricctl.experiment.build import design_params
from fricctl.physics.plant import block_accel, cartpole_accel


def _vel_index(cfg) -> int:
    return 2 if cfg.plant.kind == "cartpole" else 1


def design_viscous(cfg, info) -> float:
    """F_v of the controller's design model (N·s/m): the plant's for a viscous design, else 0."""
    dm = getattr(info, "design_model", None)
    if dm is None or dm.kind == "nominal" or cfg.plant.friction.law.frictionless:
        return 0.0
    return float(_believed(cfg).F_v)


def _believed(cfg):
    """The friction the controller's design assumes (the plant's unless ``controller.design.friction``)."""
    from fricctl.experiment.controllers.design import design_friction

    return design_friction(cfg)


def _initial_velocity(cfg) -> float:
    return float(cfg.plant.initial.v)


def _feedforward(cfg, comp, ctrl, info):
    demand = None
    if comp.breakaway_assist and ctrl is not None:
        if ctrl.n_states:
            raise DesignError("compensator: model_feedforward.breakaway_assist needs a controller without internal "
                              "states; set breakaway_assist: false")
        empty = np.zeros(0)
        demand = lambda t, xp: float(ctrl.output(t, xp, empty))  # noqa: E731  (u_c of the controller)
    return ModelFeedforward(estimate=comp.estimate.to_params(_believed(cfg)), v_eps=comp.v_eps,
                            u_eps=comp.u_eps, assist=comp.breakaway_assist, demand=demand,
                            design_F_v=design_viscous(cfg, info), vel_index=_vel_index(cfg))


def _lugre_observer(cfg, comp, ctrl, info):
    est = comp.estimate.to_params(_believed(cfg), model="lugre")
    if est.F_c <= 0:
        raise DesignError("compensator: lugre_observer needs estimate.F_c > 0 (g(v) = F_c/σ0 must stay positive)")
    return LuGreObserver(estimate=est, gain=comp.gain, p_ref=cfg.metrics.p_ref, design_F_v=design_viscous(cfg, info),
                         vel_index=_vel_index(cfg), pos_index=0)


def plant_acceleration(cfg) -> Callable[[float, np.ndarray, float, float], float]:
    """v̇(t, x_p, u, F) of the plant's own equation (cart-pole: the design parameters)."""
    if cfg.plant.kind == "cartpole":
        P = design_params(cfg)
        return lambda t, xp, u, F: float(cartpole_accel(xp[1], xp[3], u, F, P)[0])
    bp = cfg.plant.to_params()
    return lambda t, xp, u, F: float(block_accel(t, xp[0], u, F, bp))


def _adaptive_coulomb(cfg, comp, ctrl, info):
    F_v = _believed(cfg).F_v if comp.F_v is None else comp.F_v
    if cfg.plant.friction.law.frictionless and comp.F_v is None:
        F_v = 0.0
    return AdaptiveCoulomb(gain=comp.gain, v_eps=comp.v_eps, F_v=float(F_v), accel=plant_acceleration(cfg),
                           Fc0=comp.Fc0, v0=_initial_velocity(cfg), vel_index=_vel_index(cfg),
                           params=design_params(cfg) if cfg.plant.kind == "cartpole" else None)


def _integral(cfg, comp, ctrl, info):
    K_i = info.arrays.get("K_i")
    if K_i is None:
        raise DesignError("compensator: integral needs the LQI design (an lqr controller)")
    return IntegralAction(K_i=float(np.asarray(K_i).reshape(-1)[0]), p_ref=cfg.metrics.p_ref,
                          u_max=getattr(cfg.controller, "u_max", None), anti_windup=comp.anti_windup)


def _dither(cfg, comp, ctrl, info):
    return Dither(amplitude=comp.amplitude, frequency_hz=comp.frequency_hz, phase=comp.phase)


#: compensator kind → builder(cfg, comp, ctrl, info) → block (the AAD: fricctl.experiment.aad)
BUILDERS = {
    "model_feedforward": _feedforward,
    "lugre_observer": _lugre_observer,
    "adaptive_coulomb": _adaptive_coulomb,
    "integral": _integral,
    "dither": _dither,
}


def build_blocks(cfg, ctrl, info) -> list:
    """The blocks of ``cfg.compensators`` in order; the AAD's place holds None (built by its protocol)."""
    return [None if c.kind == "aad" else BUILDERS[c.kind](cfg, c, ctrl, info) for c in cfg.compensators]


__all__ = ["BUILDERS", "build_blocks", "design_viscous", "plant_acceleration"]
