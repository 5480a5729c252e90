"""No friction: F = 0."""

from __future__ import annotations

from fricctl.physics.models.base import FrictionModel
from fricctl.physics.ops import NUMPY


class NoFriction(FrictionModel):
    """F = 0 (a frictionless track). An augmented design of it is the nominal design."""

    name = "none"
    label = "no"  # "no friction" in a legend
    design_as = "nominal"
    batchable = True  # tests/test_batch.py

    def force(self, v, z, p, ops=NUMPY, smoothing=None):
        return 0 * v


MODEL = NoFriction()
