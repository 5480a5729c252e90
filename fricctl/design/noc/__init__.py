r"""Nonlinear optimal control by Al'brekht's power-series solution of the HJB equation.

Problem
-------
For the system :math:`\dot x = f(x, u)`, :math:`f(0, 0) = 0`, and the cost

.. math:: J = \int_0^\infty x^T Q x + u^T R u \, dt,

the optimal value :math:`V(x)` and feedback :math:`u^*(x)` satisfy the Hamilton-Jacobi-Bellman
equation

.. math::

    0 = \min_u H(x, u), \qquad H(x, u) = V_x(x) f(x, u) + x^T Q x + u^T R u,

    0 = \partial H / \partial u = V_x f_u(x, u^*) + 2 u^{*T} R .

For an input-affine system :math:`f = a(x) + g(x) u` this gives
:math:`u^* = -\tfrac12 R^{-1} g(x)^T V_x^T`.

Power series (Al'brekht 1961, Lukes 1969, Garrard 1969/1977)
-----------------------------------------------------------
Write :math:`f(x,u) = Ax + Bu + f^{(2)} + f^{(3)} + \dots`,
:math:`V = x^T P x + V^{(3)} + V^{(4)} + \dots` and
:math:`u^* = Kx + u^{(2)} + u^{(3)} + \dots` (superscript = homogeneous degree).

* Degree 2 of HJB is the algebraic Riccati equation
  :math:`A^T P + P A - P B R^{-1} B^T P + Q = 0`, :math:`K = -R^{-1} B^T P`
  (sign convention ``u = K x``).
* For :math:`k = 2, \dots, N`: with the known lower-order truncations
  :math:`V^{[k]} = \sum_{j=2}^{k} V^{(j)}` and :math:`u^{[k-1]} = \sum_{j=1}^{k-1} u^{(j)}`,

  .. math::

      V^{(k+1)}_x (A + BK) x = -\Big[ V^{[k]}_x\, f\big(x, u^{[k-1]}(x)\big)
          + x^T Q x + u^{[k-1]T} R\, u^{[k-1]} \Big]_{k+1}

  where :math:`[\cdot]_{d}` is the homogeneous part of degree :math:`d`. The terms containing
  :math:`u^{(k)}` at degree :math:`k+1` are :math:`2x^T(PB + K^T R)u^{(k)} = 0` and cancel because
  :math:`K` is optimal, which is why :math:`u^{(k)}` is not needed. The linear map
  :math:`\mathcal L_d(W) = W_x (A+BK) x` on homogeneous polynomials of degree :math:`d` has the
  eigenvalues :math:`\sum_i \alpha_i \lambda_i` (:math:`|\alpha| = d`, :math:`\lambda_i` the
  closed-loop eigenvalues), so it is invertible when :math:`A+BK` is Hurwitz.
* Then, from the degree-:math:`k` part of :math:`\partial H/\partial u = 0`,

  .. math::

      u^{(k)} = -\tfrac12 R^{-1} \Big[ f_u\big(x, u^{[k-1]}(x)\big)^T\, V^{[k+1]T}_x \Big]_k ,

  which for an input-affine system is :math:`-\tfrac12 R^{-1}[g(x)^T V_x^T]_k`.

Order :math:`N` means :math:`u` up to degree :math:`N` and :math:`V` up to degree :math:`N+1`.
Systems that are not input-affine are supported by the same recursion (it is the Taylor series
of the stationarity condition, valid near the origin since :math:`R \succ 0`).

Numerics
--------
* Homogeneous polynomials live in the symmetric monomial basis (exponent tuples of total
  degree :math:`d`, graded lexicographic order), :math:`\binom{n+d-1}{d}` coefficients per degree,
  not the Kronecker space :math:`n^d`.
* The Taylor expansion of ``f`` is computed by evaluating the sympy expression tree over a
  numeric truncated-power-series algebra (add, multiply, compose with univariate series of
  exp, sin, cos, log, powers, tanh, erf, atan, ...): exact to float precision and fast.
* Each :math:`\mathcal L_d` is assembled as a sparse matrix on the monomial basis (at most
  :math:`n^2` entries per column). Small degrees are solved by a sparse LU
  (``scipy.sparse.linalg.splu``). Large ones (fill-in makes the LU nearly dense) use the
  complex Schur form :math:`A+BK = Z T Z^H`: in :math:`y = Z^H x` the operator is lower
  triangular in the sorted-multi-index order (diagonal :math:`\sum_i \alpha_i T_{ii}`), so
  it is solved by substitution; the basis change :math:`p(x) \mapsto p(Zy)` is applied as a
  product of elementary shears from an LU factorisation of Z, never as a dense matrix.
"""

from __future__ import annotations

import functools
import itertools
import math
import time
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sps
import scipy.sparse.linalg as spla
import sympy as sp

__all__ = ["design", "NOCPolicy", "HomogeneousTerm", "DesignTiming", "taylor_expand"]


