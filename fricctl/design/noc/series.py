"""Truncated power-series arithmetic: Taylor coefficients of sympy expressions at the origin.

The expression tree is evaluated over the numeric truncated-polynomial algebra of
:class:`~fricctl.design.noc.basis.Basis` (add, multiply, compose with the univariate series
:math:`\varphi^{(k)}(c)/k!` of exp, sin, cos, log, powers, tanh, erf, atan, ...): exact to float
precision and much faster than symbolic series.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
import sympy as sp

from fricctl.design.noc.basis import Basis
from fricctl.errors import DesignError

__all__ = ["SeriesEvaluator", "taylor_expand", "u_pow"]


# Univariate Taylor coefficients phi^(k)(c)/k!, k = 0..D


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


def u_pow(a, c, D):
    if c == 0.0:
        raise DesignError(f"power {a} of a series vanishing at the origin is not analytic there")
    if c < 0 and float(a) != int(a):
        raise DesignError(f"non-integer power {a} of a negative value is not real")
    out = np.empty(D + 1)
    b = 1.0
    for k in range(D + 1):
        out[k] = b * c ** (a - k)
        b *= (a - k) / (k + 1)
    return out


def _u_log(c, D):
    if c <= 0:
        raise DesignError("log of a non-positive value at the origin")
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


def _riccati_series(value, sign):
    """phi with phi' = 1 + sign*phi^2 (tanh: sign = -1, tan: +1): (k+1) T_{k+1} = [1 + sign*T^2]_k."""

    def fn(c, D):
        T = np.zeros(D + 1)
        T[0] = value(c)
        for k in range(D):
            sq = np.dot(T[: k + 1], T[k::-1])
            T[k + 1] = ((1.0 if k == 0 else 0.0) + sign * sq) / (k + 1)  # a - sq == a + (-1.0)*sq exactly
        return T

    return fn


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
        d = _scompose(u_pow(inner_pow, base[0], D), base)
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
    sp.tanh: _riccati_series(math.tanh, -1.0),
    sp.tan: _riccati_series(math.tan, +1.0),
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
            raise DesignError(f"{func} is not real-analytic at {c}")
        out[k] = val.real / math.factorial(k)
        e = sp.diff(e, y)
    return out


class SeriesEvaluator:
    """Evaluate sympy expressions over the truncated polynomial algebra ``basis``."""

    def __init__(self, basis: Basis, variables: Sequence[sp.Symbol]):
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
                raise DesignError(f"free symbol {e} is neither a state nor an input")
            return b.var(self.vars[e])
        if e.is_number:
            val = complex(sp.N(e))
            if val.imag != 0:
                raise DesignError(f"complex constant {e} in f")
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
                return b.compose_univariate(u_pow(exf, float(pb[0]), b.D), pb)
            # base ** g(x) = exp(g log base)
            return self(sp.exp(ex * sp.log(base)))
        if isinstance(e, sp.Abs):
            p = self(e.args[0])
            if p[0] == 0:
                raise DesignError("|.| of an expression vanishing at the origin is not differentiable")
            return np.sign(p[0]) * p
        if isinstance(e, _NONSMOOTH):
            raise DesignError(f"{e.func.__name__} in f is not differentiable at the origin; smooth it first")
        if isinstance(e, sp.Function) and len(e.args) == 1:
            p = self(e.args[0])
            gen = _UNIVARIATE.get(e.func)
            c = float(p[0])
            h = gen(c, b.D) if gen is not None else _generic_univariate(e.func, c, b.D)
            return b.compose_univariate(h, p)
        raise DesignError(f"cannot expand {e.func.__name__} in a power series")


def taylor_expand(exprs, variables, degree: int):
    """Taylor coefficients of sympy expressions at the origin up to total ``degree``.

    Returns ``(exponents, coeffs)`` with ``exponents`` of shape (M, len(variables)) in graded
    order and ``coeffs`` of shape (len(exprs), M).
    """
    basis = Basis(len(variables), degree)
    ev = SeriesEvaluator(basis, variables)
    return basis.exps.copy(), np.array([ev(e) for e in exprs])
