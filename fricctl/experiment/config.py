"""Experiment configuration: pydantic models, YAML loading and one-line error messages.

Every model forbids unknown keys (a typo is an error, not a silently ignored setting). Controller,
plant and compensator are ``kind:``-tagged unions. Physical checks (masses > 0, F_s ≥ F_c,
a > 0, ε > 0, Q ⪰ 0, R ≻ 0, …) are validators here, so a bad value is refused before anything
runs. See docs/config.md for the reference.
"""

from __future__ import annotations

from fricctl.errors import ConfigError  # noqa: F401  (re-exported)
import copy
import math
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

import fricctl.physics.friction as fr
from fricctl.physics.plant import QUANSER_ROD_LENGTH, BlockParams, CartPoleParams

PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)


# --------------------------------------------------------------------------- friction


class SmoothingConfig(_Model):
    """Smooth approximations of sign and |·| (docs/physics.md § Smooth approximations)."""

    sign: Literal["exact", "sigmoid", "dirac"] = "exact"
    a: PositiveFloat = Field(100.0, description="sigmoid: tanh(a v/2), sharper as a→∞; dirac: erf(v/a), sharper as a→0")
    abs: Literal["exact", "sqrt"] = "exact"
    eps: PositiveFloat = Field(1e-4, description="|v| ≈ sqrt(v² + eps) (m²/s²)")

    def to_smoothing(self) -> fr.Smoothing:
        return fr.Smoothing(sign=self.sign, a=self.a, abs=self.abs, eps=self.eps)


class FrictionConfig(_Model):
    """Friction of the track on the cart (Table 1 defaults)."""

    model: Literal["none", "viscous", "coulomb", "davinci", "exponential", "stribeck", "lugre"] = "none"
    F_c: NonNegFloat = 0.431
    F_s: NonNegFloat = 0.844
    v_s: PositiveFloat = 0.105
    F_v: NonNegFloat = Field(3.0, description="viscous coefficient, = sigma2 of LuGre (N s/m)")
    sigma0: PositiveFloat = 121.0
    sigma1: NonNegFloat = 70.0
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
        return fr.FrictionParams(
            model=self.model, F_c=self.F_c, F_s=self.F_s, v_s=self.v_s, F_v=self.F_v,
            sigma0=self.sigma0, sigma1=self.sigma1, smoothing=sm,
        )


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
    M: PositiveFloat = 0.57
    m: PositiveFloat = 0.230
    l: PositiveFloat = 0.3302
    J: NonNegFloat | None = Field(None, description="pole inertia about its CoM; default m·0.6413²/12")
    g: PositiveFloat = 9.81
    b_p: NonNegFloat = 0.0
    friction: FrictionConfig = FrictionConfig()
    initial: CartPoleInitial = CartPoleInitial()

    def to_params(self) -> CartPoleParams:
        J = self.m * QUANSER_ROD_LENGTH**2 / 12 if self.J is None else self.J
        return CartPoleParams(M=self.M, m=self.m, l=self.l, J=J, g=self.g, b_p=self.b_p)


class BlockInitial(_Model):
    x: FiniteFloat = 0.0
    v: FiniteFloat = 0.0
    z: FiniteFloat = 0.0


class BlockPlant(_Model):
    """1-DOF mass on a track, optional spring whose far end moves at ``spring_velocity``."""

    kind: Literal["block"] = "block"
    mass: PositiveFloat = 1.0
    spring_k: NonNegFloat = 0.0
    spring_velocity: FiniteFloat = 0.0
    spring_x0: FiniteFloat = 0.0
    friction: FrictionConfig = FrictionConfig()
    initial: BlockInitial = BlockInitial()

    def to_params(self) -> BlockParams:
        return BlockParams(self.mass, self.spring_k, self.spring_velocity, self.spring_x0)


PlantConfig = Annotated[Union[CartPolePlant, BlockPlant], Field(discriminator="kind")]