# ---------------------------------------------------------------------------------------------
# Truncated multivariate polynomial algebra on the graded monomial basis
# ---------------------------------------------------------------------------------------------


class _Basis:
    """All monomials of total degree ``<= D`` in ``nv`` variables, graded order.

    A polynomial is a float vector ``p`` of length ``M``; ``p[i]`` is the coefficient of
    ``x**exps[i]``. Degree ``d`` occupies ``p[off[d]:off[d+1]]``. Exponent vectors are encoded
    as integers ``key = sum_i e_i (D+1)**i`` which are additive under multiplication, so
    products are located by ``searchsorted`` on the sorted keys.
    """

    def __init__(self, nv: int, D: int):
        self.nv, self.D = int(nv), int(D)
        base = self.D + 1
        if self.nv * math.log2(base) > 62:
            raise ValueError(f"monomial keys overflow int64 for {nv} variables at degree {D}")
        blocks, offs = [], [0]
        for d in range(self.D + 1):
            combos = np.array(
                list(itertools.combinations_with_replacement(range(self.nv), d)), dtype=np.intp
            ).reshape(-1, d) if d else np.zeros((1, 0), dtype=np.intp)
            e = np.zeros((combos.shape[0], self.nv), dtype=np.int64)
            if d:
                rows = np.repeat(np.arange(combos.shape[0]), d)
                np.add.at(e, (rows, combos.ravel()), 1)
            blocks.append(e)
            offs.append(offs[-1] + e.shape[0])
        self.exps = np.vstack(blocks) if blocks else np.zeros((1, self.nv), np.int64)
        self.off = np.array(offs)
        self.M = int(self.off[-1])
        self.deg = self.exps.sum(axis=1)
        self.weights = base ** np.arange(self.nv, dtype=np.int64)
        self.keys = self.exps @ self.weights
        self._sorter = np.argsort(self.keys, kind="stable")
        self._sorted = self.keys[self._sorter]
        self._pairs = None
        self._grad = {}

    # -- indexing ------------------------------------------------------------------------------
    def index_of_keys(self, keys: np.ndarray) -> np.ndarray:
        pos = np.searchsorted(self._sorted, keys)
        return self._sorter[pos]

    def index(self, exps) -> int:
        return int(self.index_of_keys(np.asarray([np.asarray(exps) @ self.weights]))[0])

    def block(self, d: int) -> slice:
        return slice(int(self.off[d]), int(self.off[d + 1]))

    def zeros(self, *lead) -> np.ndarray:
        return np.zeros((*lead, self.M))

    def const(self, c: float) -> np.ndarray:
        p = self.zeros()
        p[0] = c
        return p

    def var(self, i: int) -> np.ndarray:
        p = self.zeros()
        p[1 + i] = 1.0  # degree-1 block is x_0, x_1, ... in order
        return p

    # -- multiplication ------------------------------------------------------------------------
    def _pair_table(self):
        if self._pairs is None:
            I, J, cuts = [], [], [0]
            for s in range(self.D + 1):
                for da in range(s + 1):
                    a = np.arange(self.off[da], self.off[da + 1])
                    b = np.arange(self.off[s - da], self.off[s - da + 1])
                    I.append(np.repeat(a, b.size))
                    J.append(np.tile(b, a.size))
                cuts.append(cuts[-1] + sum(x.size for x in I[len(I) - s - 1 :]))
            I = np.concatenate(I).astype(np.int32)
            J = np.concatenate(J).astype(np.int32)
            T = self.index_of_keys(self.keys[I] + self.keys[J]).astype(np.int32)
            self._pairs = (I, J, T, np.array(cuts))
        return self._pairs

    def mul(self, a: np.ndarray, b: np.ndarray, lo: int = 0, hi: int | None = None) -> np.ndarray:
        """Product truncated to the degrees ``lo..hi``."""
        hi = self.D if hi is None else min(hi, self.D)
        out = self.zeros()
        if hi < lo:
            return out
        na = np.flatnonzero(a)
        nb = np.flatnonzero(b)
        if na.size == 0 or nb.size == 0:
            return out
        if na.size * nb.size <= 4096:
            da, db = self.deg[na], self.deg[nb]
            s = da[:, None] + db[None, :]
            ok = (s >= lo) & (s <= hi)
            ia, ib = np.nonzero(ok)
            if ia.size == 0:
                return out
            t = self.index_of_keys(self.keys[na[ia]] + self.keys[nb[ib]])
            np.add.at(out, t, a[na[ia]] * b[nb[ib]])
            return out
        I, J, T, cuts = self._pair_table()
        sl = slice(int(cuts[lo]), int(cuts[hi + 1]))
        I, J, T = I[sl], J[sl], T[sl]
        out += np.bincount(T, weights=a[I] * b[J], minlength=self.M)
        return out

    def compose_univariate(self, h: np.ndarray, p: np.ndarray) -> np.ndarray:
        """``sum_k h[k] (p - p(0))**k`` (Horner), i.e. ``phi(p)`` for ``h = Taylor(phi, p(0))``."""
        q = p.copy()
        q[0] = 0.0
        K = min(len(h) - 1, self.D)
        r = self.const(h[K])
        for k in range(K - 1, -1, -1):
            r = self.mul(r, q)
            r[0] += h[k]
        return r

    def power(self, p: np.ndarray, n: int) -> np.ndarray:
        result, base = self.const(1.0), p
        while n:
            if n & 1:
                result = self.mul(result, base)
            n >>= 1
            if n:
                base = self.mul(base, base)
        return result

    # -- evaluation ----------------------------------------------------------------------------
    def _eval_plan(self):
        if "plan" not in self._grad:
            parent = np.zeros(self.M, dtype=np.intp)
            var = np.zeros(self.M, dtype=np.intp)
            if self.M > 1:
                e = self.exps[1:]
                # the last variable with a positive exponent
                last = self.nv - 1 - np.argmax(e[:, ::-1] > 0, axis=1)
                var[1:] = last
                parent[1:] = self.index_of_keys(self.keys[1:] - self.weights[last])
            self._grad["plan"] = (parent, var)
        return self._grad["plan"]

    def evaluate_monomials(self, x: np.ndarray, dmax: int | None = None) -> np.ndarray:
        """All monomials of degree <= dmax at points x (..., nv) → (..., M_dmax).

        Degree by degree: each monomial is its parent (one exponent less) times one variable.
        """
        dmax = self.D if dmax is None else dmax
        parent, var = self._eval_plan()
        x = np.asarray(x)
        x = x.astype(complex if np.iscomplexobj(x) else float, copy=False)
        flat = x.reshape(-1, self.nv).T  # (nv, B): monomial rows contiguous for the gathers
        Md = int(self.off[dmax + 1])
        out = np.empty((Md, flat.shape[1]), dtype=flat.dtype)
        out[0] = 1.0
        for d in range(1, dmax + 1):
            sl = self.block(d)
            out[sl] = out[parent[sl]] * flat[var[sl]]
        out = out.T
        return out.reshape(x.shape[:-1] + (Md,))

    # -- differentiation -----------------------------------------------------------------------
    def _grad_map(self, i: int):
        if i not in self._grad:
            src = np.flatnonzero(self.exps[:, i] > 0)
            dst = self.index_of_keys(self.keys[src] - self.weights[i])
            self._grad[i] = (src, dst, self.exps[src, i].astype(float))
        return self._grad[i]

    def diff(self, p: np.ndarray, i: int) -> np.ndarray:
        src, dst, fac = self._grad_map(i)
        out = np.zeros(self.M, dtype=p.dtype)
        out[dst] = p[src] * fac
        return out


