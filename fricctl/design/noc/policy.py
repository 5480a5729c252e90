r"""The designed controller: homogeneous terms of u and V and their evaluation.

:math:`u(x) = Kx + u^{(2)}(x) + \dots + u^{(N)}(x)`, :math:`V(x) = x^TPx + V^{(3)}(x) + \dots + V^{(N+1)}(x)`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import sympy as sp

from fricctl.design.noc.basis import Basis

__all__ = ["HomogeneousTerm", "DesignTiming", "NOCPolicy"]


@dataclass(frozen=True)
class HomogeneousTerm:
    """One homogeneous degree: ``sum_r coeffs[r] * prod_i x_i**exponents[r, i]``."""

    degree: int
    exponents: np.ndarray  # (n_monomials, n) int
    coeffs: np.ndarray  # (n_monomials,) for V, (n_monomials, m) for u


@dataclass(frozen=True)
class DesignTiming:
    """Wall-clock seconds of a design: Taylor expansion, HJB recursion, total."""

    expansion: float
    recursion: float
    total: float

    def __float__(self) -> float:
        return float(self.total)


@dataclass(frozen=True, eq=False)
class NOCPolicy:
    r"""Power-series optimal feedback :math:`u(x) = Kx + u^{(2)}(x) + \dots + u^{(N)}(x)`.

    Attributes
    ----------
    order : int
        N: u up to degree N, V up to degree N+1.
    A, B : ndarray
        Linearisation :math:`\partial f/\partial x`, :math:`\partial f/\partial u` at 0.
    Q, R : ndarray
        Cost weights.
    P : ndarray
        Riccati solution, :math:`V^{(2)} = x^T P x`.
    K : ndarray
        :math:`K = -R^{-1}B^T P` (u = K x).
    u_terms : dict[int, HomogeneousTerm]
        Degrees 1..N of u; ``coeffs`` shape (n_monomials, m).
    V_terms : dict[int, HomogeneousTerm]
        Degrees 2..N+1 of V; ``coeffs`` shape (n_monomials,).
    design_time : DesignTiming
        ``expansion`` (Taylor series of f), ``recursion`` (Riccati + degrees 3..N+1) and
        ``total`` seconds (``float(design_time)`` is the total).
    closed_loop_eigenvalues : ndarray
        Eigenvalues of A + BK.
    solve_info : dict[int, tuple[str, float]]
        Per degree of V (3..N+1): the solver used and the relative residual
        :math:`\max|\mathcal L_d(w) - r| / \max|r|` of its linear solve.
    """

    order: int
    A: np.ndarray
    B: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    P: np.ndarray
    K: np.ndarray
    u_terms: dict
    V_terms: dict
    design_time: DesignTiming
    closed_loop_eigenvalues: np.ndarray
    solve_info: dict = field(default_factory=dict, repr=False)
    states: tuple = field(default=(), repr=False)
    inputs: tuple = field(default=(), repr=False)
    f: tuple = field(default=(), repr=False)

    @property
    def n(self) -> int:
        return self.A.shape[0]

    @property
    def m(self) -> int:
        return self.B.shape[1]

    # -- stacked coefficient tables ------------------------------------------------------------
    @functools.cached_property
    def _basis(self) -> Basis:
        D = max(max(self.u_terms), max(self.V_terms))
        return Basis(self.n, D)

    def _dense(self, terms, width):
        b = self._basis
        out = np.zeros((b.M, width))
        for t in terms.values():
            out[b.index_of_keys(t.exponents @ b.weights)] = np.asarray(t.coeffs).reshape(-1, width)
        return out

    @functools.cached_property
    def _u_table(self):
        """u coefficients on the full basis (M, m) and the highest degree."""
        return self._dense(self.u_terms, self.m), max(self.u_terms)

    @functools.cached_property
    def _V_table(self):
        return self._dense(self.V_terms, 1)[:, 0], max(self.V_terms)

    @functools.cached_property
    def _grad_table(self):
        """Gradient of V as polynomials on the basis: coeffs (M, n)."""
        b = self._basis
        V, dV = self._V_table
        return np.array([b.diff(V, i) for i in range(self.n)]).T, dV - 1

    @functools.cached_property
    def _f_numeric(self) -> Callable:
        if not self.f:
            raise ValueError("this policy carries no symbolic f (loaded from arrays?)")
        fn = sp.lambdify((*self.states, *self.inputs), list(self.f), modules=["scipy", "numpy"])

        def fnum(x, u):
            args = [x[..., i] for i in range(self.n)] + [u[..., j] for j in range(self.m)]
            shape = x.shape[:-1]
            return np.stack([np.broadcast_to(np.asarray(v, float), shape) for v in fn(*args)], -1)

        return fnum

    # -- evaluation ----------------------------------------------------------------------------
    def _poly(self, x, table):
        c, d = table
        x = np.asarray(x, dtype=float)
        if x.shape[-1:] != (self.n,):
            raise ValueError(f"x must have shape (..., {self.n}), got {x.shape}")
        X = self._basis.evaluate_monomials(x, d)
        return X @ c[: X.shape[-1]]

    def __call__(self, x) -> np.ndarray:
        """u(x) for x of shape (..., n); returns shape (..., m)."""
        return self._poly(x, self._u_table)

    def value(self, x) -> np.ndarray:
        """Truncated value V(x) = xᵀPx + V⁽³⁾ + … + V⁽ᴺ⁺¹⁾, x of shape (..., n) → (...)."""
        return self._poly(x, self._V_table)

    def value_gradient(self, x) -> np.ndarray:
        """∂V/∂x of the truncated V, shape (..., n)."""
        return self._poly(x, self._grad_table)

    def hjb_residual(self, x) -> np.ndarray:
        r"""HJB residual :math:`V_x f(x, u(x)) + x^TQx + u^TRu` with the full nonlinear f.

        V and u are the truncated series; the residual is :math:`O(|x|^{N+2})`.
        """
        x = np.asarray(x, dtype=float)
        u = self(x)
        fx = self._f_numeric(x, u)
        Vx = self.value_gradient(x)
        return (
            np.einsum("...i,...i->...", Vx, fx)
            + np.einsum("...i,ij,...j->...", x, self.Q, x)
            + np.einsum("...i,ij,...j->...", u, self.R, u)
        )

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Plain numpy arrays for storage (HDF5 datasets), keys like ``"u/3/coeffs"``."""
        out = {
            "order": np.array(self.order),
            "A": self.A, "B": self.B, "Q": self.Q, "R": self.R, "P": self.P, "K": self.K,
            "closed_loop_eigenvalues": self.closed_loop_eigenvalues,
            "design_time": np.array(
                [self.design_time.expansion, self.design_time.recursion, self.design_time.total]
            ),
        }
        for name, terms in (("u", self.u_terms), ("V", self.V_terms)):
            for d, t in terms.items():
                out[f"{name}/{d}/exponents"] = t.exponents
                out[f"{name}/{d}/coeffs"] = t.coeffs
        return out

    @classmethod
    def from_arrays(cls, arrays: dict) -> "NOCPolicy":
        """Rebuild a policy from :meth:`to_arrays` output (without symbolic f)."""
        order = int(np.asarray(arrays["order"]))
        terms = {"u": {}, "V": {}}
        for key in arrays:
            parts = key.split("/")
            if len(parts) == 3 and parts[2] == "coeffs":
                d = int(parts[1])
                terms[parts[0]][d] = HomogeneousTerm(
                    d, np.asarray(arrays[f"{parts[0]}/{d}/exponents"]), np.asarray(arrays[key])
                )
        dt = np.asarray(arrays.get("design_time", [np.nan] * 3), dtype=float)
        return cls(
            order=order,
            **{k: np.asarray(arrays[k], float) for k in ("A", "B", "Q", "R", "P", "K")},
            u_terms=dict(sorted(terms["u"].items())),
            V_terms=dict(sorted(terms["V"].items())),
            design_time=DesignTiming(*dt),
            closed_loop_eigenvalues=np.asarray(arrays["closed_loop_eigenvalues"]),
        )