# --------------------------------------------------------------------------- controllers


def _check_small(value, name: str, max_len: int, max_depth: int) -> None:
    """Refuse oversized or deeply nested input before numpy expands it (YAML alias bombs)."""
    stack = [(value, 0)]
    while stack:
        v, d = stack.pop()
        if isinstance(v, (list, tuple)):
            if d >= max_depth or len(v) > max_len:
                raise ValueError(f"{name} has too many entries or is nested too deeply")
            stack.extend((x, d + 1) for x in v)
        elif isinstance(v, dict):
            raise ValueError(f"{name} must be numbers (scalar, list or matrix), not a mapping")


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
        allowed = ("M", "m", "l", "J", "g", "b_p")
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


# --------------------------------------------------------------------------- compensator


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


# --------------------------------------------------------------------------- simulation, metrics


class SimulationConfig(_Model):
    t_final: PositiveFloat = 20.0
    dt_save: PositiveFloat = Field(0.002, description="sampling of the stored time series (s)")
    method: Literal["auto", "RK45", "DOP853", "Radau", "BDF", "LSODA", "RK23"] = Field(
        "auto", description="scipy solve_ivp method; auto: LSODA for LuGre, DOP853 otherwise"
    )
    rtol: PositiveFloat = 1e-8
    atol: PositiveFloat = 1e-10
    max_step: PositiveFloat | None = None
    max_events: Annotated[int, Field(ge=1)] = Field(20000, description="stick/slip switch budget")
    max_wall_time: PositiveFloat = Field(120.0, description="wall-clock budget of one run (s)")
    theta_bound: PositiveFloat = Field(1.5, description="|θ| above this ends the run as diverged (rad)")
    position_bound: PositiveFloat = Field(50.0, description="|p| above this ends the run as diverged (m)")
    max_samples: Annotated[int, Field(ge=10, le=10**12)] = Field(5_000_000, description="refuse runs that would store more samples")

    @model_validator(mode="after")
    def _samples(self):
        n = self.t_final / self.dt_save
        if n > self.max_samples:
            raise ValueError(
                f"t_final/dt_save = {n:.3g} samples (≈{n * 8 * 8 / 1e9:.2g} GB) exceeds max_samples = {self.max_samples}; raise max_samples to allow it"
            )
        return self


class MetricsConfig(_Model):
    p_ref: FiniteFloat = 0.0
    tail_fraction: Annotated[float, Field(gt=0, le=1)] = Field(0.25, description="'last part' of the horizon")
    ball_theta: PositiveFloat = Field(0.2, description="stabilised: |θ| in the tail below this (rad); a bounded limit cycle counts")
    ball_p: PositiveFloat = Field(1.0, description="stabilised: |p − p_ref| in the tail below this (m)")
    converged_tol: PositiveFloat = Field(0.01, description="converged: tail |θ| (rad) and |p − p_ref| (m) below this")


