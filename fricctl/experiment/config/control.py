"""Config sections of the control side: controllers (and their design model) and compensators."""

from __future__ import annotations

import dataclasses
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import Field, field_validator, model_validator

from fricctl.experiment.config.base import FiniteFloat, NonNegFloat, PositiveFloat, _Model, _check_small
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


class DesignConfig(_Model):
    """Which model the controller is designed on."""

    model: Literal["nominal", "viscous", "augmented"] = "viscous"
    smoothing: SmoothingConfig = SmoothingConfig()
    z_source: Literal["oracle", "observer"] = Field(
        "observer",
        description="augmented LuGre: where the fed-back z comes from; 'oracle' reads the simulator",
    )
    observer_gain: NonNegFloat = Field(0.0, description="k of the LuGre observer ẑ' = v − |v|ẑ/g(v) − k e, e = p − p_ref")
    nominal: dict[str, PositiveFloat] | None = Field(
        None, description="override plant parameters for the design (robustness studies): M, m, l, J, g"
    )

    @field_validator("nominal")
    @classmethod
    def _nominal_keys(cls, v):
        allowed = tuple(f.name for f in dataclasses.fields(CartPoleParams))  # M, m, l, J, g, b_p
        bad = sorted(set(v or {}) - set(allowed))
        if bad:
            raise ValueError(f"unknown plant parameter(s) {', '.join(bad)}; allowed: {', '.join(allowed)}")
        return v


class _FeedbackController(_Model):
    design: DesignConfig = DesignConfig()
    Q: Any = Field([10.0, 100.0, 1.0, 1.0], description="state weight: diagonal list or matrix over [p, θ, v, ω]")
    q_z: NonNegFloat = Field(0.0, description="weight of z when the design model has it")
    R: Any = 1.0
    u_max: PositiveFloat | None = Field(None, description="actuator saturation |u| ≤ u_max (N)")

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
        Q = _matrix(self.Q, None, "Q")
        if Q.shape != (4, 4):
            raise ValueError(f"Q must be 4×4 over [p, θ, v, ω] (got {Q.shape[0]}×{Q.shape[1]}); weight z with q_z")
        if not np.allclose(Q, Q.T) or np.linalg.eigvalsh(Q).min() < -1e-12:
            raise ValueError("Q must be symmetric positive semidefinite")
        R = _matrix(self.R, None, "R")
        if R.shape != (1, 1) or not np.allclose(R, R.T) or np.linalg.eigvalsh(R).min() <= 0:
            raise ValueError("R must be a positive scalar (one input)")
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

    kind: Literal["lqr"] = "lqr"


class NOCController(_FeedbackController):
    """Nonlinear optimal controller: power-series HJB solution of the given order."""

    kind: Literal["noc"] = "noc"
    order: Annotated[int, Field(ge=1, le=15)] = 3


class OpenLoopController(_Model):
    """Open-loop force u(t) for friction identification experiments."""

    kind: Literal["open_loop"] = "open_loop"
    signal: Literal["constant", "step", "ramp", "sine"] = "constant"
    amplitude: FiniteFloat = 0.0
    t_start: NonNegFloat = Field(0.0, description="step/ramp start time (s)")
    rate: FiniteFloat = Field(0.0, description="ramp rate (N/s)")
    frequency_hz: NonNegFloat = 0.0
    offset: FiniteFloat = 0.0


class NoController(_Model):
    kind: Literal["none"] = "none"


ControllerConfig = Annotated[
    Union[LQRController, NOCController, OpenLoopController, NoController], Field(discriminator="kind")
]


# --------------------------------------------------------------------------- compensators


class NoCompensator(_Model):
    kind: Literal["none"] = "none"


class AADCompensator(_Model):
    """Adaptive anti-disturbance compensator (docs/physics.md § AAD compensator)."""

    kind: Literal["aad"] = "aad"
    source: Literal["observer", "oracle"] = Field("observer", description="where d comes from")
    observer_bandwidth: PositiveFloat = Field(50.0, description="low-pass cutoff of the disturbance observer (rad/s)")
    harmonics: Annotated[int, Field(ge=0, le=50)] = Field(3, description="number of frequencies; 0 = automatic")
    power_threshold: Annotated[float, Field(gt=0, lt=1)] = Field(0.05, description="automatic: keep peaks above this fraction of the largest")
    gamma: Any = Field(50.0, description="adaptation gain Γ: scalar or list (diagonal, 2 per frequency)")
    id_t_final: PositiveFloat | None = Field(None, description="identification run length (s); default = simulation.t_final")
    id_window: Annotated[list[NonNegFloat], Field(min_length=2, max_length=2)] | None = Field(
        None, description="[t0, t1] of the identification window; default: last half of the run"
    )
    frequencies_hz: list[PositiveFloat] | None = Field(None, description="skip identification and use these")
    bias: Literal["none", "estimate", "cancel"] = Field(
        "none",
        description="constant term in the regressor: none (sinusoids only, seed law); estimate (absorbs the DC "
        "part of d so it does not wind up θ, not fed to u); cancel (also added to u: adaptive integral action)",
    )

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


CompensatorConfig = Annotated[Union[NoCompensator, AADCompensator], Field(discriminator="kind")]
