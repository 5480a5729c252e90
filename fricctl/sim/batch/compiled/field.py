r"""Closed-loop vector field of one row, compiled: control law, smooth field, stick/slip field.

The physics comes in as first-class compiled functions (numba ``FunctionType`` values), generated
from fricctl.physics.plant / fricctl.physics.friction by :mod:`fricctl.sim.batch.compiled.codegen`:

* ``deriv(x, u, P, K, s)``: :math:`\dot x = f(x, u)` of a smooth-friction loop, into row s of K
  (the stage array: writing a row in place costs no array view per call);
* ``accel(θ, ω, u, F, P, out)``: :math:`(\ddot p, \ddot\theta)` for a given friction force F;
* ``level(v, P)``: the slip friction level L(v) (F_c, or the Stribeck curve).

* ``comp(x, u_c, u, F, P, K, s)``: the compensator blocks (:mod:`fricctl.sim.batch.compgen`, generated
  from the blocks' own laws): with s < 0 it returns their force :math:`u_s(x, u_c)`; with s ≥ 0 it
  writes their state rates (and ṫ = 1 of the time state) into row s of K, given the applied force u
  and the friction force F (smooth friction: F is computed from x inside). The applied force is then
  :math:`u = \mathrm{sat}(u_c + u_s)` (saturation at P[I_UMAX]; the law's own limit is ∞ then).

The control law is :mod:`fricctl.control.law`, compiled from the same functions. ``law`` is the
tuple ``(ctrl, K, n_design, z_index, exps, coef, u_max, p_ref, xd)``: ctrl 0 none, 1 LQR
:math:`u = K x_d`, 2 polynomial (NOC) :math:`u = \sum_k c_k \prod_i x_{d,i}^{e_{ki}}`, 3 held
:math:`u = K_0 + K_1 v` (the command of a sampled-data loop between two samples, :mod:`fricctl.sim.sampled`); ``xd`` is
scratch for the design state. A row's whole problem is the tuple
``vf = (deriv, accel, level, hard, law, P)`` (P: the row's parameters, the record of :mod:`.record`), with compensators
``(…, P, comp, scratch)`` (P then continues with u_max and the blocks' parameters; scratch: a (1, 1) array).

Hard friction (docs/physics.md § Friction) has a mode s ∈ {−1, 0, +1}: slip with
:math:`F = s\,L(v) + F_v v`, or stick with v ≡ 0 and the holding force
:math:`F_{st} = a_0/(a_0 - a_1)`.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import types
from numba.extending import overload

import fricctl.sim.batch.compiled.cache  # noqa: F401  (numba cache keyed by content; before any @njit)
from fricctl.control import law as _law
from fricctl.sim.batch.compiled.record import BASE, U_MAX, layout

#: The columns of the parameter row P the integrator reads itself (:mod:`.record`, by name): the viscous
#: coefficient F_v (slip force), the position reference (design state) and, with compensators, u_max
#: (the saturation of u_c + u_s, right after the fixed columns). Constants of the compiled code.
I_FV = BASE.index("F_v")
I_PREF = BASE.index("p_ref")
I_UMAX = layout(comp=()).index(U_MAX)

_A1 = types.Array(types.float64, 1, "C")
_A2 = types.Array(types.float64, 2, "C")
#: Signatures of the generated functions (every structure has the same ones, so the integrator
#: is compiled once and takes them as first-class function arguments).
DERIV_SIG = types.void(_A1, types.float64, _A1, _A2, types.int64)
ACCEL_SIG = types.void(types.float64, types.float64, types.float64, types.float64, _A1, _A1)
LEVEL_SIG = types.float64(types.float64, _A1)
#: ``jac(x, u, P, J)``: ∂f/∂x into J[:, :n], ∂f/∂u into J[:, n] (the implicit method, codegen.jac_source)
JAC_SIG = types.void(_A1, types.float64, _A1, _A2)
COMP_SIG = types.float64(_A1, types.float64, types.float64, types.float64, _A1, _A2, types.int64)
DERIV_T = types.FunctionType(DERIV_SIG)
COMP_T = types.FunctionType(COMP_SIG)
JAC_T = types.FunctionType(JAC_SIG)
ACCEL_T = types.FunctionType(ACCEL_SIG)
LEVEL_T = types.FunctionType(LEVEL_SIG)

# inlined into the integrator: as separate functions their array arguments and returns cost
# reference counting on every call (about a fifth of the run time of a LuGre row)
_design_state = numba.njit(inline="always")(_law.design_state)
_linear = numba.njit(inline="always")(_law.linear_law)
_polynomial = numba.njit(inline="always")(_law.polynomial_law)
_saturate = numba.njit(inline="always")(_law.saturate)
_holding = numba.njit(inline="always")(_law.holding_force)


@numba.njit(DERIV_SIG, cache=True)
def no_deriv(x, u, P, K, s):
    """Placeholder for the smooth field of a hard-friction loop (never called)."""
    K[s, 0] = 0.0


@numba.njit(ACCEL_SIG, cache=True)
def no_accel(th, om, u, F, P, out):
    """Placeholder for the accelerations of a smooth-friction loop (never called)."""
    out[:] = 0.0


@numba.njit(LEVEL_SIG, cache=True)
def no_level(v, P):
    """Placeholder for the slip level of a smooth-friction loop (never called)."""
    return 0.0


@numba.njit(COMP_SIG, cache=True)
def no_comp(x, uc, u, F, P, K, s):
    """Placeholder for the compensators of a loop without any (never called)."""
    return 0.0


@numba.njit(inline="always")
def law_control(law, x):
    r"""Saturated state feedback :math:`u = \mathrm{sat}(\pi(x_d))` of the full state x."""
    ctrl, K, nd, zi, exps, coef, umax, p_ref, xd = law
    if ctrl == 0:
        return 0.0
    if ctrl == 3:  # held (sampled-data loop): u = K_0 + K_1 v, a zero-order-held command (+ back-EMF)
        return _saturate(K[0] + K[1] * x[2], umax)
    _design_state(x, p_ref, nd, zi, xd)
    if ctrl == 1:
        u = _linear(K, xd)
    else:
        u = _polynomial(exps, coef, xd)
    return _saturate(u, umax)


def row_field(deriv, accel, level, hard, law, P, comp):
    """The row's tuple vf (module docstring): 6 entries when ``comp`` is None, 8 with the compensators'
    function. Compiled only (overload below: the choice is made by comp's type when the kernel is typed)."""
    raise NotImplementedError("compiled only")


@overload(row_field, inline="always")
def _row_field(deriv, accel, level, hard, law, P, comp):
    if isinstance(comp, (types.NoneType, types.Omitted)):
        return lambda deriv, accel, level, hard, law, P, comp: (deriv, accel, level, hard, law, P)
    return lambda deriv, accel, level, hard, law, P, comp: (deriv, accel, level, hard, law, P, comp, np.empty((1, 1)))


def applied(vf, x, u):
    r"""The applied force of the law's u: u itself without compensators (vf of 6 entries), else
    :math:`\mathrm{sat}(u + u_s(x, u))` at P[I_UMAX] (u unsaturated then). Compiled only (overload below):
    the choice is made when the kernel is typed, so a loop without compensators carries no call of them."""
    raise NotImplementedError("compiled only")


@overload(applied, inline="always")
def _applied(vf, x, u):
    if len(vf.types) == 6:
        return lambda vf, x, u: u

    def impl(vf, x, u):
        P = vf[5]
        return _saturate(u + vf[6](x, u, 0.0, 0.0, P, vf[7], -1), P[I_UMAX])

    return impl


def comp_rates(vf, x, u, F, K, s):
    """The compensators' state rates into row s of K (nothing without compensators); compiled only."""
    raise NotImplementedError("compiled only")


@overload(comp_rates, inline="always")
def _comp_rates(vf, x, u, F, K, s):
    if len(vf.types) == 6:
        return lambda vf, x, u, F, K, s: None

    def impl(vf, x, u, F, K, s):
        vf[6](x, 0.0, u, F, vf[5], K, s)

    return impl


@numba.njit(inline="always")
def control(vf, x):
    r"""Applied force: the law's :math:`\mathrm{sat}(\pi(x_d))`, or with compensators
    :math:`\mathrm{sat}(u_c + u_s(x, u_c))` (:math:`u_c` the law's unsaturated demand)."""
    return applied(vf, x, law_control(vf[4], x))


@numba.njit(inline="always")
def stick_force(vf, x, acc):
    r"""Holding force and control at a stuck state (x[2] must be 0): :math:`F_{st} = a_0/(a_0 - a_1)`,
    :math:`a_0, a_1 = \ddot p` at F = 0, 1."""
    accel, P = vf[1], vf[5]
    u = control(vf, x)
    accel(x[1], x[3], u, 0.0, P, acc)
    a0 = acc[0]
    accel(x[1], x[3], u, 1.0, P, acc)
    return _holding(a0, acc[0]), u


@numba.njit(inline="always")
def rhs(vf, mode, x, acc, K, s):
    r"""K[s] = ẋ. Smooth: ``deriv(x, u(x))``. Hard: slip (mode ±1) with F = s L(v) + F_v v, or
    stick (mode 0) with ṗ = v̇ = 0 and F = F_st (the control sees v = 0)."""
    deriv, accel, level, hard, P = vf[0], vf[1], vf[2], vf[3], vf[5]
    if not hard:
        u = control(vf, x)
        deriv(x, u, P, K, s)
        comp_rates(vf, x, u, 0.0, K, s)  # the compensators' rates (F from x)
        return
    if mode == 0:
        v0 = x[2]
        x[2] = 0.0
        Fst, u = stick_force(vf, x, acc)
        accel(x[1], x[3], u, Fst, P, acc)
        comp_rates(vf, x, u, Fst, K, s)  # the compensators see v = 0 and the holding force, as in the scipy engine
        x[2] = v0
        K[s, 0] = 0.0
        K[s, 1] = x[3]
        K[s, 2] = 0.0
        K[s, 3] = acc[1]
    else:
        u = control(vf, x)
        F = mode * level(x[2], P) + P[I_FV] * x[2]
        accel(x[1], x[3], u, F, P, acc)
        comp_rates(vf, x, u, F, K, s)
        K[s, 0] = x[2]
        K[s, 1] = x[3]
        K[s, 2] = acc[0]
        K[s, 3] = acc[1]


@numba.njit
def breakaway(vf):
    """Break-away force :math:`F_{break} = L(0)` (F_c, or F_s for the Stribeck curve)."""
    return vf[2](0.0, vf[5])
