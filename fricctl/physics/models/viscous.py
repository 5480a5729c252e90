"""Viscous friction: F = F_v v."""

from __future__ import annotations

from fricctl.physics.models import params as P
from fricctl.physics.models.base import FrictionModel
from fricctl.physics.ops import NUMPY


class Viscous(FrictionModel):
    """F = F_v v. Linear, so an augmented design of it is the viscous design."""

    name = "viscous"
    label = "viscous"
    params = (P.F_v,)
    design_as = "viscous"
    batchable = True  # tests/test_batch.py

    def force(self, v, z, p, ops=NUMPY, smoothing=None):
        return p.F_v * v


MODEL = Viscous()
