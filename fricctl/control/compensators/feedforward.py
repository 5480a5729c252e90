r"""Model-based friction feedforward (docs/compensators.md § model_feedforward).

The compensator adds the friction force its own model predicts, minus the part the controller's
design model already contains (its viscous term :math:`F_{v,d} v`):

.. math::

    \hat u = \hat L(v)\, s(v, u_c) + (\hat F_v - F_{v,d})\, v, \qquad
    s = \tanh(v/v_\varepsilon) + \big(1 - |\tanh(v/v_\varepsilon)|\big)\tanh(u_c/u_\varepsilon)

with :math:`\hat L(v)` the estimate's sliding level (:math:`\hat F_c` for Coulomb, the Stribeck curve
:math:`\hat F_c + (\hat F_s - \hat F_c)e^{-(v/\hat v_s)^2}` for the exponential and LuGre models: LuGre's
steady-sliding force) and :math:`u_c` the controller's demand. Away from v = 0, s = sign(v); near
v = 0 the sign is smoothed over :math:`v_\varepsilon`, and a stuck contact (v = 0) gets
:math:`\hat L(0)\tanh(u_c/u_\varepsilon)`: the break-away force in the direction the controller
pushes (break-away assist). Without the assist (or a demand) the second term of s is left out.
Source: the model-based compensation of Armstrong-Hélouvry, Dupont and Canudas de Wit (1994), § 5.1.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

import fricctl.physics.friction as fr
from fricctl.control.compensators.base import Stateless
from fricctl.control.declared import Declared, Number


def estimate_level(v, est: fr.FrictionParams, ops=fr.NUMPY):
    """Sliding level L̂(v) of the estimate: F̂_c (Coulomb), the Stribeck curve (exponential, LuGre), 0 else
    (the model's :meth:`~fricctl.physics.models.base.FrictionModel.level`)."""
    return est.law.level(v, est, ops)


def blended_sign(v, u_c, v_eps, u_eps, assist: bool, ops=fr.NUMPY):
    r"""s = tanh(v/v_ε) (+ (1 − |tanh(v/v_ε)|) tanh(u_c/u_ε) with the break-away assist)."""
    s = ops.tanh(v / v_eps)
    if assist:
        s = s + (1 - ops.abs(s)) * ops.tanh(u_c / u_eps)
    return s


def feedforward_force(v, u_c, est: fr.FrictionParams, v_eps, u_eps, assist: bool, design_F_v, ops=fr.NUMPY):
    r"""û = L̂(v) s(v, u_c) + (F̂_v − F_v,design) v (module docstring)."""
    viscous = 0.0 if est.law.frictionless else est.F_v
    return (estimate_level(v, est, ops) * blended_sign(v, u_c, v_eps, u_eps, assist, ops)
            + (viscous - design_F_v) * v)


@dataclass
class ModelFeedforward(Stateless, Declared):
    """Model-feedforward block (no states).

    Parameters
    ----------
    estimate : FrictionParams
        The compensator's own friction model and levels (may differ from the plant's: mismatch).
    v_eps : float
        Smoothing velocity of the sign (m/s).
    u_eps : float
        Smoothing force of the demand's sign in the break-away assist (N).
    assist : bool
        Break-away assist on (needs ``demand``).
    demand : callable, optional
        u_c(t, x_p), the controller's force (None: no assist).
    design_F_v : float
        Viscous coefficient the controller's design model contains (N·s/m), not compensated again.
    vel_index : int
        Index of the sliding velocity in x_p.
    """

    estimate: fr.FrictionParams
    v_eps: float = 0.01
    u_eps: float = 0.05
    assist: bool = True
    demand: Callable[[float, np.ndarray], float] | None = None
    design_F_v: float = 0.0
    vel_index: int = 2
    name = "model_feedforward"

    @property
    def assisted(self) -> bool:
        """The break-away assist is on (it needs the controller's demand)."""
        return bool(self.assist and self.demand is not None)

    @property
    def stacks(self) -> bool:
        """Rows stack unless the assist reads the controller's demand (a callable of the row)."""
        return not self.assisted

    def numbers(self):
        return Number("estimate", kind="levels"), Number("v_eps"), Number("u_eps"), Number("design_F_v")

    def structure(self):
        return self.estimate.model, self.estimate.smoothing, self.assisted, self.vel_index

    def force(self, t, xp, xs, u_c, ops=fr.NUMPY):
        return feedforward_force(xp[self.vel_index], u_c, self.estimate, self.v_eps, self.u_eps, self.assisted,
                                 self.design_F_v, ops)

    def rates(self, t, xp, xs, u, F, ops=fr.NUMPY):
        return []

    def output(self, t, xp, xs) -> float:
        return float(self.force(t, xp, xs, self.demand(t, xp) if self.assisted else 0.0))


__all__ = ["ModelFeedforward", "feedforward_force", "blended_sign", "estimate_level"]
