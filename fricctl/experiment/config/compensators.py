"""Config sections of the friction compensators beside the AAD (docs/compensators.md).

Each is a ``kind:``-tagged model of the ``compensator`` union (:mod:`fricctl.experiment.config.control`);
``compensator:`` takes one of them or a list (a stack). The model-based ones carry the friction
estimate they believe in (:class:`FrictionEstimate`): by default the plant's own model and levels;
``model`` and any level may be given, and ``scale`` multiplies F_c, F_s, σ0 and σ1 (mismatch studies).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Literal

from pydantic import model_validator

import fricctl.physics.friction as fr
import fricctl.physics.models.registry as models
from fricctl.experiment.config.base import FiniteFloat, NonNegFloat, PositiveFloat, _Model, described


class FrictionEstimate(_Model):
    """The friction model a compensator assumes (defaults: the plant's)."""

    model: Literal[models.names()] | None = described(
        None, "friction model of the estimate (default: the plant's)")
    F_c: NonNegFloat | None = described(None, "Coulomb level of the estimate (default: the plant's)", "N")
    F_s: NonNegFloat | None = described(None, "break-away level of the estimate (default: the plant's)", "N")
    v_s: PositiveFloat | None = described(None, "Stribeck velocity of the estimate (default: the plant's)", "m/s")
    F_v: NonNegFloat | None = described(None, "viscous coefficient of the estimate (default: the plant's)", "N s/m")
    sigma0: PositiveFloat | None = described(None, "LuGre σ0 of the estimate (default: the plant's)", "N/m")
    sigma1: NonNegFloat | None = described(None, "LuGre σ1 of the estimate (default: the plant's)", "N s/m")
    scale: PositiveFloat = described(
        1.0, "mismatch: multiplies the estimate's F_c, F_s, σ0 and σ1 (1 = exact when nothing else is given)")

    def to_params(self, plant: fr.FrictionParams, model: str | None = None) -> fr.FrictionParams:
        """The estimate's FrictionParams: the plant's, overridden by the given fields, levels scaled."""
        over = {k: getattr(self, k) for k in ("F_c", "F_s", "v_s", "F_v", "sigma0", "sigma1")
                if getattr(self, k) is not None}
        p = replace(plant, model=model or self.model or plant.model, smoothing=fr.Smoothing(), **over)
        k = self.scale
        if k != 1.0:
            p = replace(p, F_c=p.F_c * k, F_s=p.F_s * k, sigma0=p.sigma0 * k, sigma1=p.sigma1 * k)
        return p


class ModelFeedforwardCompensator(_Model):
    """Fixed model-based friction feedforward û = F̂(v) with break-away assist (docs/compensators.md)."""

    kind: Literal["model_feedforward"] = described("model_feedforward", "compensator type")
    estimate: FrictionEstimate = described(FrictionEstimate(), "the friction model the feedforward assumes")
    v_eps: PositiveFloat = described(0.01, "sign(v) smoothed as tanh(v/v_eps)", "m/s")
    breakaway_assist: bool = described(True, "at rest, push with the break-away level in the direction of the "
                                       "controller's demand")
    u_eps: PositiveFloat = described(0.05, "the demand's sign smoothed as tanh(u_c/u_eps)", "N")


class LuGreObserverCompensator(_Model):
    """Observer-based LuGre compensation, Canudas de Wit et al. 1995 (docs/compensators.md)."""

    kind: Literal["lugre_observer"] = described("lugre_observer", "compensator type")
    estimate: FrictionEstimate = described(FrictionEstimate(), "the LuGre parameters of the observer (its model "
                                           "is always lugre; levels default to the plant's)")
    gain: NonNegFloat = described(0.0, "k of ẑ' = v − |v|ẑ/g(v) − k (p − p_ref)", "1/s")

    @model_validator(mode="after")
    def _lugre_only(self):
        if self.estimate.model not in (None, "lugre"):
            raise ValueError(f"estimate.model: the LuGre observer's model is lugre (got {self.estimate.model})")
        return self


class AdaptiveCoulombCompensator(_Model):
    """Adaptive Coulomb level, Friedland & Park 1992 (docs/compensators.md)."""

    kind: Literal["adaptive_coulomb"] = described("adaptive_coulomb", "compensator type")
    gain: NonNegFloat = described(5.0, "k of F̂_c = z − k a(v); adaptation rate k/mass", "kg/s")
    v_eps: PositiveFloat = described(0.01, "smoothing velocity of |v| and sign(v)", "m/s")
    Fc0: NonNegFloat = described(0.0, "initial estimate F̂_c(0)", "N")
    F_v: NonNegFloat | None = described(None, "viscous coefficient of the estimator's acceleration model "
                                        "(default: the plant's)", "N s/m")


class IntegralCompensator(_Model):
    """Integral action on the position error (LQI design, anti-windup) (docs/compensators.md)."""

    kind: Literal["integral"] = described("integral", "compensator type")
    q_i: PositiveFloat = described(10.0, "weight of ξ = ∫(p − p_ref) dt in the LQI cost", "1/(m² s²)")
    anti_windup: bool = described(True, "stop integrating while the actuator is saturated (conditional "
                                  "integration at controller.u_max; without u_max it changes nothing, and "
                                  "giving it then warns)")


class DitherCompensator(_Model):
    """A sinusoid added to the command (docs/compensators.md)."""

    kind: Literal["dither"] = described("dither", "compensator type")
    amplitude: NonNegFloat = described(0.0, "amplitude A of A sin(2π f t + φ)", "N")
    frequency_hz: PositiveFloat = described(10.0, "frequency f", "Hz")
    phase: FiniteFloat = described(0.0, "phase φ", "rad")


#: kinds whose force cancels the whole friction force: at most one of them in a stack
CANCELLING = ("model_feedforward", "lugre_observer", "adaptive_coulomb")
#: kinds that need a designed state feedback (lqr or noc) on the cart-pole
NEEDS_DESIGN = ("aad", "integral")

__all__ = ["FrictionEstimate", "ModelFeedforwardCompensator", "LuGreObserverCompensator",
           "AdaptiveCoulombCompensator", "IntegralCompensator", "DitherCompensator", "CANCELLING", "NEEDS_DESIGN"]
