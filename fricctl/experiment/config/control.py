"""Config sections of the control side: controllers (and their design model) and compensators."""

from __future__ import annotations

import dataclasses
import functools
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import Discriminator, Field, Tag, field_validator, model_serializer, model_validator

from fricctl.experiment.config.compensators import (AdaptiveCoulombCompensator, DitherCompensator,
                                                   IntegralCompensator, LuGreObserverCompensator,
                                                   ModelFeedforwardCompensator)
from fricctl.experiment.config.base import FiniteFloat, NonNegFloat, PositiveFloat, _Model, _check_small, described
from fricctl.experiment.config.plant import SmoothingConfig
from fricctl.physics.plant import CartPoleParams


def _matrix(value, n: int | None, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = arr.reshape(1, 1)
    elif arr.ndim == 1:
        arr = np.diag(arr)
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1]:
        raise ValueError(f"{name} must be a scalar, a diagonal list or a square matrix")
    return arr


def _hashable(v):
    """A (nested) list as nested tuples."""
    return tuple(_hashable(x) for x in v) if isinstance(v, (list, tuple)) else v


@functools.lru_cache(maxsize=256)
def _check_weights(Q, R) -> None:
    """ValueError unless Q is 4×4 symmetric positive semidefinite and R a positive scalar (memoised on the
    values: a sweep validates the same weights at every point)."""
    Q = _matrix(Q, None, "Q")
    if Q.shape != (4, 4):
        raise ValueError(f"Q must be 4×4 over [p, θ, v, ω] (got {Q.shape[0]}×{Q.shape[1]}); weight z with q_z")
    if not np.allclose(Q, Q.T) or np.linalg.eigvalsh(Q).min() < -1e-12:
        raise ValueError("Q must be symmetric positive semidefinite")
    R = _matrix(R, None, "R")
    if R.shape != (1, 1) or not np.allclose(R, R.T) or np.linalg.eigvalsh(R).min() <= 0:
        raise ValueError("R must be a positive scalar (one input)")


class DesignConfig(_Model):
    """Which model the controller is designed on."""

    model: Literal["nominal", "viscous", "augmented"] = described(
        "viscous", "friction in the design model: nominal (none), viscous (F_v v) or augmented (the plant's own "
        "model, smoothed)")
    smoothing: SmoothingConfig = described(SmoothingConfig(), "smoothing of the augmented design model's sign and |v|")
    z_source: Literal["oracle", "observer"] = described(
        "observer", "augmented LuGre: where the fed-back z comes from; 'oracle' reads the simulator")
    observer_gain: NonNegFloat = described(
        0.0, "gain k of the LuGre observer ẑ' = v − |v|ẑ/g(v) − k (p − p_ref)", "1/s")
    nominal: dict[str, PositiveFloat] | None = described(
        None, "plant parameters the design assumes instead of the plant's (robustness studies): M, m, l, J, g, b_p",
        shape="mapping: parameter → value > 0 (SI units of the plant's fields)")

    friction: dict[str, NonNegFloat] | None = described(
        None, "friction parameters the design assumes instead of the plant's (robust tuning, `fricctl tune`: the "
        "design on the nominal identified friction, the plant drawn from the fit's distribution): F_c, F_s, v_s, "
        "F_v, sigma0, sigma1; they reach the design model, the z observer, the compensators' default estimates and "
        "the AAD's design friction", shape="mapping: friction parameter → value ≥ 0 (SI units of plant.friction)")

    @field_validator("nominal")
    @classmethod
    def _nominal_keys(cls, v):
        allowed = tuple(f.name for f in dataclasses.fields(CartPoleParams))  # M, m, l, J, g, b_p
        bad = sorted(set(v or {}) - set(allowed))
        if bad:
            raise ValueError(f"unknown plant parameter(s) {', '.join(bad)}; allowed: {', '.join(allowed)}")
        return v

    @field_validator("friction")
    @classmethod
    def _friction_keys(cls, v):
        allowed = DESIGN_FRICTION_KEYS
        bad = sorted(set(v or {}) - set(allowed))
        if bad:
            raise ValueError(f"unknown friction parameter(s) {', '.join(bad)}; allowed: {', '.join(allowed)}")
        return v

    @model_serializer(mode="wrap")
    def _drop_default_friction(self, handler):
        # left out of the dump while unset, so that every config serialises (and hashes: sweep point keys)
        # as before the field existed
        out = handler(self)
        if isinstance(out, dict) and self.friction is None:
            out.pop("friction", None)
        return out


#: Friction parameters ``controller.design.friction`` may set (those of :class:`fricctl.physics.friction.FrictionParams`).
DESIGN_FRICTION_KEYS = ("F_c", "F_s", "v_s", "F_v", "sigma0", "sigma1")


