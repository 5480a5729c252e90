"""The ``ops`` namespaces and the smoothing of sign and |·|: what every friction law is written over.

A friction law takes an ``ops`` namespace (:data:`NUMPY` or :data:`SYMPY`) so the *same* expression
builds the float arrays the simulator integrates and the sympy expressions the controllers are designed
from and the batched engine is generated from (``tests/test_friction.py`` checks that the two agree).

Smooth approximations (docs/physics.md § Smooth approximations, seed equations 19–21):

* ``sigmoid(a)``:  sign(x) ≈ (1 − e^{−ax})/(1 + e^{−ax}) = tanh(a x / 2)     (sharper as a → ∞)
* ``dirac(a)``:    sign(x) ≈ erf(x / a), the integral of 2 δ_a, δ_a(x) = e^{−(x/a)²}/(a √π)
                   (sharper as a → 0)
* ``sqrt_abs(ε)``: |x| ≈ sqrt(x² + ε)                                          (exact as ε → 0)
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace
from typing import Literal

import numpy as np
import sympy as sp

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
    where=np.where,  # where(condition, a, b): a piecewise law (GMS's stick/slip elements)
    clip=np.clip,
    stack=lambda xs: np.stack(xs, axis=-1),  # the per-element values along the last axis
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
    where=lambda c, a, b: sp.Piecewise((a, c), (b, True)),
    clip=lambda x, lo, hi: sp.Min(sp.Max(x, lo), hi),
    stack=list,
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


__all__ = ["NUMPY", "SYMPY", "Smoothing", "EXACT", "SignApprox", "AbsApprox", "smooth_sign", "smooth_abs",
           "dirac_delta"]
