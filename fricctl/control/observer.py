r"""The friction-state observer law, one definition for the controller's ẑ and the observer compensator.

.. math:: \dot{\hat z} = \dot z(v, \hat z) - k\,e, \qquad e = p - p_{ref}

with :math:`\dot z` the friction model's own state rate (:meth:`fricctl.physics.models.base.FrictionModel.rate`;
LuGre: :math:`v - |v|\hat z/g(v)`, Canudas de Wit et al. 1995 § V). Used by the augmented design's state
feedback (:class:`fricctl.control.feedback.StateFeedback`, ``z_source: observer``), its sampled form
(:class:`fricctl.sim.sampled.controller.DiscreteController`, forward Euler over a sample) and the
``lugre_observer`` compensator (:mod:`fricctl.control.compensators.lugre_observer`); the batched engine's
generated field writes the same expression from the same model object.
"""

from __future__ import annotations

from fricctl.physics.ops import NUMPY


def observer_rate(v, e, zh, fp, k, ops=NUMPY):
    r"""ẑ̇ = ż(v, ẑ) − k e (m/s): ``fp`` the observer's friction parameters (its model's rate), k (1/s)."""
    return fp.law.rate(v, zh, fp, ops) - k * e


__all__ = ["observer_rate"]