class Config(_Model):
    """One experiment."""

    name: str = "experiment"
    description: str = ""
    plant: PlantConfig = CartPolePlant()
    controller: ControllerConfig = LQRController()
    compensator: CompensatorConfig = NoCompensator()
    simulation: SimulationConfig = SimulationConfig()
    metrics: MetricsConfig = MetricsConfig()

    @field_validator("name")
    @classmethod
    def _name(cls, v: str) -> str:
        # the name is the default result file name (results/<name>.h5) and an HDF5 attribute
        if not v.strip() or v in (".", ".."):
            raise ValueError("must be a non-empty file-name stem")
        if any(c in v for c in "/\\") or any(ord(c) < 32 or ord(c) == 127 for c in v):
            raise ValueError("must not contain path separators or control characters (it names the result file)")
        try:
            v.encode("utf-8")
        except UnicodeEncodeError:
            raise ValueError("must be valid Unicode text") from None
        return v

    @model_validator(mode="before")
    @classmethod
    def _default_kinds(cls, data):
        # a plant or controller mapping without `kind:` means the common case
        if isinstance(data, dict):
            data = dict(data)
            for key, default in (("plant", "cartpole"), ("controller", "lqr")):
                sub = data.get(key)
                if isinstance(sub, dict) and "kind" not in sub:
                    data[key] = {"kind": default, **sub}
        return data

    @model_validator(mode="after")
    def _checks_that_span_sections(self):
        s = self.simulation
        if s.dt_save > s.t_final / 2:
            raise ValueError(f"simulation.dt_save ({s.dt_save:g} s) must be at most t_final/2 = {s.t_final / 2:g} s "
                             "(at least 3 stored samples)")
        if isinstance(self.plant, CartPolePlant) and abs(self.plant.initial.theta) >= s.theta_bound:
            raise ValueError(f"plant.initial.theta ({self.plant.initial.theta:g}) is beyond simulation.theta_bound "
                             f"({s.theta_bound:g} rad): the run would end as diverged at t = 0")
        c = self.compensator
        if c.kind == "aad":
            T_id = c.id_t_final or s.t_final
            if c.id_window is not None and not (c.id_window[0] < c.id_window[1] <= T_id + 1e-9):
                raise ValueError(f"compensator.id_window: [{c.id_window[0]:g}, {c.id_window[1]:g}] must satisfy "
                                 f"t0 < t1 ≤ the identification run length {T_id:g} s")
            ng = len(c.gamma) if isinstance(c.gamma, list) else 1
            if ng > 1 and c.harmonics > 0 and c.frequencies_hz is None:
                nb = 0 if getattr(c, "bias", "none") == "none" else 1
                n = 2 * c.harmonics + nb
                if ng not in (n, n - nb):
                    raise ValueError(f"compensator.gamma: expected a scalar or {n} values (2 per frequency"
                                     f"{', +1 for the bias' if nb else ''}), got {ng}")
        return self

    @model_validator(mode="after")
    def _consistency(self):
        if isinstance(self.plant, BlockPlant) and self.controller.kind in ("lqr", "noc"):
            raise ValueError("controller: the block plant takes only 'open_loop' or 'none' controllers")
        if isinstance(self.plant, BlockPlant) and self.compensator.kind != "none":
            raise ValueError("compensator: only the cart-pole takes a compensator")
        if self.compensator.kind == "aad" and self.controller.kind not in ("lqr", "noc"):
            raise ValueError("compensator: aad needs an lqr or noc controller")
        return self


# --------------------------------------------------------------------------- loading


def _field_path(loc) -> list:
    """The user's field path: drop the union tag pydantic inserts after plant/controller/compensator
    (only there — a user's unknown key may well be spelt 'none' or 'lqr')."""
    loc = list(loc)
    if len(loc) > 1 and loc[0] in ("plant", "controller", "compensator") and loc[1] in _UNION_TAGS:
        del loc[1]
    return loc


def _loc(err: dict) -> str:
    return ".".join(str(p) for p in _field_path(err["loc"]))


_UNION_TAGS = {"cartpole", "block", "lqr", "noc", "open_loop", "none", "aad"}


def _line_of(node, path: list) -> int | None:
    """Line (1-based) of the YAML node at ``path`` in a composed document, if it exists."""
    line = None
    for key in path:
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                if k.value == str(key):
                    line = k.start_mark.line + 1
                    node = v
                    break
            else:
                return line
        elif isinstance(node, yaml.SequenceNode) and isinstance(key, int) and key < len(node.value):
            node = node.value[key]
            line = node.start_mark.line + 1
        else:
            return line
    return line