# ---------------------------------------------------------------------------------------------
# Univariate Taylor coefficients phi^(k)(c)/k!, k = 0..D
# ---------------------------------------------------------------------------------------------


def _smul(a, b):
    return np.convolve(a, b)[: len(a)]


def _sint(a, c0):
    """Antiderivative series with constant c0."""
    out = np.empty_like(a)
    out[0] = c0
    out[1:] = a[:-1] / np.arange(1, len(a))
    return out


def _scompose(h, p):
    q = p.copy()
    q[0] = 0.0
    r = np.zeros_like(p)
    r[0] = h[-1]
    for k in range(len(h) - 2, -1, -1):
        r = _smul(r, q)
        r[0] += h[k]
    return r


def _u_exp(c, D):
    return math.exp(c) / np.array([math.factorial(k) for k in range(D + 1)], dtype=float)


def _u_sincos(c, D, cos=False):
    s, co = math.sin(c), math.cos(c)
    cyc = [co, -s, -co, s] if cos else [s, co, -s, -co]
    return np.array([cyc[k % 4] / math.factorial(k) for k in range(D + 1)])


def _u_pow(a, c, D):
    if c == 0.0:
        raise ValueError(f"power {a} of a series vanishing at the origin is not analytic there")
    if c < 0 and float(a) != int(a):
        raise ValueError(f"non-integer power {a} of a negative value is not real")
    out = np.empty(D + 1)
    b = 1.0
    for k in range(D + 1):
        out[k] = b * c ** (a - k)
        b *= (a - k) / (k + 1)
    return out


def _u_log(c, D):
    if c <= 0:
        raise ValueError("log of a non-positive value at the origin")
    out = np.empty(D + 1)
    out[0] = math.log(c)
    k = np.arange(1, D + 1)
    out[1:] = (-1.0) ** (k + 1) / (k * c**k)
    return out


def _y(c, D):
    y = np.zeros(D + 1)
    y[0] = c
    if D >= 1:
        y[1] = 1.0
    return y


def _u_tanh(c, D):
    # tanh' = 1 - tanh^2 : (k+1) T_{k+1} = [1 - T^2]_k
    T = np.zeros(D + 1)
    T[0] = math.tanh(c)
    for k in range(D):
        sq = np.dot(T[: k + 1], T[k::-1])
        T[k + 1] = ((1.0 if k == 0 else 0.0) - sq) / (k + 1)
    return T