class _FeedbackController(_Model):
    design: DesignConfig = described(DesignConfig(), "the model the controller is designed on")
    Q: Any = described([10.0, 100.0, 1.0, 1.0], "state weight of the cost ∫ xᵀQx + uᵀRu dt over [p, θ, v, ω]; "
                       "symmetric positive semidefinite", shape="4×4 matrix, or its diagonal as a list of 4")
    q_z: NonNegFloat = described(0.0, "weight of z in Q when the design model has it (augmented LuGre)")
    R: Any = described(1.0, "input weight of the cost, > 0", shape="positive number (or 1×1 matrix)")
    u_max: PositiveFloat | None = described(None, "actuator saturation |u| ≤ u_max (none: unbounded)", "N")

    @field_validator("Q", "R")
    @classmethod
    def _finite(cls, v, info):
        _check_small(v, info.field_name, max_len=16, max_depth=2)
        try:
            arr = np.asarray(v, dtype=float)
        except (TypeError, ValueError, OverflowError):
            raise ValueError(f"{info.field_name} must be numbers (scalar, list or matrix)") from None
        if arr.size == 0 or not np.all(np.isfinite(arr)):
            raise ValueError(f"{info.field_name} must be finite numbers")
        if arr.ndim > 2:
            raise ValueError(f"{info.field_name} must be a scalar, a diagonal list or a square matrix")
        return arr.tolist()

    @model_validator(mode="after")
    def _weights(self):
        _check_weights(_hashable(self.Q), _hashable(self.R))
        return self

    def Q_matrix(self, n: int) -> np.ndarray:
        Q = _matrix(self.Q, None, "Q")
        if n > 4:
            Q = np.pad(Q, ((0, n - 4), (0, n - 4)))
            Q[4:, 4:] = np.eye(n - 4) * self.q_z
        return Q

    def R_matrix(self) -> np.ndarray:
        return _matrix(self.R, None, "R")


class LQRController(_FeedbackController):
    """LQR by Riccati on the design model's linearisation, u = K x."""

    kind: Literal["lqr"] = described("lqr", "controller type")


class NOCController(_FeedbackController):
    """Nonlinear optimal controller: power-series HJB solution of the given order."""

    kind: Literal["noc"] = described("noc", "controller type")
    order: Annotated[int, Field(ge=1, le=15)] = described(3, "order of the power-series solution (1 = LQR)")


class OpenLoopController(_Model):
    """Open-loop force u(t) for friction identification experiments."""

    kind: Literal["open_loop"] = described("open_loop", "controller type")
    signal: Literal["constant", "step", "ramp", "sine"] = described(
        "constant", "u(t): constant (amplitude), step (amplitude from t_start), ramp (rate·(t − t_start)), "
        "sine (amplitude·sin(2π f t))")
    amplitude: FiniteFloat = described(0.0, "force of constant and step; amplitude of the sine", "N")
    t_start: NonNegFloat = described(0.0, "start of the step or ramp", "s")
    rate: FiniteFloat = described(0.0, "slope of the ramp", "N/s")
    frequency_hz: NonNegFloat = described(0.0, "frequency of the sine", "Hz")
    offset: FiniteFloat = described(0.0, "constant force added to every signal", "N")


class VelocityPIController(_Model):
    """Velocity PI tracking a logarithmic staircase of set-points: the friction-map experiment (docs/identify.md)."""

    kind: Literal["velocity_pi"] = described("velocity_pi", "controller type")
    kp: PositiveFloat = described(50.0, "proportional gain of u = kp (v_ref − v) + ki ∫(v_ref − v) dt", "N s/m")
    ki: NonNegFloat = described(500.0, "integral gain", "N/m")
    v_min: PositiveFloat = described(0.005, "slowest set-point of the staircase", "m/s")
    v_max: PositiveFloat = described(0.5, "fastest set-point (log spacing from v_min)", "m/s")
    steps: Annotated[int, Field(ge=1, le=200)] = described(12, "number of set-point speeds")
    dwell: PositiveFloat = described(2.0, "shortest time a set-point is held", "s")
    travel: NonNegFloat = described(
        0.0, "distance each set-point covers at least: step length max(dwell, travel/|v_k|) (lets a contact with "
        "memory, as LuGre's bristles, settle at slow speeds)", "m")
    alternate: bool = described(True, "run each speed forward then backward (+v, −v), so the body stays near its start")

    @model_validator(mode="after")
    def _range(self):
        if self.v_max < self.v_min:
            raise ValueError(f"v_max ({self.v_max:g}) must be ≥ v_min ({self.v_min:g})")
        return self


class NoController(_Model):
    """No controller: u = 0."""

    kind: Literal["none"] = described("none", "controller type")


ControllerConfig = Annotated[
    Union[LQRController, NOCController, OpenLoopController, VelocityPIController, NoController],
    Field(discriminator="kind")
]