def format_validation_error(exc: ValidationError, source: str, text: str | None = None) -> str:
    """One line: ``source:LINE: field.path: problem`` for the first error (+ count of others)."""
    errs = exc.errors(include_url=False)
    e = errs[0]
    loc = _loc(e) or "(top level)"
    msg = e["msg"].removeprefix("Value error, ")
    if e["type"] == "extra_forbidden":
        msg = "unknown key (check the spelling; see `fricctl schema`)"
    if e["type"] == "union_tag_invalid":
        ctx = e.get("ctx") or {}
        msg = f"kind {ctx.get('tag')!r} is not one of {ctx.get('expected_tags', '')}"
    where = source
    if text is not None:
        try:
            node = yaml.compose(text)
            path = _field_path(e["loc"])
            ln = _line_of(node, path) if node is not None else None
            if ln:
                where = f"{source}:{ln}"
        except yaml.YAMLError:
            pass
    others = [(_loc(x) or "(top level)") for x in errs[1:]]
    more = f" (also invalid: {', '.join(others[:5])}{', …' if len(others) > 5 else ''})" if others else ""
    if not _loc(e):  # a cross-section check: its message starts with the field it is about
        return f"{where}: {msg}{more}"
    return f"{where}: {loc}: {msg}{more}"


def set_dotted(data: dict, dotted: str, value: Any) -> dict:
    """Return a copy of ``data`` with ``a.b.c = value`` (intermediate mappings created)."""
    out = copy.deepcopy(data)
    keys = dotted.split(".")
    if not all(keys):
        raise ConfigError(f"--set {dotted}: empty key in dotted path")
    cur = out
    for k in keys[:-1]:
        nxt = cur.get(k)
        if nxt is None:
            nxt = {}
            cur[k] = nxt
        if not isinstance(nxt, dict):
            raise ConfigError(f"--set {dotted}: '{k}' is not a mapping")
        cur = nxt
    cur[keys[-1]] = value
    return out


def parse_set(expr: str) -> tuple[str, Any]:
    """Parse ``dotted.key=value`` (value as YAML: numbers, lists, strings)."""
    if "=" not in expr:
        raise ConfigError(f"--set {expr!r}: expected dotted.key=value")
    key, raw = expr.split("=", 1)
    try:
        value = yaml.safe_load(raw) if raw.strip() else None
    except yaml.YAMLError:
        value = raw
    return key.strip(), value