def _u_tan(c, D):
    T = np.zeros(D + 1)
    T[0] = math.tan(c)
    for k in range(D):
        sq = np.dot(T[: k + 1], T[k::-1])
        T[k + 1] = ((1.0 if k == 0 else 0.0) + sq) / (k + 1)
    return T


def _u_erf(c, D):
    y = _y(c, D)
    d = (2.0 / math.sqrt(math.pi)) * _scompose(_u_exp(-c * c, D), -_smul(y, y))
    return _sint(d, math.erf(c))


def _deriv_integral(value, inner_pow, sign):
    """phi with phi' = (1 + sign*y^2)^inner_pow."""

    def fn(c, D):
        y = _y(c, D)
        base = sign * _smul(y, y)
        base[0] += 1.0
        d = _scompose(_u_pow(inner_pow, base[0], D), base)
        return _sint(d, value(c))

    return fn


def _u_sinh(c, D):
    return 0.5 * (_u_exp(c, D) - _scompose(_u_exp(-c, D), -_y(c, D)))


def _u_cosh(c, D):
    return 0.5 * (_u_exp(c, D) + _scompose(_u_exp(-c, D), -_y(c, D)))


_UNIVARIATE: dict = {
    sp.exp: _u_exp,
    sp.sin: lambda c, D: _u_sincos(c, D, False),
    sp.cos: lambda c, D: _u_sincos(c, D, True),
    sp.log: _u_log,
    sp.tanh: _u_tanh,
    sp.tan: _u_tan,
    sp.sinh: _u_sinh,
    sp.cosh: _u_cosh,
    sp.erf: _u_erf,
    sp.erfc: lambda c, D: np.r_[1.0, np.zeros(D)] - _u_erf(c, D),
    sp.atan: _deriv_integral(math.atan, -1.0, +1.0),
    sp.asinh: _deriv_integral(math.asinh, -0.5, +1.0),
    sp.asin: _deriv_integral(math.asin, -0.5, -1.0),
    sp.acos: lambda c, D: np.r_[math.pi / 2, np.zeros(D)] - _deriv_integral(math.asin, -0.5, -1.0)(c, D),
    sp.atanh: _deriv_integral(math.atanh, -1.0, -1.0),
}

_NONSMOOTH = (sp.sign, sp.Heaviside, sp.floor, sp.ceiling, sp.Max, sp.Min, sp.Piecewise, sp.DiracDelta)


def _generic_univariate(func, c, D):
    """Fallback: Taylor coefficients of a one-argument sympy function by differentiation."""
    y = sp.Dummy("y")
    e = func(y)
    out = np.empty(D + 1)
    for k in range(D + 1):
        val = complex(sp.N(e.subs(y, c)))
        if abs(val.imag) > 1e-12 * max(1.0, abs(val.real)):
            raise ValueError(f"{func} is not real-analytic at {c}")
        out[k] = val.real / math.factorial(k)
        e = sp.diff(e, y)
    return out


class _SeriesEvaluator:
    """Evaluate sympy expressions over the truncated polynomial algebra ``basis``."""

    def __init__(self, basis: _Basis, variables: Sequence[sp.Symbol]):
        self.b = basis
        self.vars = {s: i for i, s in enumerate(variables)}
        self.memo: dict = {}

    def __call__(self, expr) -> np.ndarray:
        expr = sp.sympify(expr)
        hit = self.memo.get(expr)
        if hit is not None:
            return hit
        res = self._eval(expr)
        self.memo[expr] = res
        return res

    def _eval(self, e) -> np.ndarray:
        b = self.b
        if e.is_Symbol:
            if e not in self.vars:
                raise ValueError(f"free symbol {e} is neither a state nor an input")
            return b.var(self.vars[e])
        if e.is_number:
            val = complex(sp.N(e))
            if val.imag != 0:
                raise ValueError(f"complex constant {e} in f")
            return b.const(val.real)
        if e.is_Add:
            out = b.zeros()
            for a in e.args:
                out = out + self(a)
            return out
        if e.is_Mul:
            coeff, rest = e.as_coeff_mul()
            out = None
            for a in rest:
                out = self(a) if out is None else b.mul(out, self(a))
            return float(coeff) * (out if out is not None else b.const(1.0))
        if e.is_Pow:
            base, ex = e.args
            if ex.is_number:
                exf = float(ex)
                pb = self(base)
                if ex.is_Integer and int(ex) >= 0:
                    return b.power(pb, int(ex))
                return b.compose_univariate(_u_pow(exf, float(pb[0]), b.D), pb)
            # base ** g(x) = exp(g log base)
            return self(sp.exp(ex * sp.log(base)))
        if isinstance(e, sp.Abs):
            p = self(e.args[0])
            if p[0] == 0:
                raise ValueError("|.| of an expression vanishing at the origin is not differentiable")
            return np.sign(p[0]) * p
        if isinstance(e, _NONSMOOTH):
            raise ValueError(f"{e.func.__name__} in f is not differentiable at the origin; smooth it first")
        if isinstance(e, sp.Function) and len(e.args) == 1:
            p = self(e.args[0])
            gen = _UNIVARIATE.get(e.func)
            c = float(p[0])
            h = gen(c, b.D) if gen is not None else _generic_univariate(e.func, c, b.D)
            return b.compose_univariate(h, p)
        raise ValueError(f"cannot expand {e.func.__name__} in a power series")


