r"""Adaptive Coulomb compensation, Friedland & Park (1992) (docs/compensators.md § adaptive_coulomb).

B. Friedland and Y.-J. Park, "On adaptive friction compensation", IEEE TAC 37(10), 1992: the
Coulomb level is estimated by a reduced-order observer that needs no acceleration measurement,

.. math::

    \hat F_c = z - k\,a(v), \qquad \dot z = k\, a'(v)\, \dot v_{model}(x, u, \hat F), \qquad
    \hat u = \hat F_c\, s(v),

with μ = 1 of their law (a(v) = |v|), here smoothed consistently: a(v) = √(v² + v_ε²) − v_ε and
s(v) = a'(v) = v/√(v² + v_ε²). :math:`\dot v_{model}` is the plant's own acceleration equation
(:mod:`fricctl.physics.plant`, with the design parameters) at the model friction
:math:`\hat F = \hat F_c s(v) + F_v v`. Since :math:`\dot v` is affine in the friction force with slope
−c < 0 (c = 1/mass for the block, (J + ml²)/D for the cart), the estimation error obeys

.. math:: \dot{\hat F}_c = k\,a'(v)(\dot v_{model} - \dot v) = k\,c\,s(v)\,(F - F_v v - \hat F_c s(v)),

so :math:`\hat F_c \to F_c` at the rate k c while the contact slides (|v| ≫ v_ε), and it is frozen at
rest (s(0) = 0).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

import fricctl.physics.friction as fr
from fricctl.control.declared import Declared, Number


def smooth_abs_shifted(v, v_eps, ops=fr.NUMPY):
    """a(v) = √(v² + v_ε²) − v_ε (≈ |v|, a(0) = 0)."""
    return ops.sqrt(v**2 + v_eps**2) - v_eps


def smooth_sign_sqrt(v, v_eps, ops=fr.NUMPY):
    """s(v) = a'(v) = v / √(v² + v_ε²) (≈ sign v)."""
    return v / ops.sqrt(v**2 + v_eps**2)


def coulomb_estimate(v, z, k, v_eps, ops=fr.NUMPY):
    """F̂_c = z − k a(v) (N)."""
    return z - k * smooth_abs_shifted(v, v_eps, ops)


def coulomb_force(v, z, k, v_eps, ops=fr.NUMPY):
    """û = F̂_c s(v), the block's output (N)."""
    return coulomb_estimate(v, z, k, v_eps, ops) * smooth_sign_sqrt(v, v_eps, ops)


def model_friction(v, z, k, v_eps, F_v, ops=fr.NUMPY):
    """F̂ = F̂_c s(v) + F_v v: the friction the estimator's acceleration model assumes (N)."""
    return coulomb_force(v, z, k, v_eps, ops) + F_v * v


def adaptive_rate(v, a_model, k, v_eps, ops=fr.NUMPY):
    """ż = k a'(v) v̇_model."""
    return k * smooth_sign_sqrt(v, v_eps, ops) * a_model


@dataclass
class AdaptiveCoulomb(Declared):
    """Friedland–Park adaptive Coulomb block, state ``[fp_z]`` (F̂_c = z − k a(v)).

    Parameters
    ----------
    gain : float
        k (kg/s; the adaptation rate is k c, c = ∂(−v̇)/∂F).
    v_eps : float
        Smoothing velocity of |v| and sign(v) (m/s).
    F_v : float
        Viscous coefficient of the acceleration model (N·s/m).
    accel : callable
        v̇_model(t, x_p, u, F): the plant's acceleration at friction F (design parameters).
    Fc0 : float
        F̂_c(0) (N).
    v0 : float
        Sliding velocity at t = 0 (z(0) = F̂_c(0) + k a(v0)).
    vel_index : int
    """

    gain: float
    v_eps: float
    F_v: float
    accel: Callable[[float, np.ndarray, float, float], float]
    Fc0: float = 0.0
    v0: float = 0.0
    vel_index: int = 2
    #: the design parameters ``accel`` uses (cart-pole: CartPoleParams; the compiled engine evaluates
    #: fricctl.physics.plant.cartpole_accel with them), None if not known
    params: object | None = None
    name = "adaptive_coulomb"
    n_states = 1
    state_names: tuple = ("fp_z",)

    def initial_state(self) -> np.ndarray:
        return np.array([self.Fc0 + self.gain * smooth_abs_shifted(self.v0, self.v_eps)])

    def estimate(self, xp, xs) -> float:
        """F̂_c (N)."""
        return float(coulomb_estimate(xp[self.vel_index], xs[0], self.gain, self.v_eps))

    stacks = False  # its numeric rates call the experiment's acceleration model, a callable of the row

    def numbers(self):
        return Number("gain"), Number("v_eps"), Number("F_v"), Number("params", kind="design")

    def structure(self):
        return (self.vel_index,)

    def force(self, t, xp, xs, u_c, ops=fr.NUMPY):
        return coulomb_force(xp[self.vel_index], xs[0], self.gain, self.v_eps, ops)

    def rates(self, t, xp, xs, u, F, ops=fr.NUMPY):
        v = xp[self.vel_index]
        F_model = model_friction(v, xs[0], self.gain, self.v_eps, self.F_v, ops)
        if ops is fr.NUMPY:  # the acceleration the experiment built (block or cart-pole, design parameters)
            a = self.accel(t, xp, u, float(F_model))
        else:  # generated code: the cart-pole's acceleration equation itself, over the declared design numbers
            from fricctl.physics.plant import cartpole_accel

            a = cartpole_accel(xp[1], xp[3], u, F_model, self.params, ops)[0]
        return [adaptive_rate(v, a, self.gain, self.v_eps, ops)]

    def output(self, t, xp, xs) -> float:
        return float(self.force(t, xp, xs, 0.0))

    def derivative(self, t, xp, xs, u, F) -> np.ndarray:
        return np.array(self.rates(t, xp, xs, u, F))


__all__ = ["AdaptiveCoulomb", "coulomb_estimate", "coulomb_force", "model_friction", "adaptive_rate", "smooth_abs_shifted",
           "smooth_sign_sqrt"]
