"""The AAD compensator block: normalised-gradient adaptation and the momentum observer.

See the package docstring (:mod:`fricctl.control.aad`) and docs/physics.md § AAD compensator.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

import fricctl.physics.friction as fr
import fricctl.control.aad.law as law  # noqa: PLR0402 (not through the package: no cycle)
from fricctl.control.aad.law import DesignFriction
from fricctl.control.declared import Declared, Number
from fricctl.errors import DesignError
from fricctl.physics.plant import CartPoleParams

ORACLE_LABEL = "oracle (idealised: reads the simulator's friction force)"
OBSERVER_LABEL = "observer"


def design_friction(info, plant_friction: fr.FrictionParams, smoothing: fr.Smoothing) -> DesignFriction:
    """F_design(v): the friction force the controller's design model already contains.

    0 for ``nominal`` (or a frictionless plant), F_v v for ``viscous``, the smoothed static model
    for an ``augmented`` Coulomb/Stribeck design. Augmented LuGre is refused (DesignError): its
    friction depends on the design model's z state, not on measured signals alone. The result is a
    :class:`fricctl.control.aad.law.DesignFriction` (callable on v, over numpy or sympy).
    """
    dm = info.design_model
    kind = dm.kind if dm is not None else "nominal"
    law = plant_friction.law
    if kind == "nominal" or law.design_as == "nominal":
        return DesignFriction("zero")
    if kind == "viscous" or law.design_as == "viscous":
        return DesignFriction("viscous", plant_friction)
    if law.n_states:
        raise DesignError(f"compensator: aad is not supported with an augmented {law.label} design (its friction "
                          "depends on the design model's z state); use controller.design.model viscous or nominal")
    return DesignFriction("static", replace(plant_friction, smoothing=fr.Smoothing(sign=smoothing.sign, a=smoothing.a)))


@dataclass
class AADBlock(Declared):
    """AAD compensator block (continuous-block protocol of :mod:`fricctl.sim.problem`, named ``aad``).

    States ``xs = [α_11, α_12, …, α_N1, α_N2, P̂]``: the 2N adaptive parameters and the momentum
    observer's P̂ (always simulated; used for the adaptation only with ``source='observer'``).

    Parameters
    ----------
    omegas : array
        ω_j (rad/s).
    gamma : array
        Diagonal of Γ (length 2N; a scalar is broadcast).
    source : {"observer", "oracle"}
    bandwidth : float
        λ (rad/s) of the observer's low-pass ṙ = λ (d − r).
    params : CartPoleParams
        Design-model plant parameters (M, m, l) for the momentum P.
    f_design : callable
        F_design(v).
    P0 : float
        Momentum at t = 0 from the initial state, so that r(0) = 0.
    """

    omegas: np.ndarray
    gamma: np.ndarray
    source: str
    bandwidth: float
    params: CartPoleParams
    f_design: DesignFriction
    P0: float = 0.0
    theta0: np.ndarray | None = None
    bias: str = "none"
    #: σ of the σ-modification θ̇ = Γ (ε φ − σ θ) (1/s; Ioannou & Sun § 8.5.2), 0: off
    sigma: float = 0.0
    #: dead zone δ0 on the normalised error ε m (N; Ioannou & Sun § 8.5.4), 0: off
    dead_zone: float = 0.0
    #: sign-type regressor s(v) = tanh(v/v_eps) (its parameter b_s, fed to u, holds a static friction force)
    sign_regressor: bool = False
    v_eps: float = 0.01
    _gain: np.ndarray = field(default_factory=lambda: np.zeros(0))
    _phase: np.ndarray = field(default_factory=lambda: np.zeros(0))
    #: the block's name in ``Problem.layout``
    name = "aad"

    def __post_init__(self):
        self.omegas = np.asarray(self.omegas, dtype=float).reshape(-1)
        if self.bias not in ("none", "estimate", "cancel"):
            raise DesignError(f"compensator.bias: unknown {self.bias!r}")
        n = 2 * self.omegas.size + (self.bias != "none") + int(self.sign_regressor)
        g = np.asarray(self.gamma, dtype=float).reshape(-1)
        if g.size == 1:
            g = np.full(n, g[0])
        elif g.size == 2 * self.omegas.size and n > g.size and g.size:
            g = np.append(g, np.full(n - g.size, g.mean()))  # bias / sign gains: mean of the given diagonal
        if g.size != n:
            raise DesignError(f"compensator.gamma: expected a scalar or {n} values (2 per frequency"
                             f"{', +1 for the bias' if self.bias != 'none' else ''}), got {g.size}")
        self.gamma = g
        lam = self.bandwidth
        if self.source == "observer":
            self._gain = 1.0 / np.sqrt(1.0 + (self.omegas / lam) ** 2)
            self._phase = -np.arctan(self.omegas / lam)
        else:
            self._gain = np.ones(self.omegas.size)
            self._phase = np.zeros(self.omegas.size)

    # -- layout
    @property
    def n_theta(self) -> int:
        return 2 * self.omegas.size

    @property
    def n_bias(self) -> int:
        return 0 if self.bias == "none" else 1

    @property
    def n_sign(self) -> int:
        """1 with the sign regressor (its parameter b_s), else 0."""
        return int(self.sign_regressor)

    @property
    def n_filter(self) -> int:
        """1 when the sign regressor is low-passed like the observer's r (observer source), else 0."""
        return int(self.sign_regressor and self.source == "observer")

    @property
    def n_params(self) -> int:
        return self.n_theta + self.n_bias + self.n_sign

    @property
    def n_states(self) -> int:
        return self.n_params + self.n_filter + 1

    @property
    def state_names(self) -> tuple[str, ...]:
        names = []
        for j in range(self.omegas.size):
            names += [f"aad_alpha{j + 1}_1", f"aad_alpha{j + 1}_2"]
        if self.n_bias:
            names.append("aad_bias")
        if self.n_sign:
            names.append("aad_sign")
        if self.n_filter:
            names.append("aad_sign_filtered")
        return tuple(names) + ("aad_Phat",)

    def initial_state(self) -> np.ndarray:
        th = np.zeros(self.n_theta) if self.theta0 is None else np.asarray(self.theta0, dtype=float)
        return np.concatenate([th, np.zeros(self.n_bias + self.n_sign + self.n_filter), [self.P0]])

    def sign_of(self, v):
        """s(v) = tanh(v / v_eps), the sign-type regressor."""
        return law.sign_of(v, self)

    # -- signals (fricctl.control.aad.law: one definition for the scipy and the compiled engine)
    def regressor(self, t: float) -> np.ndarray:
        """ψ(t) = [sin ω_1 t, cos ω_1 t, …]."""
        return law.regressor(t, self)

    def filtered_regressor(self, t: float) -> np.ndarray:
        """ψ_f(t): ψ through the observer's low-pass in steady state (= ψ for the oracle)."""
        return law.filtered_regressor(t, self)

    def momentum(self, xp: np.ndarray) -> float:
        """P = (M+m) v + m l ω cos θ (design parameters)."""
        return law.momentum(xp, self.params)

    def observer_output(self, xp, xs) -> float:
        """r = λ (P̂ − P), the low-passed disturbance estimate."""
        return law.observer_output(xp, xs, self)

    # -- declaration (fricctl.control.declared): the compiled engine's per-row numbers and structure
    def numbers(self):
        if not isinstance(self.f_design, DesignFriction):
            from fricctl.errors import NotBatchable

            raise NotBatchable("aad with an F_design that is not a DesignFriction")
        out = [Number("omegas", "w", "array"), Number("_gain", "g", "array"), Number("_phase", "ph", "array"),
               Number("gamma", "gam", "array"), Number("bandwidth", "lam"), Number("params.M"), Number("params.m"),
               Number("params.l"), Number("v_eps")]
        out += [Number("sigma")] if self.sigma > 0 else []
        out += [Number("dead_zone")] if self.dead_zone > 0 else []
        if self.f_design.kind != "zero":
            out.append(Number("f_design.params", "fd_", "levels"))
        return tuple(out)

    def structure(self):
        fd = self.f_design
        return (self.omegas.size, self.source, self.bias, self.n_sign, self.n_filter, self.sigma > 0,
                self.dead_zone > 0, getattr(fd, "kind", None),
                (fd.params.model, fd.params.smoothing) if getattr(fd, "kind", "zero") != "zero" else None)

    @property
    def reads_time(self) -> bool:
        return self.omegas.size > 0  # the sinusoids ψ(t)

    def force(self, t, xp, xs, u_c, ops=fr.NUMPY):
        return law.aad_force(t, xp, xs, self, ops)

    def rates(self, t, xp, xs, u, F, ops=fr.NUMPY):
        return list(law.aad_rates(t, xp, xs, u, F, self, ops))

    def output(self, t, xp, xs) -> float:
        """d̂ = θᵀψ (+ b with ``bias='cancel'``), added to the control (:func:`fricctl.control.aad.law.aad_force`)."""
        return law.aad_force(t, xp, xs, self)

    def derivative(self, t, xp, xs, u, F) -> np.ndarray:
        """[θ̇, (ḃ), (ḃ_s), (ṡ_f), P̂̇] (:func:`fricctl.control.aad.law.aad_rates`): θ̇ = Γ (ε φ − σ θ),
        ε = (y − θᵀφ)/(1 + φᵀφ), φ = [ψ_f (, 1) (, s_f)]; P̂̇ = u − F_design(v) − r; ṡ_f = λ (s(v) − s_f)."""
        return law.aad_rates(t, xp, xs, u, F, self)

    def amplitudes_phases(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A_j = √(α_j1² + α_j2²), φ_j = atan2(α_j2, α_j1) for θ of shape (..., 2N)."""
        a1, a2 = theta[..., 0::2], theta[..., 1::2]
        return np.hypot(a1, a2), np.arctan2(a2, a1)


__all__ = ["AADBlock", "design_friction", "ORACLE_LABEL", "OBSERVER_LABEL"]