def taylor_expand(exprs, variables, degree: int):
    """Taylor coefficients of sympy expressions at the origin up to total ``degree``.

    Returns ``(exponents, coeffs)`` with ``exponents`` of shape (M, len(variables)) in graded
    order and ``coeffs`` of shape (len(exprs), M).
    """
    basis = _Basis(len(variables), degree)
    ev = _SeriesEvaluator(basis, variables)
    return basis.exps.copy(), np.array([ev(e) for e in exprs])


# ---------------------------------------------------------------------------------------------
# Linear operator L_d(W) = W_x A_cl x on homogeneous polynomials of degree d
# ---------------------------------------------------------------------------------------------


def _lyapunov_operator(basis: _Basis, Acl: np.ndarray, d: int) -> sps.csc_matrix:
    r"""Sparse matrix of :math:`W \mapsto W_x A_{cl} x` on the degree-``d`` monomial block.

    Column of :math:`x^\alpha`: :math:`\sum_{i,j} \alpha_i (A_{cl})_{ij} x^{\alpha - e_i + e_j}`.
    """
    sl = basis.block(d)
    E = basis.exps[sl]
    keys = basis.keys[sl]
    Nd = E.shape[0]
    col, i, j = np.nonzero((E[:, :, None] > 0) & (Acl[None, :, :] != 0))
    vals = E[col, i] * Acl[i, j]
    rows = basis.index_of_keys(keys[col] - basis.weights[i] + basis.weights[j]) - sl.start
    return sps.csc_matrix((vals, (rows, col)), shape=(Nd, Nd))


def _mulvar_map(basis: _Basis, j: int):
    key = ("mulvar", j)
    if key not in basis._grad:
        src = np.flatnonzero(basis.deg < basis.D)
        dst = basis.index_of_keys(basis.keys[src] + basis.weights[j])
        basis._grad[key] = (src, dst)
    return basis._grad[key]


class _LinearSubstitution:
    r"""The map :math:`p(x) \mapsto p(My)` on the monomial basis, degree by degree.

    :math:`M = P L D \tilde U` (LU with partial pivoting, :math:`\tilde U` unit upper). A
    permutation and a diagonal scaling are re-indexings; :math:`L` and :math:`\tilde U` are
    products of elementary factors :math:`G = I + g e_j^T`, and
    :math:`p(z + z_j g) = \sum_k z_j^k (g \cdot \nabla)^k p / k!` costs :math:`O(d\,n\,N)`.
    The whole substitution is :math:`O(n^2 d N)` for N monomials: no dense N x N matrix.
    """

    def __init__(self, basis: _Basis, M: np.ndarray):
        self.b = basis
        n = M.shape[0]
        P, L, U = sla.lu(M)
        perm = P.argmax(axis=1)  # (P z)_i = z_perm[i]
        self.perm_idx = basis.index_of_keys(basis.exps @ basis.weights[perm])
        dvec = np.diag(U).copy()
        Ut = U / dvec[:, None]
        self.lower = [(j, L[:, j] * (np.arange(n) > j)) for j in range(n - 1)]
        self.scale = np.prod(dvec[None, :] ** basis.exps, axis=1)
        self.upper = [(j, Ut[:, j] * (np.arange(n) < j)) for j in range(n - 1, 0, -1)]

    def _shear(self, p, j, g):
        b = self.b
        terms = [p]
        T = p
        for k in range(1, b.D + 1):
            nz = np.flatnonzero(g)
            acc = np.zeros_like(p)
            for i in nz:
                src, dst, fac = b._grad_map(i)
                acc[dst] += g[i] * fac * T[src]
            T = acc / k
            if not np.any(T):
                break
            terms.append(T)
        src, dst = _mulvar_map(b, j)
        q = terms[-1]
        for T in terms[-2::-1]:
            nq = np.zeros_like(p)
            nq[dst] = q[src]
            q = nq + T
        return q

    def __call__(self, p: np.ndarray) -> np.ndarray:
        q = np.zeros(self.b.M, dtype=complex)
        q[self.perm_idx] = p  # p(Pz)
        for j, g in self.lower:
            q = self._shear(q, j, g)
        q = q * self.scale
        for j, g in self.upper:
            q = self._shear(q, j, g)
        return q


