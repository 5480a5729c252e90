"""Config sections of the plant: friction (with its smoothing) and the two plants, with their initial states.

The physical defaults are not written here: they are read from the physics dataclasses
(:class:`~fricctl.physics.friction.Smoothing`, :class:`~fricctl.physics.friction.FrictionParams`,
:class:`~fricctl.physics.plant.CartPoleParams`, :class:`~fricctl.physics.plant.BlockParams`), so a
config left empty builds exactly the dataclass defaults (tests/test_config_defaults.py).
"""

from __future__ import annotations

import dataclasses
from typing import Annotated, Literal, Union

from pydantic import Field, field_validator, model_validator

import fricctl.physics.friction as fr
from fricctl.experiment.config.base import FiniteFloat, NonNegFloat, PositiveFloat, _Model
from fricctl.physics.plant import QUANSER_ROD_LENGTH, BlockParams, CartPoleParams, rod_inertia

_SM, _FR, _CP, _BL = fr.Smoothing, fr.FrictionParams, CartPoleParams, BlockParams  # where the defaults live


def _build(dc, section, **given):
    """The physics dataclass ``dc`` with each field from the same-named field of ``section`` (``given`` wins)."""
    return dc(**{f.name: given[f.name] if f.name in given else getattr(section, f.name)
                 for f in dataclasses.fields(dc)})


class SmoothingConfig(_Model):
    """Smooth approximations of sign and |·| (docs/physics.md § Smooth approximations)."""

    sign: Literal["exact", "sigmoid", "dirac"] = _SM.sign
    a: PositiveFloat = Field(_SM.a, description="sigmoid: tanh(a v/2), sharper as a→∞; dirac: erf(v/a), sharper as a→0")
    abs: Literal["exact", "sqrt"] = _SM.abs
    eps: PositiveFloat = Field(_SM.eps, description="|v| ≈ sqrt(v² + eps) (m²/s²)")

    def to_smoothing(self) -> fr.Smoothing:
        return _build(fr.Smoothing, self)


class FrictionConfig(_Model):
    """Friction of the track on the cart (Table 1 defaults)."""

    model: Literal["none", "viscous", "coulomb", "davinci", "exponential", "stribeck", "lugre"] = _FR.model
    F_c: NonNegFloat = _FR.F_c
    F_s: NonNegFloat = _FR.F_s
    v_s: PositiveFloat = _FR.v_s
    F_v: NonNegFloat = Field(_FR.F_v, description="viscous coefficient, = sigma2 of LuGre (N s/m)")
    sigma0: PositiveFloat = _FR.sigma0
    sigma1: NonNegFloat = _FR.sigma1
    smooth_plant: SmoothingConfig | None = Field(
        None,
        description="smooth the TRUTH model too (normally the plant keeps the hard nonlinearity)",
    )

    @field_validator("model")
    @classmethod
    def _alias(cls, v: str) -> str:
        return {"davinci": "coulomb", "stribeck": "exponential"}.get(v, v)

    @model_validator(mode="after")
    def _levels(self):
        if self.model in ("exponential", "lugre") and self.F_s < self.F_c:
            raise ValueError(f"F_s ({self.F_s:g}) must be ≥ F_c ({self.F_c:g})")
        if self.model == "lugre" and self.F_c <= 0:
            raise ValueError("LuGre needs F_c > 0 (g(v) = F_c/σ0 must stay positive)")
        return self

    def to_params(self) -> fr.FrictionParams:
        sm = self.smooth_plant.to_smoothing() if self.smooth_plant else fr.Smoothing()
        return _build(fr.FrictionParams, self, smoothing=sm)


# --------------------------------------------------------------------------- plants


class CartPoleInitial(_Model):
    p: FiniteFloat = 0.0
    theta: FiniteFloat = 0.2325
    v: FiniteFloat = 0.0
    omega: FiniteFloat = 0.0
    z: FiniteFloat = 0.0


class CartPolePlant(_Model):
    """Cart with inverted pendulum (docs/physics.md § Plant); defaults: Quanser IP02 + long pendulum."""

    kind: Literal["cartpole"] = "cartpole"
    M: PositiveFloat = _CP.M
    m: PositiveFloat = _CP.m
    l: PositiveFloat = _CP.l
    J: NonNegFloat | None = Field(None, description=f"pole inertia about its CoM; default m·{QUANSER_ROD_LENGTH:g}²/12")
    g: PositiveFloat = _CP.g
    b_p: NonNegFloat = _CP.b_p
    friction: FrictionConfig = FrictionConfig()
    initial: CartPoleInitial = CartPoleInitial()

    def to_params(self) -> CartPoleParams:
        J = rod_inertia(self.m) if self.J is None else self.J
        return _build(CartPoleParams, self, J=J)


class BlockInitial(_Model):
    x: FiniteFloat = 0.0
    v: FiniteFloat = 0.0
    z: FiniteFloat = 0.0


class BlockPlant(_Model):
    """1-DOF mass on a track, optional spring whose far end moves at ``spring_velocity``."""

    kind: Literal["block"] = "block"
    mass: PositiveFloat = _BL.mass
    spring_k: NonNegFloat = _BL.spring_k
    spring_velocity: FiniteFloat = _BL.spring_velocity
    spring_x0: FiniteFloat = _BL.spring_x0
    friction: FrictionConfig = FrictionConfig()
    initial: BlockInitial = BlockInitial()

    def to_params(self) -> BlockParams:
        return _build(BlockParams, self)


PlantConfig = Annotated[Union[CartPolePlant, BlockPlant], Field(discriminator="kind")]
