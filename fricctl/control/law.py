r"""The state-feedback control law and the stick (holding) force: one definition for every engine.

docs/physics.md § Controllers. The controller sees the *design state*

.. math:: x_d = [\,p - p_{ref},\ \theta,\ v,\ \omega\ (,\ z \text{ or } \hat z)\,]

built from the full simulated state ``x = [p, θ, v, ω (, z) (, ẑ)]`` and applies a polynomial
state feedback

.. math:: u = \sum_k c_k \prod_i x_{d,i}^{e_{ki}},

saturated to :math:`|u| \le u_{max}`. The LQR is the degree-1 case :math:`u = K x_d` with fricctl's
sign convention :math:`u = Kx`, :math:`K = -R^{-1}B^TP`; a NOC policy is the table of its monomials
(:func:`monomial_table`).

When the cart sticks (v = 0) the friction force is whatever holds it: the accelerations are affine in
the friction force F, so with :math:`a_0, a_1 = \ddot p` at F = 0 and F = 1 the holding force
(:math:`\ddot p = 0`) is :math:`F_{st} = a_0 / (a_0 - a_1)` (:func:`holding_force`).

The functions are plain Python on floats and 1-D arrays, written so that ``numba.njit(fn)`` of the
same function object compiles them for the batched engine (:mod:`fricctl.sim.batch.compiled`) and the
scipy engine calls them directly. :func:`linear_law`, :func:`polynomial_law` and :func:`holding_force`
also broadcast over a trailing batch axis when called from numpy (``x_d`` of shape (n, B)).
"""

from __future__ import annotations

import numpy as np


def design_state(x, p_ref, n_design, z_index, out):
    r"""Fill ``out[:n_design]`` with the design state :math:`x_d` of the full state ``x``.

    .. math:: x_d = [\,x_0 - p_{ref},\ x_1,\ x_2,\ x_3\ (,\ x_{z})\,]

    Parameters
    ----------
    x : ndarray, shape (n,)
        Full state ``[p, θ, v, ω (, z) (, ẑ)]``.
    p_ref : float
        Position reference (m).
    n_design : int
        4, or 5 when z (or its estimate) is fed back.
    z_index : int
        Index in ``x`` of the fed-back z: 4 for the plant's own z (oracle), 5 for the observer's ẑ.
    out : ndarray, shape (≥ n_design,)
        Written in place and returned.
    """
    out[0] = x[0] - p_ref
    for i in range(1, 4):
        out[i] = x[i]
    if n_design == 5:
        out[4] = x[z_index]
    return out


def linear_law(K, xd):
    r"""LQR feedback :math:`u = K x_d = \sum_i K_i x_{d,i}` (``K = −R⁻¹BᵀP``, fricctl's u = Kx).

    Parameters
    ----------
    K : ndarray, shape (n_design,) (or (n_design, B))
    xd : ndarray, shape (n_design,) (or (n_design, B))
    """
    u = 0.0
    for i in range(K.shape[0]):
        u += K[i] * xd[i]
    return u


def polynomial_law(exps, coef, xd):
    r"""Polynomial feedback :math:`u = \sum_k c_k \prod_i x_{d,i}^{e_{ki}}` (a NOC policy).

    Parameters
    ----------
    exps : ndarray of int, shape (M, n_design)
        Exponents :math:`e_{ki}` of the monomials.
    coef : ndarray, shape (M,)
        Coefficients :math:`c_k`.
    xd : ndarray, shape (n_design,) (or (n_design, B))
    """
    u = 0.0
    for k in range(coef.shape[0]):
        term = coef[k]
        for i in range(exps.shape[1]):
            e = exps[k, i]
            if e > 0:
                term *= xd[i] ** e
        u += term
    return u


def polynomial_law_gradient(exps, coef, xd, out):
    r"""Gradient of :func:`polynomial_law`, :math:`\partial u / \partial x_{d,i} = \sum_k c_k e_{ki}
    x_{d,i}^{e_{ki} - 1} \prod_{j \ne i} x_{d,j}^{e_{kj}}`, into ``out[:n_design]`` (the implicit
    batched method's Jacobian, :mod:`fricctl.sim.batch.compiled.rodas`; the LQR's gradient is K itself).

    Parameters
    ----------
    exps, coef : as :func:`polynomial_law`
    xd : ndarray, shape (n_design,)
    out : ndarray, shape (≥ n_design,)
        Written in place.
    """
    nd = exps.shape[1]
    for i in range(nd):
        out[i] = 0.0
    for k in range(coef.shape[0]):
        for i in range(nd):
            e = exps[k, i]
            if e == 0:
                continue
            term = coef[k] * e
            for j in range(nd):
                ej = exps[k, j] - 1 if j == i else exps[k, j]
                if ej > 0:
                    term *= xd[j] ** ej
            out[i] += term
    return out


def saturate(u, u_max):
    r"""Actuator limit :math:`\mathrm{sat}(u) = \min(\max(u, -u_{max}), u_{max})` (u_max = ∞: none)."""
    if u > u_max:
        return u_max
    if u < -u_max:
        return -u_max
    return u


def holding_force(a0, a1):
    r"""Friction force that holds a stuck cart, :math:`F_{st} = a_0 / (a_0 - a_1)`.

    :math:`\ddot p` is affine in the friction force F, :math:`\ddot p(F) = a_0 + (a_1 - a_0) F`, so
    :math:`\ddot p(F_{st}) = 0` gives the formula.

    Parameters
    ----------
    a0, a1 : float or ndarray
        Cart acceleration :math:`\ddot p` at F = 0 and at F = 1 (same state and control).
    """
    return a0 / (a0 - a1)


def monomial_table(policy):
    r"""Exponents (M, n) int64 and coefficients (M,) of the first input of a NOC policy.

    Flattens ``policy.u_terms`` (degrees 1..N) so that :func:`polynomial_law` evaluates
    :math:`u(x_d) = \sum_k c_k \prod_i x_{d,i}^{e_{ki}}`, the policy's own ``policy(x_d)[0]``.
    """
    terms = list(policy.u_terms.values())
    exps = np.ascontiguousarray(np.vstack([np.asarray(t.exponents, np.int64) for t in terms]))
    coef = np.ascontiguousarray(np.concatenate([np.asarray(t.coeffs, float).reshape(len(t.exponents), -1)[:, 0]
                                                for t in terms]))
    return exps, coef


__all__ = ["design_state", "holding_force", "linear_law", "monomial_table", "polynomial_law", "polynomial_law_gradient",
           "saturate"]
