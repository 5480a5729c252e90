"""Config sections of the plant: friction (with its smoothing) and the two plants, with their initial states.

The physical defaults are not written here: they are read from the physics dataclasses
(:class:`~fricctl.physics.friction.Smoothing`, :class:`~fricctl.physics.friction.FrictionParams`,
:class:`~fricctl.physics.plant.CartPoleParams`, :class:`~fricctl.physics.plant.BlockParams`), so a
config left empty builds exactly the dataclass defaults (tests/test_config_defaults.py).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Annotated, Literal, Union

from pydantic import Field, create_model, field_validator, model_validator

import fricctl.physics.friction as fr
import fricctl.physics.models.registry as models
from fricctl.physics.models import params as _PR
from fricctl.experiment.config.base import FiniteFloat, NonNegFloat, PositiveFloat, _Model, described
from fricctl.physics.plant import QUANSER_ROD_COM, QUANSER_ROD_LENGTH, BlockParams, CartPoleParams, rod_inertia

_SM, _FR, _CP, _BL = fr.Smoothing, fr.FrictionParams, CartPoleParams, BlockParams  # where the defaults live


@functools.cache
def _field_names(dc) -> tuple[str, ...]:
    """The field names of dataclass ``dc`` (``dataclasses.fields`` costs 40 µs a call; a sweep builds
    three dataclasses per point)."""
    return tuple(f.name for f in dataclasses.fields(dc))


def _build(dc, section, **given):
    """The physics dataclass ``dc`` with each field from the same-named field of ``section`` (``given`` wins)."""
    return dc(**{n: given[n] if n in given else getattr(section, n) for n in _field_names(dc)})


class SmoothingConfig(_Model):
    """Smooth approximations of sign and |·| (docs/physics.md § Smooth approximations)."""

    sign: Literal["exact", "sigmoid", "dirac"] = described(
        _SM.sign, "approximation of sign(v): exact, sigmoid tanh(a v/2) or dirac erf(v/a)")
    a: PositiveFloat = described(_SM.a, "sharpness of the sign approximation: sigmoid tanh(a v/2), exact as a → ∞; "
                                 "dirac erf(v/a), exact as a → 0", "s/m (sigmoid), m/s (dirac)")
    abs: Literal["exact", "sqrt"] = described(_SM.abs, "approximation of |v|: exact or sqrt(v² + eps)")
    eps: PositiveFloat = described(_SM.eps, "|v| ≈ sqrt(v² + eps), exact as eps → 0", "m²/s²")

    def to_smoothing(self) -> fr.Smoothing:
        return _build(fr.Smoothing, self)


def _bounded(q):
    """The number type of a declared friction parameter: finite, within its declared bounds (JSON Schema); an
    integer for a count (GMS's ``elements``), a list of such numbers for a per-element parameter (GMS's k_i)."""
    kw = {"gt" if q.strict else "ge": q.lower}
    if math.isfinite(q.upper):
        kw["le"] = q.upper
    if q.shape == "count":
        return Annotated[int, Field(**kw)]
    num = Annotated[float, Field(allow_inf_nan=False, **kw)]
    if q.shape == "per_element":
        n = _PR.PARAMS[q.count]
        return Annotated[tuple[num, ...], Field(max_length=int(n.upper))]
    return num


def _check_list(q, v, law) -> str | None:
    """The one-line reason a per-element list breaks its length (the count's bound) or an entry's bound."""
    n = _PR.PARAMS[q.count]
    if not n.lower <= len(v) <= n.upper and len(v):
        return (f"{len(v)} entries: one per element, {n.bound.replace(n.name, q.count)} "
                f"({n.why or n.description})")
    for x in v:
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            return None  # not a number: pydantic's own message
        if not math.isfinite(float(x)):
            return None
    own = law.param(q.name) if law is not None else None
    return (own or q).violation(tuple(float(x) for x in v), law.name if own is not None else None)


class _FrictionBase(_Model):
    """Validators and methods of :class:`FrictionConfig`, whose fields are the models' declarations."""

    @field_validator("model", check_fields=False)
    @classmethod
    def _alias(cls, v: str) -> str:
        return models.canonical(v)

    @model_validator(mode="before")
    @classmethod
    def _counts(cls, data):
        """A per-element list (GMS's k, alpha) given without its count (``elements``): the count is its length."""
        if isinstance(data, dict):
            for q in _PR.PARAMS.values():
                v = data.get(q.name)
                if q.shape == "per_element" and isinstance(v, (list, tuple)) and q.count not in data \
                        and 1 <= len(v) <= _PR.PARAMS[q.count].upper:
                    data = {**data, q.count: len(v)}
        return data

    @field_validator(*_PR.PARAMS, mode="before", check_fields=False)
    @classmethod
    def _bound(cls, v, info):
        """A number outside its declared bound (the chosen model's own, as LuGre's F_c > 0): field, unit, bound."""
        if isinstance(v, (list, tuple)) and _PR.PARAMS[info.field_name].shape == "per_element":
            why = _check_list(_PR.PARAMS[info.field_name], v, models.MODELS.get(models.canonical(str(info.data.get("model")))))
            if why:
                raise ValueError(why)
            return v
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            return v  # not a number: pydantic's own message
        q = _PR.PARAMS[info.field_name]
        if q.shape == "count" and isinstance(v, float) and math.isfinite(v) and not v.is_integer():
            raise ValueError(f"{v:g} is not a whole number: {q.bound} ({q.why or q.description})")
        try:
            x = float(v)
        except OverflowError:  # an int beyond a float: pydantic's own message
            return v
        if not math.isfinite(x):
            return v
        law = models.MODELS.get(info.data.get("model"))
        own = law.param(info.field_name) if law is not None else None
        why = (own or _PR.PARAMS[info.field_name]).violation(x, law.name if own is not None else None)
        if why:
            raise ValueError(why)
        return v

    @model_validator(mode="after")
    def _levels(self):
        why = self.law.check(self)  # the model's cross-field conditions (F_s ≥ F_c)
        if why:
            raise ValueError(why)
        return self

    @property
    def law(self):
        """The friction model object (:mod:`fricctl.physics.models`) of ``model`` (specialised: GMS's N)."""
        return models.model_of(self)

    def to_params(self) -> fr.FrictionParams:
        sm = self.smooth_plant.to_smoothing() if self.smooth_plant else fr.Smoothing()
        return _build(fr.FrictionParams, self, smoothing=sm)


def _model_field():
    names = models.names(aliases=True)
    aliases = ", ".join(f"{a} = {m}" for a, m in models.ALIASES.items())
    return (Literal[names], described(
        _FR.model, f"friction model of the plant (docs/physics.md § Friction); {aliases}"))


#: Friction of the track on the cart: ``model`` and every declared parameter of the models
#: (:data:`fricctl.physics.models.params.PARAMS`: unit, bound, default and description from the declaration).
FrictionConfig = create_model(
    "FrictionConfig", __base__=_FrictionBase, __module__=__name__,
    __doc__="Friction of the track on the cart (Table 1 defaults).",
    model=_model_field(),
    **{q.name: (_bounded(q), described(getattr(_FR, q.name), q.description, q.unit)) for q in _PR.PARAMS.values()},
    smooth_plant=(SmoothingConfig | None, described(
        None, "smooth the plant's (truth) friction too; by default the plant keeps the hard nonlinearity")),
)


# --------------------------------------------------------------------------- plants


class CartPoleInitial(_Model):
    """Initial state of the cart-pole."""

    p: FiniteFloat = described(0.0, "cart position", "m")
    theta: FiniteFloat = described(0.2325, "pole angle from upright, below simulation.theta_bound", "rad")
    v: FiniteFloat = described(0.0, "cart velocity", "m/s")
    omega: FiniteFloat = described(0.0, "pole angular velocity", "rad/s")
    z: FiniteFloat = described(0.0, "LuGre bristle deflection", "m")


class CartPolePlant(_Model):
    """Cart with inverted pendulum (docs/physics.md § Plant); defaults: Quanser IP02 + long pendulum."""

    kind: Literal["cartpole"] = described("cartpole", "plant type: cartpole (cart with inverted pendulum)")
    M: PositiveFloat = described(_CP.M, "cart mass", "kg")
    m: PositiveFloat = described(_CP.m, "pole mass", "kg")
    l: PositiveFloat = described(_CP.l, "distance from the pivot to the pole's centre of mass", "m")
    J: NonNegFloat | None = described(
        None, f"pole inertia about its centre of mass; default a uniform rod m·L²/12 with L = {QUANSER_ROD_LENGTH:g}·l/"
        f"{QUANSER_ROD_COM:g} (the Quanser long rod, scaled with l); the stored config holds the value used", "kg m²")
    g: PositiveFloat = described(_CP.g, "gravitational acceleration", "m/s²")
    b_p: NonNegFloat = described(_CP.b_p, "viscous damping at the pivot", "N m s/rad")
    friction: FrictionConfig = described(FrictionConfig(), "friction of the track on the cart")
    initial: CartPoleInitial = described(CartPoleInitial(), "initial state")

    @model_validator(mode="after")
    def _finite_inertia(self):
        if not math.isfinite(self.J_used):
            raise ValueError(f"the default pole inertia m·L²/12 of l = {self.l:g} m is not finite; give J or a smaller l")
        return self

    @property
    def J_used(self) -> float:
        """The pole inertia the simulation uses: J, or the default rod's :func:`rod_inertia` (m, l)."""
        return rod_inertia(self.m, self.l) if self.J is None else self.J

    def to_params(self) -> CartPoleParams:
        return _build(CartPoleParams, self, J=self.J_used)


class BlockInitial(_Model):
    """Initial state of the block."""

    x: FiniteFloat = described(0.0, "block position", "m")
    v: FiniteFloat = described(0.0, "block velocity", "m/s")
    z: FiniteFloat = described(0.0, "LuGre bristle deflection", "m")


class BlockPlant(_Model):
    """1-DOF mass on a track, optional spring whose far end moves at ``spring_velocity``."""

    kind: Literal["block"] = described("block", "plant type: block (1-DOF mass on a track)")
    mass: PositiveFloat = described(_BL.mass, "block mass", "kg")
    spring_k: NonNegFloat = described(_BL.spring_k, "spring stiffness (0: no spring)", "N/m")
    spring_velocity: FiniteFloat = described(_BL.spring_velocity, "velocity of the spring's far end", "m/s")
    spring_x0: FiniteFloat = described(_BL.spring_x0, "position of the spring's far end at t = 0", "m")
    friction: FrictionConfig = described(FrictionConfig(), "friction of the track on the block")
    initial: BlockInitial = described(BlockInitial(), "initial state")

    def to_params(self) -> BlockParams:
        return _build(BlockParams, self)


class LockedCartPlant(_Model):
    """The cart-pole's cart with the pendulum locked to it (identification experiments, docs/identify.md).

    Clamped, the pendulum translates with the cart and cannot rotate: the plant is one body of mass
    M + m on the track, (M + m) p̈ = u − F (the pendulum's length and inertia play no part). It runs as
    the block plant of that mass (the same equations, state [x, v] (+ z)).
    """

    kind: Literal["cartpole_locked"] = described(
        "cartpole_locked", "plant type: cartpole_locked (the cart with its pendulum locked: one mass M + m)")
    M: PositiveFloat = described(_CP.M, "cart mass", "kg")
    m: PositiveFloat = described(_CP.m, "pole mass, locked to the cart (it translates with it)", "kg")
    friction: FrictionConfig = described(FrictionConfig(), "friction of the track on the cart")
    initial: BlockInitial = described(BlockInitial(), "initial state (x: the cart position)")

    @property
    def mass(self) -> float:
        """The moving mass M + m."""
        return self.M + self.m

    def to_params(self) -> BlockParams:
        return BlockParams(mass=self.mass)


PlantConfig = Annotated[Union[CartPolePlant, BlockPlant, LockedCartPlant], Field(discriminator="kind")]