MAX_CONFIG_BYTES = 16 * 2**20


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that refuses a key given twice in one mapping (PyYAML keeps the last silently)."""


def _construct_unique_mapping(loader, node, deep=False):
    seen: dict = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            hash(key)
        except TypeError:
            continue  # PyYAML reports unhashable keys itself
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r} (first given on line {seen[key] + 1})", key_node.start_mark)
        seen[key] = key_node.start_mark.line
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_unique_mapping)


def read_yaml(path: str | Path) -> tuple[dict, str]:
    """Read a YAML mapping; raise ConfigError with a one-line message on any problem."""
    path = Path(path)
    try:  # bounded read: `fricctl validate /dev/zero` (or a runaway generated file) must not eat the memory
        with open(path, "rb") as fh:
            raw = fh.read(MAX_CONFIG_BYTES + 1)
        if len(raw) > MAX_CONFIG_BYTES:
            raise ConfigError(f"{path}: too large for a config file (over {MAX_CONFIG_BYTES // 2**20} MiB)")
        text = raw.decode("utf-8").replace("\r\n", "\n")
    except FileNotFoundError:
        raise ConfigError(f"{path}: file not found") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: is a directory, not a config file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read ({type(exc).__name__}: {exc})") from None
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{path}:{mark.line + 1}" if mark is not None else str(path)
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{where}: malformed YAML: {problem}") from None
    except RecursionError:
        raise ConfigError(f"{path}: malformed YAML: nested too deeply") from None
    if data is None:
        raise ConfigError(f"{path}: empty config (expected a mapping of fields)")
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: top level must be a mapping of fields, got {type(data).__name__}")
    return data, text


def validate(data: dict, source: str = "<config>", text: str | None = None) -> Config:
    """Validate a mapping into a :class:`Config` (ConfigError on failure)."""
    try:
        cfg = Config.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, source, text)) from None
    except (RecursionError, OverflowError, TypeError, ValueError) as exc:
        raise ConfigError(f"{source}: invalid config ({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''})") from None
    _check_design(cfg, source)
    return cfg


def _check_design(cfg: Config, source: str) -> None:
    """Cross-field checks that need the physics (design model must be differentiable)."""
    c = cfg.controller
    if c.kind not in ("lqr", "noc") or not isinstance(cfg.plant, CartPolePlant):
        return
    d = c.design
    fm = cfg.plant.friction.model
    if d.model == "augmented":
        if fm in ("coulomb", "exponential") and d.smoothing.sign == "exact":
            raise ConfigError(
                f"{source}: controller.design.smoothing.sign: augmented design of the {fm} model needs sigmoid or dirac"
            )
        if fm == "lugre" and d.smoothing.abs == "exact":
            raise ConfigError(
                f"{source}: controller.design.smoothing.abs: augmented LuGre design needs sqrt (|v| ≈ sqrt(v²+ε))"
            )


def load_config(path: str | Path, overrides: list[str] | None = None) -> tuple[Config, dict]:
    """Load, override (``--set``) and validate a YAML config. Returns (config, raw mapping)."""
    data, text = read_yaml(path)
    for expr in overrides or []:
        try:
            key, value = parse_set(expr)
            data = set_dotted(data, key, value)
        except ConfigError as exc:  # name the file too: the override may clash with it
            raise ConfigError(f"{path}: {exc}") from None
        except RecursionError:
            raise ConfigError(f"{path}: --set {expr.split('=', 1)[0].strip()}: value nested too deeply") from None
        text = None  # line numbers refer to the file, not the overridden mapping
    if "name" not in data:
        data = {**data, "name": Path(path).stem}
    return validate(data, str(path), text), data


def resolved_yaml(cfg: Config) -> str:
    """The fully resolved config (every default filled in) as YAML text."""
    return yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False, allow_unicode=True)


def json_schema() -> dict:
    return Config.model_json_schema()


def is_finite_number(x) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


def config_reference_markdown() -> str:
    """Markdown reference of every config field (type, default, description), from the models."""
    import typing

    def tname(ann) -> str:
        s = str(ann).replace("typing.", "")
        s = s.replace("<class '", "").replace("'>", "")
        s = s.replace("fricctl.experiment.config.", "")
        if "Annotated[" in s:  # drop pydantic constraint metadata: keep the base type
            base = s.split("Annotated[", 1)[1].split(",", 1)[0]
            s = f"{base} or None" if s.startswith("Optional") else base
        return s.replace("|", "\\|")

    seen: set = set()
    lines = ["# Config reference", "", "Generated from `fricctl/config.py` (`fricctl schema --markdown`). "
             "Unknown keys are errors. Units: SI (m, kg, s, N, rad).", ""]

    def walk(model, prefix: str, title: str):
        if model in seen and prefix:
            pass
        seen.add(model)
        lines.extend([f"## {title}", "", (model.__doc__ or "").strip().splitlines()[0] if model.__doc__ else "", "",
                      "| field | type | default | description |", "|---|---|---|---|"])
        subs = []
        for name, f in model.model_fields.items():
            d = f.default
            if isinstance(d, BaseModel):
                d = "(see below)"
            lines.append(f"| `{prefix}{name}` | {tname(f.annotation)} | `{d}` | {(f.description or '').replace('|', chr(92) + '|')} |")
            ann = f.annotation
            for arg in (typing.get_args(ann) or (ann,)):
                for a2 in (typing.get_args(arg) or (arg,)):
                    if isinstance(a2, type) and issubclass(a2, BaseModel):
                        subs.append((a2, f"{prefix}{name}.", f"`{prefix}{name}` — {a2.__name__}"))
        lines.append("")
        for m, p, t in subs:
            walk(m, p, t)

    walk(Config, "", "Config (top level)")
    return "\n".join(lines) + "\n"
