r"""Observer-based LuGre compensation (docs/compensators.md § lugre_observer).

Canudas de Wit, Olsson, Åström and Lischinsky (1995), "A new model for control of systems with
friction", IEEE TAC 40(3), § V: the bristle state is estimated by a copy of the LuGre dynamics with
an error injection, and the friction it predicts is added to the control:

.. math::

    \dot{\hat z} = v - \frac{|v|}{g(v)}\,\hat z - k\,e, \qquad
    \hat u = \sigma_0 \hat z + \sigma_1 \dot{\hat z} + (\sigma_2 - F_{v,d})\, v

with g(v) = (F_c + (F_s − F_c) e^{−(v/v_s)²})/σ0 (fricctl's g includes 1/σ0, so σ0|v|ẑ/g of the
paper is |v|ẑ/g here), e = p − p_ref the position error and :math:`F_{v,d}` the viscous term the
controller's design model already contains. ż and g are :func:`fricctl.physics.friction.lugre_zdot`
and :func:`~fricctl.physics.friction.lugre_g`: one definition for plant and observer. With k = 0 and
exact parameters the estimation error z̃ = z − ẑ obeys :math:`\dot{\tilde z} = -|v|\tilde z/g(v)`:
it decays whenever the contact moves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import fricctl.physics.friction as fr
from fricctl.control.declared import Declared, Number
from fricctl.control.observer import observer_rate  # ẑ̇ = ż(v, ẑ) − k e (LuGre: v − |v| ẑ / g(v) − k e)




def observer_force(v, e, zh, est: fr.FrictionParams, k, design_F_v, ops=fr.NUMPY):
    r"""û = σ0 ẑ + σ1 ẑ̇ + (σ2 − F_v,design) v."""
    return est.sigma0 * zh + est.sigma1 * observer_rate(v, e, zh, est, k, ops) + (est.F_v - design_F_v) * v


@dataclass
class LuGreObserver(Declared):
    """LuGre observer-compensator block, state ``[lugre_zhat]``.

    Parameters
    ----------
    estimate : FrictionParams
        The observer's LuGre parameters (model ``lugre``; may differ from the plant's).
    gain : float
        k (1/s).
    p_ref : float
        Position reference of e = p − p_ref (m).
    design_F_v : float
        Viscous coefficient the controller's design contains (N·s/m).
    vel_index, pos_index : int
        Indices of v and p in x_p.
    z0 : float
        ẑ(0) (m).
    """

    estimate: fr.FrictionParams
    gain: float = 0.0
    p_ref: float = 0.0
    design_F_v: float = 0.0
    vel_index: int = 2
    pos_index: int = 0
    z0: float = 0.0
    name = "lugre_observer"
    n_states = 1
    state_names: tuple = ("lugre_zhat",)

    def numbers(self):
        return Number("estimate", kind="levels"), Number("gain"), Number("p_ref"), Number("design_F_v")

    def structure(self):
        return self.estimate.model, self.estimate.smoothing, self.vel_index, self.pos_index

    def initial_state(self) -> np.ndarray:
        return np.array([self.z0])

    def _ve(self, xp):
        return xp[self.vel_index], xp[self.pos_index] - self.p_ref

    def force(self, t, xp, xs, u_c, ops=fr.NUMPY):
        v, e = self._ve(xp)
        return observer_force(v, e, xs[0], self.estimate, self.gain, self.design_F_v, ops)

    def rates(self, t, xp, xs, u, F, ops=fr.NUMPY):
        v, e = self._ve(xp)
        return [observer_rate(v, e, xs[0], self.estimate, self.gain, ops)]

    def output(self, t, xp, xs) -> float:
        return float(self.force(t, xp, xs, 0.0))

    def derivative(self, t, xp, xs, u, F) -> np.ndarray:
        return np.array(self.rates(t, xp, xs, u, F))


__all__ = ["LuGreObserver", "observer_force", "observer_rate"]