# --------------------------------------------------------------------------- compensators


class NoCompensator(_Model):
    """No compensator."""

    kind: Literal["none"] = described("none", "compensator type")


class AADCompensator(_Model):
    """Adaptive anti-disturbance compensator (docs/physics.md § AAD compensator)."""

    kind: Literal["aad"] = described("aad", "compensator type")
    source: Literal["observer", "oracle"] = described(
        "observer", "where the disturbance d comes from: the disturbance observer, or the simulator (oracle)")
    observer_bandwidth: PositiveFloat = described(50.0, "low-pass cutoff of the disturbance observer", "rad/s")
    harmonics: Annotated[int, Field(ge=0, le=50)] = described(
        3, "number of frequencies to identify; 0 = all peaks above power_threshold")
    power_threshold: Annotated[float, Field(gt=0, lt=1)] = described(
        0.05, "harmonics = 0: keep spectral peaks above this fraction of the largest peak's power")
    gamma: Any = described(50.0, "adaptation gain Γ", shape="number ≥ 0, or a list ≥ 0 (the diagonal, 2 per "
                           "frequency, +1 for the bias)")
    id_t_final: PositiveFloat | None = described(
        None, "length of the identification run (default: simulation.t_final)", "s")
    id_window: Annotated[list[NonNegFloat], Field(min_length=2, max_length=2)] | None = described(
        None, "part of the identification run whose spectrum is used (default: its last half)", "s",
        shape="[t0, t1] window, 0 ≤ t0 < t1 ≤ id_t_final")
    frequencies_hz: list[PositiveFloat] | None = described(
        None, "skip the identification and use these frequencies", "Hz", shape="list of numbers > 0")
    bias: Literal["none", "estimate", "cancel"] = Field(
        "none",
        description="constant term in the regressor: none (sinusoids only, seed law); estimate (absorbs the DC "
        "part of d so it does not wind up θ, not fed to u); cancel (also added to u: adaptive integral action)",
    )

    sigma: NonNegFloat = described(
        0.0, "σ-modification θ' = Γ(εφ − σθ) (Ioannou & Sun): keeps θ bounded under a disturbance the "
        "regressor cannot represent; 0 = off (seed law)", "1/s")
    dead_zone: NonNegFloat = described(
        0.0, "dead zone on the normalised estimation error (Ioannou & Sun): no adaptation while |ε m| ≤ dead_zone; "
        "0 = off", "N")
    sign_regressor: bool = described(
        False, "add the regressor tanh(v/v_eps) (its parameter fed to u), so the AAD can hold a static friction force")
    v_eps: PositiveFloat = described(0.01, "smoothing velocity of the sign regressor", "m/s")
    require_oscillation: bool = described(
        False, "refuse to run (error) when the identification run has no oscillation worth cancelling, instead of "
        "warning")
    min_oscillation: PositiveFloat = described(
        1e-3, "an oscillation is worth cancelling when the identification run's tail oscillates in p by more than "
        "this (half peak-to-peak, detrended)", "m")

    @field_validator("gamma")
    @classmethod
    def _gamma(cls, v):
        _check_small(v, "gamma", max_len=200, max_depth=1)
        try:
            arr = np.asarray(v, dtype=float) if not isinstance(v, str) else None
        except (TypeError, ValueError, OverflowError):
            arr = None
        if arr is None or arr.ndim > 1 or arr.size == 0 or not np.all(np.isfinite(arr)) or np.any(arr < 0):
            raise ValueError("gamma must be a non-negative scalar or list")
        return arr.tolist()

    @model_serializer(mode="wrap")
    def _drop_default_robust_fields(self, handler):
        # the robust-adaptation fields are left out of the dump while at their defaults, so that a seed AAD
        # config serialises (and hashes: sweep point keys) as before they existed
        out = handler(self)
        if isinstance(out, dict):
            for k in _ROBUST_FIELDS:
                if getattr(self, k) == type(self).model_fields[k].default:
                    out.pop(k, None)
        return out


_ROBUST_FIELDS = ("sigma", "dead_zone", "sign_regressor", "v_eps", "require_oscillation", "min_oscillation")

#: one compensator, by kind
SingleCompensator = Annotated[
    Union[NoCompensator, AADCompensator, ModelFeedforwardCompensator, LuGreObserverCompensator,
          AdaptiveCoulombCompensator, IntegralCompensator, DitherCompensator], Field(discriminator="kind")
]


def _one_or_list(v) -> str:
    return "list" if isinstance(v, (list, tuple)) else "one"


#: ``compensator:`` takes one compensator or a list of them (a stack, added in order)
CompensatorConfig = Annotated[
    Union[Annotated[SingleCompensator, Tag("one")],
          Annotated[list[SingleCompensator], Field(max_length=8), Tag("list")]],
    Discriminator(_one_or_list),
]
