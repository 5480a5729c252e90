"""The design model of a feedback controller and its linear design: nominal parameters, the motor, ZOH.

Moved from ``fricctl/experiment/build.py`` (which re-exports them) so that the controller declarations
(:mod:`fricctl.experiment.controllers.feedback`) and the loop assembly share them without an import cycle.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from fricctl.design.lqr import dlqr, zoh
from fricctl.design.models import DesignModel, cartpole_design_model


def design_params(cfg):
    """Plant parameters the controller is designed on (nominal overrides for robustness)."""
    P = cfg.plant.to_params()
    ov = cfg.controller.design.nominal if hasattr(cfg.controller, "design") else None
    return replace(P, **ov) if ov else P


def design_friction(cfg):
    """Friction parameters the controller (and the compensators' default estimates) assume: the plant's,
    with ``controller.design.friction`` over them (``fricctl tune``: the nominal identified friction while
    the plant's is a draw from the fit's distribution)."""
    fp = cfg.plant.friction.to_params()
    d = getattr(cfg.controller, "design", None)
    ov = getattr(d, "friction", None) if d is not None else None
    return replace(fp, **ov) if ov else fp


def make_design_model(cfg) -> DesignModel:
    """The design model of ``controller.design`` (model, smoothing) on the design parameters."""
    c = cfg.controller
    fp = design_friction(cfg)
    return cartpole_design_model(design_params(cfg), fp, c.design.model, c.design.smoothing.to_smoothing())


def motor_design_model(cfg, A, B):
    r"""(A, B) of the design, with the motor when the controller commands a voltage (docs/rig.md § Motor):
    u = a V − b v gives :math:`A_m = A - b\,B e_v^T`, :math:`B_m = a B` (e_v picks v)."""
    mo = cfg.rig.motor
    if not (cfg.rig.sampled and mo.enabled and mo.command == "voltage"):
        return A, B
    mp = mo.to_params()
    A = np.array(A, float)
    A[:, 2] -= mp.back_emf_damping * np.asarray(B, float)[:, 0]
    return A, mp.force_gain * np.asarray(B, float)


def discretized_lqr(cfg, A, B, Q, R, continuous):
    r"""``rig.sampling.discretize: zoh``: the LQR of the ZOH model at T = 1/rate_hz (:func:`fricctl.design.lqr.dlqr`)
    with the weights Q T, R T (so S approximates the continuous P and x0ᵀSx0 the cost); else the continuous
    design. Returns (K, P, E, attrs)."""
    s = cfg.rig.sampling
    if not cfg.rig.sampled or s.discretize != "zoh":
        return (*continuous, {})
    T = 1.0 / s.rate_hz
    Phi, Gam = zoh(A, B, T)
    K, S, E = dlqr(Phi, Gam, Q * T, R * T)
    return K, S, E, {"discretize": "zoh", "sample_period": T, "continuous_K": np.asarray(continuous[0])[0].tolist()}


__all__ = ["design_params", "design_friction", "make_design_model", "motor_design_model", "discretized_lqr"]
