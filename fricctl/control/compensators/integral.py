r"""Integral action on the position error (LQI) with anti-windup (docs/compensators.md § integral).

The integral :math:`\xi = \int (p - p_{ref})\,dt` is an extra design state of the LQR (LQI, e.g.
Franklin, Powell and Emami-Naeini, *Feedback Control of Dynamic Systems*, § 7.10):

.. math::

    \dot{\begin{bmatrix} x \\ \xi \end{bmatrix}} =
    \begin{bmatrix} A & 0 \\ C & 0 \end{bmatrix}\begin{bmatrix} x \\ \xi \end{bmatrix}
    + \begin{bmatrix} B \\ 0 \end{bmatrix} u, \qquad
    u = K_x x + K_i \xi,

with C = e_p and the cost ∫ xᵀQx + q_i ξ² + R u² (:func:`fricctl.design.lqr.lqi`). The state
feedback's gain becomes K_x; this block integrates ξ and outputs K_i ξ. Anti-windup by conditional
integration: while the actuator is saturated (|u| = u_max) and integrating would push u further
into the limit (K_i e has the sign of u), ξ̇ = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import fricctl.physics.friction as fr
from fricctl.control.compensators.ops import where
from fricctl.control.declared import Declared, Number


def integral_force(xi, K_i):
    """u_i = K_i ξ (N), the block's output."""
    return K_i * xi


def integral_rate(e, u, u_max, K_i, anti_windup: bool, ops=fr.NUMPY):
    """ξ̇ = e, or 0 while saturated and K_i e · u > 0 (conditional integration; u_max None or ∞: never)."""
    if not anti_windup or u_max is None:
        return e
    return where((abs(u) >= u_max * (1 - 1e-12)) & (K_i * e * u > 0), 0.0, e, ops)


@dataclass
class IntegralAction(Declared):
    """LQI integral block, state ``[int_e]`` (ξ = ∫ (p − p_ref) dt, m·s).

    Parameters
    ----------
    K_i : float
        Integral gain of the augmented design (N/(m·s)).
    p_ref : float
        Position reference (m).
    u_max : float or None
        Actuator limit (N) for the anti-windup.
    anti_windup : bool
    pos_index : int
    """

    K_i: float
    p_ref: float = 0.0
    u_max: float | None = None
    anti_windup: bool = True
    pos_index: int = 0
    name = "integral"
    n_states = 1
    state_names: tuple = ("int_e",)

    def initial_state(self) -> np.ndarray:
        return np.zeros(1)

    @property
    def windup_guard(self) -> bool:
        """Conditional integration is on (it needs the actuator limit)."""
        return bool(self.anti_windup and self.u_max is not None)

    def numbers(self):
        return (Number("K_i"), Number("p_ref")) + ((Number("u_max"),) if self.windup_guard else ())

    def structure(self):
        return self.windup_guard, self.pos_index

    def force(self, t, xp, xs, u_c, ops=fr.NUMPY):
        return integral_force(xs[0], self.K_i)

    def rates(self, t, xp, xs, u, F, ops=fr.NUMPY):
        e = xp[self.pos_index] - self.p_ref
        return [integral_rate(e, u, self.u_max if self.windup_guard else None, self.K_i, self.windup_guard, ops)]

    def output(self, t, xp, xs) -> float:
        return float(self.force(t, xp, xs, 0.0))

    def derivative(self, t, xp, xs, u, F) -> np.ndarray:
        return np.array(self.rates(t, xp, xs, u, F))


__all__ = ["IntegralAction", "integral_rate", "integral_force"]
