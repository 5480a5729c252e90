r"""Stribeck ("exponential") friction: F = (F_c + (F_s − F_c) e^{−(v/v_s)²}) sign(v) + F_v v."""

from __future__ import annotations

from fricctl.physics.models import params as P
from fricctl.physics.models.base import FrictionModel
from fricctl.physics.ops import NUMPY, smooth_sign


def stribeck_curve(v, p, ops=NUMPY):
    r"""L(v) = F_c + (F_s − F_c) e^{−(v/v_s)²}: from F_s at rest down to F_c in sliding (N)."""
    return p.F_c + (p.F_s - p.F_c) * ops.exp(-((v / p.v_s) ** 2))


class Stribeck(FrictionModel):
    r"""F = L(v) sign(v) + F_v v, L the Stribeck curve; at v = 0 set-valued in [−F_s, F_s] (stick)."""

    name = "exponential"
    aliases = ("stribeck",)
    label = "exponential"
    params = (P.F_c, P.F_s, P.v_s, P.F_v)
    smoothing_fields = frozenset({"sign", "a"})
    hard_sign = True
    batchable = True  # tests/test_batch.py
    identifiable = True
    seconds_per_second = 0.02

    def level(self, v, p, ops=NUMPY):
        return stribeck_curve(v, p, ops)

    def force(self, v, z, p, ops=NUMPY, smoothing=None):
        s = p.smoothing if smoothing is None else smoothing
        return self.level(v, p, ops) * smooth_sign(v, s, ops) + p.F_v * v

    def breakaway(self, p) -> float:
        return p.F_s


MODEL = Stribeck()
