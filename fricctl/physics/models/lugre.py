r"""LuGre friction (Canudas de Wit et al. 1995): a bristle deflection z as the state.

.. math::

    F = σ_0 z + σ_1 \dot z + σ_2 v,\qquad \dot z = v - \frac{|v|}{g(v)} z,\qquad
    g(v) = \frac{F_c + (F_s - F_c) e^{-(v/v_s)^2}}{σ_0}

with σ2 = F_v. In steady sliding (ż = 0) z = g(v) sign(v) and F is the exponential model's force. |v| may be
smoothed as sqrt(v² + ε) (``smoothing.abs``).
"""

from __future__ import annotations

import numpy as np

from fricctl.physics.models import params as P
from fricctl.physics.models.base import FrictionModel
from fricctl.physics.models.stribeck import stribeck_curve
from fricctl.physics.ops import NUMPY, smooth_abs


def lugre_g(v, p, ops=NUMPY):
    """g(v) = (F_c + (F_s − F_c) e^{−(v/v_s)²}) / σ0 (m)."""
    return stribeck_curve(v, p, ops) / p.sigma0


def lugre_zdot(v, z, p, ops=NUMPY, smoothing=None):
    """Bristle dynamics ż = v − |v| z / g(v)."""
    s = p.smoothing if smoothing is None else smoothing
    return v - smooth_abs(v, s, ops) * z / lugre_g(v, p, ops)


def lugre_force(v, z, p, ops=NUMPY, smoothing=None):
    """F = σ0 z + σ1 ż + σ2 v."""
    zdot = lugre_zdot(v, z, p, ops, smoothing)
    return p.sigma0 * z + p.sigma1 * zdot + p.F_v * v


def lugre_steady_state_z(v, p):
    """Steady sliding (ż = 0): z_ss = g(v) sign(v), so F_ss = the exponential model's force."""
    return lugre_g(v, p) * np.sign(v)


class LuGre(FrictionModel):
    """The LuGre model: smooth (no stick event; the bristles carry the load at rest), stiff in z."""

    name = "lugre"
    label = "LuGre"
    params = (P.F_c.tightened(strict=True, why="g(v) = F_c/σ0 must stay positive"), P.F_s, P.v_s, P.F_v,
              P.sigma0, P.sigma1)
    states = ("z",)
    state_units = ("m",)
    smoothing_fields = frozenset({"abs", "eps"})
    stiff = True
    batchable = True  # tests/test_batch.py
    identifiable = True
    lugre_fixed = {}  # itself: the output-error step fits σ0 and σ1
    steady_map = "exponential"  # ż = 0: z = g(v) sign(v), F = the Stribeck force
    seconds_per_second = 0.05

    def level(self, v, p, ops=NUMPY):
        return stribeck_curve(v, p, ops)  # the steady-sliding level σ0 g(v)

    def force(self, v, z, p, ops=NUMPY, smoothing=None):
        return lugre_force(v, z, p, ops, smoothing)

    def rate(self, v, z, p, ops=NUMPY, smoothing=None):
        return lugre_zdot(v, z, p, ops, smoothing)


MODEL = LuGre()
