r"""The AAD's force and adaptation law, written once over ``ops`` (numpy for the scipy engine, sympy for
the compiled engine's generated code; docs/physics.md § AAD compensator).

``blk`` is anything with the :class:`fricctl.control.aad.AADBlock` attributes the law reads (the block
itself, or a namespace of sympy symbols with the same structure):

.. math::

    \psi = [\sin\omega_1 t, \cos\omega_1 t, \dots], \qquad
    \psi_{f,j} = g_j[\sin(\omega_j t + \phi_j), \cos(\omega_j t + \phi_j)], \qquad
    \hat d = \theta^T\psi\ (+ b)\ (+ b_s s(v)),

    \varepsilon = \frac{y - \theta^T\varphi}{1 + \varphi^T\varphi}, \qquad
    \dot\theta = \Gamma(\varepsilon\varphi - \sigma\theta), \qquad
    \dot{\hat P} = u - F_{design}(v) - r, \quad r = \lambda(\hat P - P),

with φ = [ψ_f (, 1) (, s_f)], s(v) = tanh(v/v_ε), ṡ_f = λ(s(v) − s_f) and P = (M+m)v + ml ω cos θ.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import fricctl.physics.friction as fr
from fricctl.control.compensators.ops import active, clip, elementwise, empty, over_rows, scalar, symbolic


@dataclass(frozen=True)
class DesignFriction:
    """F_design(v), the friction the controller's design model contains: ``kind`` "zero" (0),
    "viscous" (F_v v) or "static" (the smoothed static model of ``params``)."""

    kind: str
    params: fr.FrictionParams | None = None

    def __call__(self, v, ops=fr.NUMPY):
        if self.kind == "zero":
            return 0.0
        if self.kind == "viscous":
            return self.params.F_v * v
        return scalar(fr.static_friction(v, self.params, ops), ops)


def design_force(v, blk, ops=fr.NUMPY):
    """F_design(v) of the block (any callable of v on numpy; a :class:`DesignFriction` over sympy or rows)."""
    return blk.f_design(v, ops) if symbolic(ops) or over_rows(ops) else blk.f_design(v)


def _sin_cos(wt, ops):
    return np.column_stack([elementwise(ops.sin, wt, ops), elementwise(ops.cos, wt, ops)])


def regressor(t, blk, ops=fr.NUMPY):
    """ψ(t) = [sin ω_1 t, cos ω_1 t, …]."""
    wt = blk.omegas * t
    return _sin_cos(wt, ops).reshape(-1)


def filtered_regressor(t, blk, ops=fr.NUMPY):
    """ψ_f(t): ψ through the observer's low-pass in steady state (gain g_j, phase ϕ_j; ψ for the oracle)."""
    wt = blk.omegas * t + blk._phase
    return (blk._gain[:, None] * _sin_cos(wt, ops)).reshape(-1)


def momentum(xp, params, ops=fr.NUMPY):
    """P = (M+m) v + m l ω cos θ (design parameters)."""
    return (params.M + params.m) * xp[2] + params.m * params.l * xp[3] * ops.cos(xp[1])


def sign_of(v, blk, ops=fr.NUMPY):
    """s(v) = tanh(v / v_eps), the sign-type regressor."""
    return ops.tanh(v / blk.v_eps)


def observer_output(xp, xs, blk, ops=fr.NUMPY):
    """r = λ (P̂ − P), the low-passed disturbance estimate."""
    return blk.bandwidth * (xs[-1] - momentum(xp, blk.params, ops))


def aad_force(t, xp, xs, blk, ops=fr.NUMPY):
    """d̂ = θᵀψ (+ b with ``bias='cancel'``) (+ b_s s(v)), added to the control."""
    out = scalar(xs[: blk.n_theta] @ regressor(t, blk, ops), ops) if blk.n_theta else 0.0
    if blk.bias == "cancel":
        out += scalar(xs[blk.n_theta], ops)
    if blk.n_sign:
        out += scalar(xs[blk.n_theta + blk.n_bias] * sign_of(xp[2], blk, ops), ops)
    return out


def aad_rates(t, xp, xs, u, F, blk, ops=fr.NUMPY):
    """[θ̇, (ḃ), (ḃ_s), (ṡ_f), P̂̇] (module docstring); a dead zone δ0 replaces the normalised error ε m
    (m² = 1 + φᵀφ) by ε m − sat_δ0(ε m)."""
    out = empty(blk.n_states, ops)
    r = observer_output(xp, xs, blk, ops)
    out[-1] = u - design_force(xp[2], blk, ops) - r
    n = blk.n_params
    if blk.n_filter:
        out[n] = blk.bandwidth * (sign_of(xp[2], blk, ops) - xs[n])
    if n:
        y = r if blk.source == "observer" else F - design_force(xp[2], blk, ops)
        phi = filtered_regressor(t, blk, ops)
        if blk.n_bias:
            phi = np.append(phi, 1.0)
        if blk.n_sign:
            phi = np.append(phi, xs[n] if blk.n_filter else sign_of(xp[2], blk, ops))
        th = xs[:n]
        eps = (y - th @ phi) / (1.0 + phi @ phi)
        if active(blk.dead_zone):
            m = ops.sqrt(1.0 + phi @ phi)
            en = eps * m
            eps = (en - clip(en, -blk.dead_zone, blk.dead_zone, ops)) / m
        out[:n] = blk.gamma * eps * phi
        if active(blk.sigma):
            out[:n] -= blk.gamma * blk.sigma * th
    return out


__all__ = ["DesignFriction", "regressor", "filtered_regressor", "momentum", "sign_of", "observer_output",
           "aad_force", "aad_rates", "design_force"]
