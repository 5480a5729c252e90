r"""Rodas4 arithmetic, compiled: the closed loop's Jacobian, the small LU, one step, dense output.

One step of :mod:`fricctl.sim.batch.compiled.rodas_tableau` from x (length n ≤ 7):

1. :math:`J = \partial f/\partial x + (\partial f/\partial u)\,(\partial u/\partial x)`: the generated
   open-loop Jacobian (:func:`fricctl.sim.batch.compiled.codegen.jac_source`, exact, from the same sympy
   expressions as the field) closed with the control law's gradient (:func:`law_gradient`; zero where
   the actuator saturates, the derivative of sat(·) there);
2. :math:`W = I/(h\gamma) - J`, LU with partial pivoting (:func:`lu_factor`);
3. six stages, each one evaluation of the field and one pair of triangular solves (:func:`step`).

The Jacobian is evaluated once per accepted step and kept for a rejected one (its step is retried from
the same x with a new h: a new LU only).
"""

from __future__ import annotations

import math

import numba
import numpy as np

import fricctl.sim.batch.compiled.cache  # noqa: F401  (numba cache keyed by content; before any @njit)
from fricctl.control import law as _law
from fricctl.sim.batch.compiled.field import control, rhs
from fricctl.sim.batch.compiled.rodas_tableau import GAMMA, A, C, H

_design_state = numba.njit(inline="always")(_law.design_state)
_linear = numba.njit(inline="always")(_law.linear_law)
_polynomial = numba.njit(inline="always")(_law.polynomial_law)
_poly_grad = numba.njit(inline="always")(_law.polynomial_law_gradient)

#: Step-size controller of an order-3 error estimate: h_new = h · clip(0.9 err^(−1/4), 1/5, 6)
#: (Hairer–Wanner's RODAS: FAC1 = 5, FAC2 = 1/6, SAFE = 0.9).
SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 6.0


@numba.njit(inline="always")
def law_gradient(law, x, g):
    r""":math:`g = \partial u/\partial x` of the law's saturated :math:`u = \mathrm{sat}(\pi(x_d))` at x
    (fricctl.control.law): LQR :math:`K` on the design state (:math:`x_d = [p - p_{ref}, θ, v, ω (, z)]`,
    so :math:`\partial x_d/\partial x` is a selection), the polynomial's gradient, the held command's
    :math:`K_1` on v; 0 beyond the actuator limit."""
    ctrl, K, nd, zi, exps, coef, umax, p_ref, xd = law
    for i in range(g.shape[0]):
        g[i] = 0.0
    if ctrl == 0:
        return
    if ctrl == 3:  # u = K_0 + K_1 v
        u = K[0] + K[1] * x[2]
        if abs(u) <= umax:
            g[2] = K[1]
        return
    _design_state(x, p_ref, nd, zi, xd)
    if ctrl == 1:
        u = _linear(K, xd)
    else:
        u = _polynomial(exps, coef, xd)
    if abs(u) > umax:
        return
    if ctrl == 1:
        for i in range(4):
            g[i] = K[i]
        if nd == 5:
            g[zi] += K[4]
        return
    # polynomial: ∂u/∂x_d into g[:nd] first (x_d has nd ≤ 5 entries), then mapped onto x
    gz = 0.0
    _poly_grad(exps, coef, xd, g)
    if nd == 5:
        gz = g[4]
        g[4] = 0.0
        g[zi] += gz


@numba.njit(inline="always")
def closed_loop_jacobian(vf, jac, x, Jf, g, J):
    r"""J (n × n) of the closed loop at x: :math:`\partial f/\partial x + (\partial f/\partial u) g^T`
    (``Jf``: scratch (n, n + 1) for the generated open-loop Jacobian, ``g``: scratch (n,))."""
    n = x.shape[0]
    u = control(vf, x)
    jac(x, u, vf[5], Jf)
    law_gradient(vf[4], x, g)
    for i in range(n):
        ju = Jf[i, n]
        for k in range(n):
            J[i, k] = Jf[i, k] + ju * g[k]


@numba.njit(inline="always")
def lu_factor(J, h, W, piv):
    r""":math:`W = I/(h\gamma) - J` factorised in place (Doolittle, partial pivoting, ``piv`` the row
    swaps). Returns False for a singular or non-finite W (a zero or non-finite pivot)."""
    n = J.shape[0]
    d = 1.0 / (h * GAMMA)
    for i in range(n):
        for k in range(n):
            W[i, k] = -J[i, k]
        W[i, i] += d
    for k in range(n):
        p = k
        big = abs(W[k, k])
        for i in range(k + 1, n):
            if abs(W[i, k]) > big:
                big = abs(W[i, k])
                p = i
        if not (big > 0.0) or not np.isfinite(big):
            return False
        piv[k] = p
        if p != k:
            for c in range(n):
                tmp = W[k, c]
                W[k, c] = W[p, c]
                W[p, c] = tmp
        inv = 1.0 / W[k, k]
        for i in range(k + 1, n):
            W[i, k] *= inv
            m = W[i, k]
            if m != 0.0:
                for c in range(k + 1, n):
                    W[i, c] -= m * W[k, c]
    return True


