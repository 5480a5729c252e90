"""Friction models — one definition for numeric simulation and the symbolic design model.

Every function here takes an ``ops`` namespace (:data:`NUMPY` or :data:`SYMPY`) so the *same*
expression builds the float arrays the simulator integrates and the sympy expressions the
controllers are designed from (``tests/test_friction.py`` checks that the two agree).

Models (docs/physics.md § Friction, seed equations 1–5), with v the sliding velocity and F the force of the
track on the body (it opposes motion):

* ``none``:        F = 0
* ``viscous``:     F = F_v v
* ``coulomb``:     F = F_c sign(v) + F_v v            (the seed's "Da Vinci" model)
* ``exponential``: F = (F_c + (F_s − F_c) e^{−(v/v_s)²}) sign(v) + F_v v   (Stribeck)
* ``lugre``:       F = σ0 z + σ1 ż + σ2 v,  ż = v − |v| z / g(v),
                   g(v) = (F_c + (F_s − F_c) e^{−(v/v_s)²}) / σ0

Smooth approximations (docs/physics.md § Smooth approximations, seed equations 19–21):

* ``sigmoid(a)``:  sign(x) ≈ (1 − e^{−ax})/(1 + e^{−ax}) = tanh(a x / 2)     (sharper as a → ∞)
* ``dirac(a)``:    sign(x) ≈ erf(x / a), the integral of 2 δ_a, δ_a(x) = e^{−(x/a)²}/(a √π)
                   (sharper as a → 0)
* ``sqrt_abs(ε)``: |x| ≈ sqrt(x² + ε)                                          (exact as ε → 0)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Literal

import numpy as np
import sympy as sp

FrictionModel = Literal["none", "viscous", "coulomb", "exponential", "lugre"]
SignApprox = Literal["exact", "sigmoid", "dirac"]
AbsApprox = Literal["exact", "sqrt"]

def _erf(x):
    """scipy.special.erf, imported on first use (0.17 s of import that only the dirac smoothing needs)."""
    import scipy.special

    return scipy.special.erf(x)


#: Elementwise operations on float arrays.
NUMPY = SimpleNamespace(
    name="numpy",
    exp=np.exp,
    sqrt=np.sqrt,
    tanh=np.tanh,
    erf=_erf,
    sign=np.sign,
    abs=np.abs,
    sin=np.sin,
    cos=np.cos,
)

#: The same operations on sympy expressions.
SYMPY = SimpleNamespace(
    name="sympy",
    exp=sp.exp,
    sqrt=sp.sqrt,
    tanh=sp.tanh,
    erf=sp.erf,
    sign=sp.sign,
    abs=sp.Abs,
    sin=sp.sin,
    cos=sp.cos,
)


@dataclass(frozen=True)
class Smoothing:
    """Which non-differentiable pieces are replaced by smooth approximations.

    Parameters
    ----------
    sign : {"exact", "sigmoid", "dirac"}
        Approximation of sign(v). ``sigmoid``: tanh(a v / 2); ``dirac``: erf(v / a).
    a : float
        Sharpness parameter. Note the opposite sense: the sigmoid is sharper as a → ∞,
        the Dirac/erf approximation is sharper as a → 0.
    abs : {"exact", "sqrt"}
        Approximation of |v| (LuGre ż equation): sqrt(v² + eps).
    eps : float
        ε of the sqrt approximation (m²/s²).
    """

    sign: SignApprox = "exact"
    a: float = 100.0
    abs: AbsApprox = "exact"
    eps: float = 1e-4

    @property
    def label(self) -> str:
        parts = []
        if self.sign != "exact":
            parts.append(f"{self.sign}(a={self.a:g})")
        if self.abs != "exact":
            parts.append(f"sqrt_abs(eps={self.eps:g})")
        return "+".join(parts) if parts else "exact"


EXACT = Smoothing()


@dataclass(frozen=True)
class FrictionParams:
    """Friction parameters; the levels default to Table 1 of docs/physics.md § Friction.

    ``F_v`` is both the viscous coefficient of the static models and σ2 of LuGre. The model defaults
    to ``"none"`` (frictionless), as an experiment config without ``friction.model`` does; these
    defaults are the config's (``fricctl.experiment.config`` reads them from here).
    """

    model: FrictionModel = "none"
    F_c: float = 0.431  # Coulomb level (N)
    F_s: float = 0.844  # static / break-away level (N)
    v_s: float = 0.105  # Stribeck velocity (m/s)
    F_v: float = 3.0  # viscous coefficient = σ2 (N·s/m)
    sigma0: float = 121.0  # bristle stiffness (N/m)
    sigma1: float = 70.0  # bristle damping (N·s/m)
    smoothing: Smoothing = field(default_factory=Smoothing)

    @property
    def has_state(self) -> bool:
        """True for LuGre (the bristle deflection z is a state)."""
        return self.model == "lugre"

    @property
    def is_set_valued(self) -> bool:
        """True when F has a hard sign at v = 0 (stick/slip must be resolved)."""
        return self.model in ("coulomb", "exponential") and self.smoothing.sign == "exact"

    @property
    def breakaway(self) -> float:
        """Largest force the contact holds at v = 0: F_s (Stribeck) or F_c (Coulomb)."""
        if self.model == "exponential":
            return self.F_s
        if self.model == "coulomb":
            return self.F_c
        return 0.0


def smooth_sign(x, smoothing: Smoothing, ops=NUMPY):
    """sign(x), or its smooth approximation (seed eqs. 19–20)."""
    if smoothing.sign == "sigmoid":
        return ops.tanh(smoothing.a * x / 2)  # = (1 − e^{−ax})/(1 + e^{−ax})
    if smoothing.sign == "dirac":
        return ops.erf(x / smoothing.a)  # = ∫ 2 δ_a
    return ops.sign(x)


def dirac_delta(x, a: float, ops=NUMPY):
    """δ_a(x) = e^{−(x/a)²} / (a √π), the approximation of d sign / dx = 2 δ (seed eq. 20)."""
    return ops.exp(-((x / a) ** 2)) / (a * np.sqrt(np.pi))


def smooth_abs(x, smoothing: Smoothing, ops=NUMPY):
    """|x|, or sqrt(x² + ε) (seed eq. 21)."""
    if smoothing.abs == "sqrt":
        return ops.sqrt(x**2 + smoothing.eps)
    return ops.abs(x)


def stribeck_level(v, p: FrictionParams, ops=NUMPY):
    """Sliding friction level F_c + (F_s − F_c) e^{−(v/v_s)²} (F_c alone for Coulomb)."""
    if p.model == "coulomb":
        return p.F_c + 0 * v
    return p.F_c + (p.F_s - p.F_c) * ops.exp(-((v / p.v_s) ** 2))


def static_friction(v, p: FrictionParams, ops=NUMPY, smoothing: Smoothing | None = None):
    """Friction force of the memoryless models at velocity v.

    With the exact sign this is the value for v ≠ 0; at v = 0 the hard models are set-valued
    and the simulator resolves stick/slip (``fricctl.sim.scipy_engine``).
    """
    s = p.smoothing if smoothing is None else smoothing
    if p.model == "none":
        return 0 * v
    if p.model == "viscous":
        return p.F_v * v
    if p.model in ("coulomb", "exponential"):
        return stribeck_level(v, p, ops) * smooth_sign(v, s, ops) + p.F_v * v
    raise ValueError(f"static_friction: model {p.model!r} has an internal state; use lugre_*")


def lugre_g(v, p: FrictionParams, ops=NUMPY):
    """g(v) = (F_c + (F_s − F_c) e^{−(v/v_s)²}) / σ0 (m)."""
    return (p.F_c + (p.F_s - p.F_c) * ops.exp(-((v / p.v_s) ** 2))) / p.sigma0


def lugre_zdot(v, z, p: FrictionParams, ops=NUMPY, smoothing: Smoothing | None = None):
    """Bristle dynamics ż = v − |v| z / g(v)."""
    s = p.smoothing if smoothing is None else smoothing
    return v - smooth_abs(v, s, ops) * z / lugre_g(v, p, ops)


def lugre_force(v, z, p: FrictionParams, ops=NUMPY, smoothing: Smoothing | None = None):
    """F = σ0 z + σ1 ż + σ2 v."""
    zdot = lugre_zdot(v, z, p, ops, smoothing)
    return p.sigma0 * z + p.sigma1 * zdot + p.F_v * v


def lugre_steady_state_z(v, p: FrictionParams):
    """Steady sliding (ż = 0): z_ss = g(v) sign(v), so F_ss = the exponential model's force."""
    return lugre_g(v, p) * np.sign(v)


def friction_force(v, z, p: FrictionParams, ops=NUMPY, smoothing: Smoothing | None = None):
    """Friction force for any model (z ignored except for LuGre)."""
    if p.model == "lugre":
        return lugre_force(v, z, p, ops, smoothing)
    return static_friction(v, p, ops, smoothing)
