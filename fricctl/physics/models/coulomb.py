"""Coulomb friction with viscous friction (the seed's "Da Vinci" model): F = F_c sign(v) + F_v v."""

from __future__ import annotations

from fricctl.physics.models import params as P
from fricctl.physics.models.base import FrictionModel
from fricctl.physics.ops import NUMPY, smooth_sign


class Coulomb(FrictionModel):
    r"""F = L(v) sign(v) + F_v v with L(v) = F_c; at v = 0 set-valued in [−F_c, F_c] (stick).

    With ``smoothing.sign`` the sign is sigmoid tanh(a v/2) or erf(v/a), and the force is smooth.
    """

    name = "coulomb"
    aliases = ("davinci",)
    label = "Coulomb"
    params = (P.F_c, P.F_v)
    smoothing_fields = frozenset({"sign", "a"})
    hard_sign = True
    batchable = True  # tests/test_batch.py
    identifiable = True
    seconds_per_second = 0.02

    def level(self, v, p, ops=NUMPY):
        return p.F_c + 0 * v  # the sliding level does not depend on v

    def force(self, v, z, p, ops=NUMPY, smoothing=None):
        s = p.smoothing if smoothing is None else smoothing
        return self.level(v, p, ops) * smooth_sign(v, s, ops) + p.F_v * v

    def breakaway(self, p) -> float:
        return p.F_c


MODEL = Coulomb()