class _SchurSolver:
    r"""Solve :math:`W_x A_{cl} x = r` with :math:`A_{cl} = Z T Z^H` (complex Schur).

    In :math:`y = Z^H x` the equation is :math:`\tilde W_y T y = \tilde r(y)` with
    :math:`\tilde r(y) = r(Zy)`; since T is upper triangular the operator maps
    :math:`y^\alpha` to itself (eigenvalue :math:`\sum_i \alpha_i T_{ii}`) and to monomials
    with exponent moved to a later variable, which are later in the sorted-multi-index
    order: the matrix is lower triangular and solved by substitution.
    """

    def __init__(self, basis: _Basis, Acl: np.ndarray):
        self.b = basis
        T, Z = sla.schur(Acl.astype(complex), output="complex")
        self.T = T
        self.to_y = _LinearSubstitution(basis, Z)  # r(x) -> r(Zy)
        self.to_x = _LinearSubstitution(basis, Z.conj().T)  # W~(y) -> W~(Z^H x)

    def solve(self, d: int, rhs: np.ndarray) -> np.ndarray:
        b = self.b
        sl = b.block(d)
        full = np.zeros(b.M, dtype=complex)
        full[sl] = rhs
        ry = self.to_y(full)[sl]
        Lt = _lyapunov_operator(b, self.T, d).tocsr()
        wy = spla.spsolve_triangular(Lt, ry, lower=True)
        full[:] = 0
        full[sl] = wy
        w = self.to_x(full)[sl]
        return w.real


_AUTO_SPLU_MAX = 800  # monomials per degree below which sparse LU is used by "auto"


def _solve_degree(basis: _Basis, Acl: np.ndarray, d: int, rhs: np.ndarray, solver,
                  schur: "_SchurSolver | None" = None, info: dict | None = None) -> np.ndarray:
    r"""Solve :math:`\mathcal L_d(w) = rhs`; the residual is checked on the sparse operator
    and up to two steps of iterative refinement are taken if it is above 1e-12 (relative)."""
    if solver == "auto":
        solver = "splu" if rhs.size <= _AUTO_SPLU_MAX else "schur"
    L = _lyapunov_operator(basis, Acl, d)
    if solver == "splu":
        solve = spla.splu(L).solve
    elif solver == "schur":
        S = schur or _SchurSolver(basis, Acl)
        solve = lambda r: S.solve(d, r)  # noqa: E731
    elif solver == "dense":
        solve = functools.partial(np.linalg.solve, L.toarray())
    else:
        raise ValueError(f"unknown solver {solver!r} (use 'auto', 'splu', 'schur' or 'dense')")
    w = solve(rhs)
    scale = max(np.abs(rhs).max(), 1e-300)
    res = np.abs(L @ w - rhs).max() / scale
    for _ in range(2):
        if res <= 1e-12:
            break
        w2 = w - solve(L @ w - rhs)
        res2 = np.abs(L @ w2 - rhs).max() / scale
        if res2 >= res:
            break
        w, res = w2, res2
    if info is not None:
        info[d] = (solver, float(res))
    return w


# ---------------------------------------------------------------------------------------------
# Result
# ---------------------------------------------------------------------------------------------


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


def _monomials(x: np.ndarray, exps: np.ndarray) -> np.ndarray:
    """Evaluate monomials ``x**exps`` for x of shape (..., n) → (..., n_monomials)."""
    x = np.asarray(x)
    x = x.astype(complex if np.iscomplexobj(x) else float, copy=False)
    maxp = int(exps.max()) if exps.size else 0
    pw = x[..., :, None] ** np.arange(maxp + 1)  # (..., n, maxp+1)
    n = exps.shape[1]
    out = np.ones(x.shape[:-1] + (exps.shape[0],), dtype=x.dtype)
    for i in range(n):
        out = out * pw[..., i, exps[:, i]]
    return out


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
    def _basis(self) -> _Basis:
        D = max(max(self.u_terms), max(self.V_terms))
        return _Basis(self.n, D)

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


# ---------------------------------------------------------------------------------------------
# Design
# ---------------------------------------------------------------------------------------------


def _as_matrix(W, k: int, name: str) -> np.ndarray:
    W = np.atleast_2d(np.asarray(W, dtype=float))
    if W.shape == (1, 1) and k > 1:
        raise ValueError(f"{name} must be {k}x{k}, got a scalar")
    if W.shape != (k, k):
        raise ValueError(f"{name} must be {k}x{k}, got shape {W.shape}")
    if not np.all(np.isfinite(W)):
        raise ValueError(f"{name} has non-finite entries")
    if not np.allclose(W, W.T, rtol=1e-12, atol=1e-12 * (1 + np.abs(W).max())):
        raise ValueError(f"{name} must be symmetric")
    return 0.5 * (W + W.T)


def _check_stabilisable(A, B):
    n = A.shape[0]
    tol = 1e-9 * max(1.0, np.abs(A).max(), np.abs(B).max())
    for lam in np.linalg.eigvals(A):
        if lam.real >= -tol:
            M = np.hstack([A - lam * np.eye(n), B])
            if np.linalg.matrix_rank(M, tol=1e-8 * max(1.0, np.abs(M).max())) < n:
                raise ValueError(f"(A, B) is not stabilisable: mode {lam:.4g} is uncontrollable")


