"""Design models: the symbolic vector field a controller is designed on.

Built from the same definitions the simulator integrates (``fricctl.physics.plant``,
``fricctl.physics.friction``) evaluated over sympy, so the design model and the truth cannot drift apart.

Kinds (docs/physics.md § Smooth approximations, design models):

* ``nominal``   — no friction: F = 0.
* ``viscous``   — only the known, linear part F = F_v v (σ2 v for LuGre). The default.
* ``augmented`` — the plant's friction model with its non-differentiable pieces smoothed:
  sign → sigmoid(a) or dirac(a) for Coulomb/exponential; |v| → sqrt(v² + ε) for LuGre, whose
  bristle deflection z becomes a fifth state.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
import sympy as sp

from fricctl.errors import DesignError
from fricctl.physics.friction import SYMPY, FrictionParams, Smoothing
from fricctl.physics.plant import CartPoleParams, cartpole_accel

DesignKind = Literal["nominal", "viscous", "augmented"]


@dataclass(frozen=True)
class DesignModel:
    """ẋ = f(x, u) as sympy expressions, with equilibrium f(0, 0) = 0."""

    f: tuple  # sympy expressions
    states: tuple  # sympy symbols
    inputs: tuple  # sympy symbols
    state_names: tuple[str, ...]
    kind: str
    smoothing: str  # label, e.g. "sigmoid(a=100)" or "exact"
    friction_model: str

    @property
    def n(self) -> int:
        return len(self.states)

    def linearize(self) -> tuple[np.ndarray, np.ndarray]:
        """A = ∂f/∂x, B = ∂f/∂u at the origin."""
        fm = sp.Matrix(self.f)
        zero = {s: 0 for s in (*self.states, *self.inputs)}
        A = np.array(fm.jacobian(self.states).subs(zero).evalf(), dtype=float)
        B = np.array(fm.jacobian(self.inputs).subs(zero).evalf(), dtype=float)
        return A, B

    def numeric(self):
        """f lambdified: ``fn(x, u)`` with x of shape (n,) and u of shape (m,)."""
        fn = sp.lambdify([self.states, self.inputs], list(self.f), modules=["numpy", "scipy"])
        return lambda x, u: np.asarray(fn(x, u), dtype=float)


def cartpole_design_model(
    params: CartPoleParams = CartPoleParams(),
    friction: FrictionParams | None = None,
    kind: DesignKind = "viscous",
    smoothing: Smoothing | None = None,
) -> DesignModel:
    """Symbolic cart-pole design model.

    Parameters
    ----------
    params : CartPoleParams
        Plant parameters the controller is designed for (nominal values).
    friction : FrictionParams or None
        The plant's friction model (None or model ``none`` means frictionless).
    kind : {"nominal", "viscous", "augmented"}
    smoothing : Smoothing
        For ``augmented``: how sign and |·| are smoothed. A hard nonlinearity left exact is an
        error (DesignError), because the model must be differentiable at the origin.
    """
    fr = friction if friction is not None else FrictionParams(model="none")
    p, th, v, om, u = sp.symbols("p theta v omega u", real=True)
    states = [p, th, v, om]
    names = ["p", "theta", "v", "omega"]
    sm = smoothing if smoothing is not None else Smoothing()
    extra = []
    label = "exact"
    law = fr.law
    if kind == "nominal" or law.frictionless:
        F = sp.Integer(0)
    elif kind == "viscous":
        F = fr.F_v * v
    elif kind == "augmented":
        # the plant's own model, its sign or |v| smoothed (DesignError if left exact), its state z a design state
        frs = replace(fr, smoothing=law.design_smoothing(sm))
        zs = [sp.Symbol(name, real=True) for name in law.states]
        z_arg = zs[0] if len(zs) == 1 else (tuple(zs) if zs else None)
        F = law.force(v, z_arg, frs, SYMPY)
        if zs:
            rate = law.rate(v, z_arg, frs, SYMPY)
            extra = [rate] if len(zs) == 1 else list(rate)
            states += zs
            names += list(law.states)
        label = frs.smoothing.label
    else:
        raise DesignError(f"unknown design model kind {kind!r}")
    pdd, thdd = cartpole_accel(th, om, u, F, params, SYMPY)
    f = (v, om, pdd, thdd, *extra)
    return DesignModel(
        f=tuple(f),
        states=tuple(states),
        inputs=(u,),
        state_names=tuple(names),
        kind=kind,
        smoothing=label,
        friction_model=fr.model,
    )


def example_lugre_augmented(eps: float = 1e-4) -> DesignModel:
    """The 5-state LuGre-augmented cart-pole with the default parameters (benchmarks, tests)."""
    return cartpole_design_model(
        CartPoleParams(), FrictionParams(model="lugre"), "augmented", Smoothing(abs="sqrt", eps=eps)
    )