@numba.njit(inline="always")
def lu_solve(W, piv, b):
    """Solve W y = b in place (b becomes y) with the factors of :func:`lu_factor`."""
    n = W.shape[0]
    for k in range(n):
        p = piv[k]
        if p != k:
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
    for i in range(1, n):
        acc = b[i]
        for k in range(i):
            acc -= W[i, k] * b[k]
        b[i] = acc
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for k in range(i + 1, n):
            acc -= W[i, k] * b[k]
        b[i] = acc / W[i, i]


@numba.njit(inline="always")
def step(vf, x, h, W, piv, Ks, xt, F, acc, xn):
    r"""One Rodas4 step of length h from x with the factorised W (rodas_tableau's module docstring):
    stages into ``Ks`` (6, n), the solution into xn. ``F`` (1, n): the field's scratch row."""
    n = x.shape[0]
    for s in range(6):
        # stage argument x + Σ_{j<s} a_sj k_j (stage 6 starts at the embedded solution x5 + k5)
        for i in range(n):
            acc_i = 0.0
            if s < 5:
                for j in range(s):
                    acc_i += A[s, j] * Ks[j, i]
            else:
                for j in range(4):
                    acc_i += A[4, j] * Ks[j, i]
                acc_i += Ks[4, i]
            xt[i] = x[i] + acc_i
        rhs(vf, 1, xt, acc, F, 0)
        for i in range(n):
            cpl = 0.0
            for j in range(s):
                cpl += C[s, j] * Ks[j, i]
            Ks[s, i] = F[0, i] + cpl / h
        lu_solve(W, piv, Ks[s])
    for i in range(n):
        xn[i] = xt[i] + Ks[5, i]


@numba.njit(inline="always")
def error_norm(x, xn, Ks, rtol, atol):
    r"""RMS of the scaled estimate :math:`k_6`: :math:`\sqrt{\frac1n\sum_i (k_{6,i}/s_i)^2}`,
    :math:`s_i = atol + rtol \max(|x_i|, |x_{n+1,i}|)` (the scaling of the explicit method)."""
    n = x.shape[0]
    err = 0.0
    for i in range(n):
        sc = atol + rtol * max(abs(x[i]), abs(xn[i]))
        err += (Ks[5, i] / sc) ** 2
    return math.sqrt(err / n)


@numba.njit
def step_factor(err):
    r""":math:`\min(6, \max(0.2, 0.9\,err^{-1/4}))` (6 when err = 0)."""
    if err == 0.0:
        return MAX_FACTOR
    return min(MAX_FACTOR, max(MIN_FACTOR, SAFETY * err ** -0.25))


@numba.njit(inline="always")
def dense_coefficients(Ks, D):
    r""":math:`d_1, d_2` of the continuous extension into D (2, n)."""
    for r in range(2):
        for i in range(Ks.shape[1]):
            acc = 0.0
            for j in range(5):
                acc += H[r, j] * Ks[j, i]
            D[r, i] = acc


@numba.njit(inline="always")
def dense(x, xn, D, th, out):
    r""":math:`x(t + \vartheta h) = (1-\vartheta) x_n + \vartheta (x_{n+1} + (1-\vartheta)(d_1 + \vartheta d_2))`."""
    for i in range(x.shape[0]):
        out[i] = (1.0 - th) * x[i] + th * (xn[i] + (1.0 - th) * (D[0, i] + th * D[1, i]))


@numba.njit
def first_crossing(x, xn, D, thb, pb, tmp):
    r"""Fraction ϑ ∈ (0, 1] of the step where :math:`|\theta| = \theta_b` or :math:`|p| = p_b` first
    (bisection, 50 halvings, on the continuous extension); 2.0 when neither is reached by the step's end."""
    if abs(xn[1]) < thb and abs(xn[0]) < pb:
        return 2.0
    lo, hi = 0.0, 1.0
    for it in range(50):
        mid = 0.5 * (lo + hi)
        dense(x, xn, D, mid, tmp)
        if abs(tmp[1]) >= thb or abs(tmp[0]) >= pb:
            hi = mid
        else:
            lo = mid
    return hi


@numba.njit
def fill_save(vf, b, x, xn, D, h, t, t_new, j, dts, n_save, tmp, out_x, out_u):
    """Save points j·dts ≤ t_new (+1e-12 dts) of the step [t, t + h] from the continuous extension:
    state and control. Returns the next unfilled index j."""
    while j < n_save and j * dts <= t_new + 1e-12 * dts:
        dense(x, xn, D, (j * dts - t) / h, tmp)
        for i in range(x.shape[0]):
            out_x[b, j, i] = tmp[i]
        out_u[b, j] = control(vf, tmp)
        j += 1
    return j