def design(
    f,
    states,
    inputs,
    Q,
    R,
    order: int,
    *,
    solver: str = "auto",
) -> NOCPolicy:
    r"""Al'brekht power-series nonlinear optimal controller.

    Solves the HJB equation of :math:`\dot x = f(x,u)`,
    :math:`J = \int_0^\infty x^TQx + u^TRu\,dt` degree by degree (see the module docstring):

    .. math::

        V^{(k+1)}_x (A+BK)x = -\big[V^{[k]}_x f(x, u^{[k-1]}) + x^TQx + u^{[k-1]T}Ru^{[k-1]}\big]_{k+1},

        u^{(k)} = -\tfrac12 R^{-1}\big[f_u(x, u^{[k-1]})^T V^{[k+1]T}_x\big]_k,

    for k = 2..N, starting from the LQR :math:`V^{(2)} = x^TPx`, :math:`u^{(1)} = Kx`,
    :math:`K = -R^{-1}B^TP`.

    Parameters
    ----------
    f : sequence of sympy expressions
        :math:`\dot x = f(x, u)`, analytic at the origin, with :math:`f(0, 0) = 0`.
    states, inputs : sequence of sympy symbols
        x (length n) and u (length m).
    Q : array_like (n, n)
        State weight, symmetric positive semi-definite.
    R : array_like (m, m)
        Input weight, symmetric positive definite.
    order : int
        N >= 1: u up to degree N, V up to degree N + 1. ``order=1`` is the LQR.
    solver : {"auto", "splu", "schur", "dense"}
        Solver of each degree's operator :math:`\mathcal L_d` on the monomial basis:
        ``"splu"`` sparse LU of the operator matrix; ``"schur"`` complex Schur form of
        :math:`A+BK`, in whose coordinates the operator is triangular (substitution, no
        fill-in); ``"auto"`` (default) uses splu for small degrees and schur above
        800 monomials per degree; ``"dense"`` a dense solve, kept for cross-checks.

    Returns
    -------
    NOCPolicy

    Raises
    ------
    ValueError
        f(0,0) != 0, (A,B) not stabilisable, Q not PSD, R not PD, order < 1, non-analytic f,
        or the Riccati equation has no stabilising solution.
    """
    t0 = time.perf_counter()
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 1:
        raise ValueError(f"order must be an integer >= 1, got {order!r}")
    N = int(order)
    if solver not in ("auto", "splu", "schur", "dense"):
        raise ValueError(f"unknown solver {solver!r} (use 'auto', 'splu', 'schur' or 'dense')")
    states = tuple(np.atleast_1d(np.asarray(states, dtype=object)).ravel())
    inputs = tuple(np.atleast_1d(np.asarray(inputs, dtype=object)).ravel())
    if isinstance(f, sp.MatrixBase):
        f = list(f)
    elif isinstance(f, sp.Basic):
        f = [f]
    f = tuple(sp.sympify(e) for e in f)
    n, m = len(states), len(inputs)
    if n == 0 or m == 0:
        raise ValueError("need at least one state and one input")
    if len(f) != n:
        raise ValueError(f"f has {len(f)} components but there are {n} states")
    if len(set(states + inputs)) != n + m or not all(isinstance(s, sp.Symbol) for s in states + inputs):
        raise ValueError("states and inputs must be distinct sympy symbols")
    Q = _as_matrix(Q, n, "Q")
    R = _as_matrix(R, m, "R")
    if np.linalg.eigvalsh(Q).min() < -1e-12 * max(1.0, np.abs(Q).max()):
        raise ValueError("Q must be positive semi-definite")
    if np.linalg.eigvalsh(R).min() <= 1e-14 * max(1.0, np.abs(R).max()):
        raise ValueError("R must be positive definite")

    # ---- Taylor expansion of f in (x, u) up to degree N ---------------------------------------
    jb = _Basis(n + m, N)
    ev = _SeriesEvaluator(jb, states + inputs)
    F = np.array([ev(e) for e in f])  # (n, Mj)
    scale = max(1.0, np.abs(F[:, jb.block(1)]).max())
    if np.abs(F[:, 0]).max() > 1e-10 * scale:
        i = int(np.abs(F[:, 0]).argmax())
        raise ValueError(
            f"f(0, 0) must be 0 (the origin an equilibrium), but f[{i}](0, 0) = {F[i, 0]:.6g}"
        )
    lin = F[:, jb.block(1)]
    A, B = lin[:, :n].copy(), lin[:, n:].copy()
    t_exp = time.perf_counter() - t0

    # ---- LQR ---------------------------------------------------------------------------------
    _check_stabilisable(A, B)
    try:
        P = sla.solve_continuous_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ValueError(f"Riccati equation has no stabilising solution: {exc}") from None
    P = 0.5 * (P + P.T)
    K = -np.linalg.solve(R, B.T @ P)
    Acl = A + B @ K
    eig = np.linalg.eigvals(Acl)
    if eig.real.max() >= 0:
        raise ValueError(
            "LQR closed loop is not Hurwitz (is (A, Q^1/2) detectable?): "
            f"max Re(eig) = {eig.real.max():.3g}"
        )

    # ---- split the expansion by input multi-index: f_i = sum_beta c_{i,beta}(x) u^beta --------
    xb = _Basis(n, N + 1)
    je = jb.exps
    xidx = xb.index_of_keys(je[:, :n] @ xb.weights)
    fx_parts: dict[tuple, np.ndarray] = {}
    for beta in {tuple(r) for r in je[:, n:]}:
        sel = np.flatnonzero(np.all(je[:, n:] == beta, axis=1))
        c = np.zeros((n, xb.M))
        c[:, xidx[sel]] = F[:, sel]
        if np.any(c != 0):
            fx_parts[beta] = c
    fx_parts.setdefault((0,) * m, np.zeros((n, xb.M)))

    # ---- recursion ---------------------------------------------------------------------------
    V = xb.zeros()
    sl2 = xb.block(2)
    E2 = xb.exps[sl2]
    # x^T P x in monomials: coefficient of x_i x_j is P_ii (i=j) or 2 P_ij
    for r, e in enumerate(E2):
        nz = np.flatnonzero(e)
        V[sl2.start + r] = P[nz[0], nz[0]] if len(nz) == 1 else 2 * P[nz[0], nz[1]]
    U = xb.zeros(m)
    U[:, xb.block(1)] = K
    Rinv = np.linalg.inv(R)
    xQx = xb.zeros()
    for r, e in enumerate(E2):
        nz = np.flatnonzero(e)
        xQx[sl2.start + r] = Q[nz[0], nz[0]] if len(nz) == 1 else 2 * Q[nz[0], nz[1]]

    schur = None
    solve_info: dict = {}
    for k in range(2, N + 1):
        # u-powers of the current truncation u^[k-1]
        upow = {(0,) * m: xb.const(1.0)}

        def u_power(beta, hi):
            if beta not in upow:
                j = next(i for i, bj in enumerate(beta) if bj > 0)
                prev = tuple(bj - (i == j) for i, bj in enumerate(beta))
                upow[beta] = xb.mul(u_power(prev, hi), U[j], 0, hi)
            return upow[beta]

        # closed-loop field F(x) = f(x, u^[k-1](x)) up to degree k
        Fcl = xb.zeros(n)
        for beta, c in fx_parts.items():
            if sum(beta) > k:
                continue
            ub = u_power(beta, k)
            for i in range(n):
                Fcl[i] += xb.mul(c[i], ub, 0, k) if sum(beta) else c[i] * (xb.deg <= k)
        gradV = [xb.diff(V, i) for i in range(n)]
        H = xQx.copy()
        for i in range(n):
            H += xb.mul(gradV[i], Fcl[i], k + 1, k + 1)
        for a in range(m):
            for c_ in range(m):
                if R[a, c_] != 0:
                    H += R[a, c_] * xb.mul(U[a], U[c_], k + 1, k + 1)
        slk = xb.block(k + 1)
        if solver in ("schur", "auto") and schur is None and (
            solver == "schur" or slk.stop - slk.start > _AUTO_SPLU_MAX
        ):
            schur = _SchurSolver(xb, Acl)
        V[slk] = _solve_degree(xb, Acl, k + 1, -H[slk], solver, schur, solve_info)

        # u^(k) = -1/2 R^-1 [ f_u(x, u^[k-1])^T V_x^T ]_k
        gradV = [xb.diff(V, i) for i in range(n)]
        s = np.zeros((m, xb.M))
        for beta, c in fx_parts.items():
            if sum(beta) == 0 or sum(beta) > k:
                continue
            for j in range(m):
                if beta[j] == 0:
                    continue
                prev = tuple(bj - (i == j) for i, bj in enumerate(beta))
                ub = beta[j] * u_power(prev, k)
                for i in range(n):
                    cu = xb.mul(c[i], ub, 0, k - 1)
                    s[j] += xb.mul(cu, gradV[i], k, k)
        slu = xb.block(k)
        U[:, slu] = -0.5 * Rinv @ s[:, slu]
    t_total = time.perf_counter() - t0

    u_terms = {
        d: HomogeneousTerm(d, xb.exps[xb.block(d)].copy(), U[:, xb.block(d)].T.copy())
        for d in range(1, N + 1)
    }
    V_terms = {
        d: HomogeneousTerm(d, xb.exps[xb.block(d)].copy(), V[xb.block(d)].copy())
        for d in range(2, N + 2)
    }
    return NOCPolicy(
        order=N, A=A, B=B, Q=Q, R=R, P=P, K=K,
        u_terms=u_terms, V_terms=V_terms,
        design_time=DesignTiming(t_exp, t_total - t_exp, t_total),
        closed_loop_eigenvalues=eig,
        solve_info=solve_info,
        states=states, inputs=inputs, f=f,
    )
