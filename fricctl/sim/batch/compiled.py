"""Compiled (numba) batch engine: adaptive Dormand–Prince 5(4) per row, rows in parallel threads.

See :mod:`fricctl.sim.batch` for the method; this module holds the kernels and their glue.
"""

from __future__ import annotations

import hashlib
from dataclasses import replace

import numpy as np

import fricctl.physics.friction as fr
from fricctl.errors import NotBatchable
from fricctl.physics.plant import CartPoleParams, cartpole_accel


# --------------------------------------------------------------------------- numba engine
#
# For smooth friction the per-row RK4 loop is compiled with numba. The compiled vector field is
# *generated* from the same fricctl.physics.plant / fricctl.physics.friction functions evaluated over sympy
# symbols (parameters symbolic too), then printed as Python source and jitted — so the physics
# still has a single definition. Hard (set-valued) friction uses the numpy engine above.

_PARAM_NAMES = ("M", "m", "l", "J", "g", "b_p", "F_c", "F_s", "v_s", "F_v", "sigma0", "sigma1",
                "a_p", "eps_p", "p_ref", "k_obs")
_KERNELS: dict = {}


def numba_available() -> bool:
    try:
        import numba  # noqa: F401
    except ImportError:  # pragma: no cover
        return False
    return True


def _generated_deriv_source(model: str, smoothing: fr.Smoothing, observer: bool) -> str:
    """Python source of ``deriv(x, u, P, out)`` for a smooth-friction cart-pole loop."""
    import sympy as sp
    from sympy.printing.pycode import pycode

    S = {n: sp.Symbol(f"P_{n}", real=True) for n in _PARAM_NAMES}
    p, th, v, om, z, zh, u = sp.symbols("x_p x_th x_v x_om x_z x_zh u_in", real=True)
    cp = CartPoleParams(M=S["M"], m=S["m"], l=S["l"], J=S["J"], g=S["g"], b_p=S["b_p"])
    sm = replace(smoothing, a=S["a_p"] if smoothing.sign != "exact" else smoothing.a,
                 eps=S["eps_p"] if smoothing.abs != "exact" else smoothing.eps)
    fp = fr.FrictionParams(model=model, F_c=S["F_c"], F_s=S["F_s"], v_s=S["v_s"], F_v=S["F_v"],
                           sigma0=S["sigma0"], sigma1=S["sigma1"], smoothing=sm)
    if fp.is_set_valued:
        raise NotBatchable("set-valued friction has no smooth vector field")
    F = fr.friction_force(v, z, fp, fr.SYMPY) if model != "none" else sp.Integer(0)
    pdd, thdd = cartpole_accel(th, om, u, F, cp, fr.SYMPY)
    exprs = [v, om, pdd, thdd]
    if model == "lugre":
        exprs.append(fr.lugre_zdot(v, z, fp, fr.SYMPY))
    if observer:
        exprs.append(fr.lugre_zdot(v, zh, fp, fr.SYMPY) - S["k_obs"] * (p - S["p_ref"]))
    exprs = [sp.sympify(e) for e in exprs]
    repl, red = sp.cse(exprs, symbols=sp.numbered_symbols("c_"))
    xs = ["x_p", "x_th", "x_v", "x_om"] + (["x_z"] if model == "lugre" else []) + (["x_zh"] if observer else [])
    lines = ["def deriv(x, u_in, P, out):"]
    lines += [f"    {name} = x[{i}]" for i, name in enumerate(xs)]
    lines += [f"    P_{n} = P[{i}]" for i, n in enumerate(_PARAM_NAMES)]
    for s, e in repl:
        lines.append(f"    {s} = {pycode(e)}")
    for i, e in enumerate(red):
        lines.append(f"    out[{i}] = {pycode(e)}")
    return "\n".join(lines) + "\n"


#: Dormand–Prince continuous extension and bound-crossing search, shared by both kernel templates
_DP5_DENSE = """
@numba.njit(cache=True)
def dense(x, hh, th, K1, K2, K3, K4, K5, K6, K7, out):
    # Dormand-Prince continuous extension (the P matrix of scipy's RK45): x(t + th hh)
    t1 = th
    t2 = th * th
    t3 = t2 * th
    t4 = t3 * th
    b1 = t1 - 2.8535800653862835 * t2 + 3.0717434641059005 * t3 - 1.1270175653862835 * t4
    b3 = 4.023133379230305 * t2 - 6.249321565289 * t3 + 2.675424484351598 * t4
    b4 = -3.7324019615885042 * t2 + 10.068970589843675 * t3 - 5.685526961588504 * t4
    b5 = 2.5548038301849423 * t2 - 6.399112377351017 * t3 + 3.5219323679207912 * t4
    b6 = -1.3744241142186024 * t2 + 3.272657752246729 * t3 - 1.7672812570757455 * t4
    b7 = 1.3824689317781436 * t2 - 3.764937863556287 * t3 + 2.382468931778144 * t4
    for i in range(x.shape[0]):
        out[i] = x[i] + hh * (b1 * K1[i] + b3 * K3[i] + b4 * K4[i] + b5 * K5[i] + b6 * K6[i] + b7 * K7[i])


@numba.njit(cache=True)
def first_crossing(x, hh, K1, K2, K3, K4, K5, K6, K7, thb, pb, tmp):
    # fraction th in (0, 1] of the step where |theta| = thb or |p| = pb first (bisection on the
    # continuous extension); 2.0 when neither bound is reached at the end of the step
    dense(x, hh, 1.0, K1, K2, K3, K4, K5, K6, K7, tmp)
    if abs(tmp[1]) < thb and abs(tmp[0]) < pb:
        return 2.0
    lo, hi = 0.0, 1.0
    for it in range(50):
        mid = 0.5 * (lo + hi)
        dense(x, hh, mid, K1, K2, K3, K4, K5, K6, K7, tmp)
        if abs(tmp[1]) >= thb or abs(tmp[0]) >= pb:
            hi = mid
        else:
            lo = mid
    return hi
"""


_KERNEL_TEMPLATE = """
import math
import numba
import numpy as np

{deriv}

{dp5}
@numba.njit(cache=True)
def xd_of(x, i, p_ref, nd, observer):
    if i == 0:
        return x[0] - p_ref
    if i == 4 and observer:
        return x[5]
    return x[i]


@numba.njit(cache=True)
def control(x, P, ctrl, K, nd, observer, exps, coef, umax):
    if ctrl == 0:
        return 0.0
    u = 0.0
    if ctrl == 1:
        for i in range(nd):
            u += K[i] * xd_of(x, i, P[14], nd, observer)
    else:
        for k in range(coef.shape[0]):
            term = coef[k]
            for i in range(nd):
                e = exps[k, i]
                if e > 0:
                    term *= xd_of(x, i, P[14], nd, observer) ** e
            u += term
    if u > umax:
        u = umax
    elif u < -umax:
        u = -umax
    return u


@numba.njit(cache=True)
def rhs(x, P, ctrl, K, nd, observer, exps, coef, ub, out):
    deriv(x, control(x, P, ctrl, K, nd, observer, exps, coef, ub), P, out)


@numba.njit(cache=True)
def integrate_row(b, X0, P, K, umax, thb, pb, rtol, atol, hmax, dts, n_save, max_steps, ctrl, nd, observer,
                  exps, coef, out_x, out_u, status, t_end, x_end, n_steps):
    # Dormand-Prince 5(4), local extrapolation, FSAL; steps end exactly on the save grid
    n = X0.shape[1]
    x = X0[b].copy()
    K1 = np.empty(n); K2 = np.empty(n); K3 = np.empty(n); K4 = np.empty(n)
    K5 = np.empty(n); K6 = np.empty(n); K7 = np.empty(n); xt = np.empty(n); xn = np.empty(n)
    Pb = P[b]
    Kb = K[b]
    ub = umax[b]
    for i in range(n):
        out_x[b, 0, i] = x[i]
    out_u[b, 0] = control(x, Pb, ctrl, Kb, nd, observer, exps, coef, ub)
    rhs(x, Pb, ctrl, Kb, nd, observer, exps, coef, ub, K1)
    st = 0
    t = 0.0
    h = min(hmax, 1e-3)
    steps = 0
    j = 1
    while j < n_save:
        t_fin = (n_save - 1) * dts
        last = False
        hh = h
        if t + hh >= t_fin - 1e-12 * dts:
            hh = t_fin - t
            last = True
        for i in range(n):
            xt[i] = x[i] + hh * (0.2 * K1[i])
        rhs(xt, Pb, ctrl, Kb, nd, observer, exps, coef, ub, K2)
        for i in range(n):
            xt[i] = x[i] + hh * (3.0 / 40.0 * K1[i] + 9.0 / 40.0 * K2[i])
        rhs(xt, Pb, ctrl, Kb, nd, observer, exps, coef, ub, K3)
        for i in range(n):
            xt[i] = x[i] + hh * (44.0 / 45.0 * K1[i] - 56.0 / 15.0 * K2[i] + 32.0 / 9.0 * K3[i])
        rhs(xt, Pb, ctrl, Kb, nd, observer, exps, coef, ub, K4)
        for i in range(n):
            xt[i] = x[i] + hh * (19372.0 / 6561.0 * K1[i] - 25360.0 / 2187.0 * K2[i] + 64448.0 / 6561.0 * K3[i]
                                 - 212.0 / 729.0 * K4[i])
        rhs(xt, Pb, ctrl, Kb, nd, observer, exps, coef, ub, K5)
        for i in range(n):
            xt[i] = x[i] + hh * (9017.0 / 3168.0 * K1[i] - 355.0 / 33.0 * K2[i] + 46732.0 / 5247.0 * K3[i]
                                 + 49.0 / 176.0 * K4[i] - 5103.0 / 18656.0 * K5[i])
        rhs(xt, Pb, ctrl, Kb, nd, observer, exps, coef, ub, K6)
        for i in range(n):
            xn[i] = x[i] + hh * (35.0 / 384.0 * K1[i] + 500.0 / 1113.0 * K3[i] + 125.0 / 192.0 * K4[i]
                                 - 2187.0 / 6784.0 * K5[i] + 11.0 / 84.0 * K6[i])
        rhs(xn, Pb, ctrl, Kb, nd, observer, exps, coef, ub, K7)
        err = 0.0
        finite = True
        for i in range(n):
            e = hh * (71.0 / 57600.0 * K1[i] - 71.0 / 16695.0 * K3[i] + 71.0 / 1920.0 * K4[i]
                      - 17253.0 / 339200.0 * K5[i] + 22.0 / 525.0 * K6[i] - 1.0 / 40.0 * K7[i])
            sc = atol + rtol * max(abs(x[i]), abs(xn[i]))
            err += (e / sc) ** 2
            if not np.isfinite(xn[i]):
                finite = False
        err = math.sqrt(err / n)
        steps += 1
        if steps > max_steps:
            st = 4
            break
        if not finite or not np.isfinite(err):
            if hh < 1e-10:
                st = 3
                t = t + hh
                for i in range(n):
                    x[i] = xn[i]
                break
            h = 0.25 * hh
            continue
        if err > 1.0:
            h = hh * max(0.2, 0.9 * err ** -0.2)
            if h < 1e-12:
                st = 5
                break
            continue
        # accept; save points inside the step come from the continuous extension
        t_new = t_fin if last else t + hh
        fc = first_crossing(x, hh, K1, K2, K3, K4, K5, K6, K7, thb[b], pb[b], xt)
        if fc <= 1.0:  # a divergence bound is crossed inside the step: stop there
            t_new = t + fc * hh
            dense(x, hh, fc, K1, K2, K3, K4, K5, K6, K7, xn)
            st = 1 if abs(xn[1]) >= thb[b] else 2
        while j < n_save and j * dts <= t_new + 1e-12 * dts:
            dense(x, hh, (j * dts - t) / hh, K1, K2, K3, K4, K5, K6, K7, xt)
            for i in range(n):
                out_x[b, j, i] = xt[i]
            out_u[b, j] = control(xt, Pb, ctrl, Kb, nd, observer, exps, coef, ub)
            j += 1
        t = t_new
        for i in range(n):
            x[i] = xn[i]
            K1[i] = K7[i]
        if st != 0:
            break
        fac = 5.0 if err == 0.0 else min(5.0, max(0.2, 0.9 * err ** -0.2))
        if not last or hh >= h:
            h = min(hmax, hh * fac)
    status[b] = st
    t_end[b] = t
    n_steps[b] = steps
    for i in range(n):
        x_end[b, i] = x[i]


@numba.njit(parallel=True, cache=True)
def integrate(X0, P, K, umax, thb, pb, rtol, atol, hmax, dts, n_save, max_steps, ctrl, nd, observer, exps, coef,
              out_x, out_u, status, t_end, x_end, n_steps):
    for b in numba.prange(X0.shape[0]):
        integrate_row(b, X0, P, K, umax, thb, pb, rtol, atol, hmax, dts, n_save, max_steps, ctrl, nd, observer,
                      exps, coef, out_x, out_u, status, t_end, x_end, n_steps)
"""


def _generated_hard_source(model: str) -> str:
    """Python source of ``accel(th, om, u, F, P, out)`` and ``level(v, P)`` (hard friction), generated
    from fricctl.physics.plant.cartpole_accel and fricctl.physics.friction.stribeck_level over sympy."""
    import sympy as sp
    from sympy.printing.pycode import pycode

    S = {n: sp.Symbol(f"P_{n}", real=True) for n in _PARAM_NAMES}
    th, om, u, F, v = sp.symbols("x_th x_om u_in F_in x_v", real=True)
    cp = CartPoleParams(M=S["M"], m=S["m"], l=S["l"], J=S["J"], g=S["g"], b_p=S["b_p"])
    fp = fr.FrictionParams(model=model, F_c=S["F_c"], F_s=S["F_s"], v_s=S["v_s"], F_v=S["F_v"],
                           sigma0=S["sigma0"], sigma1=S["sigma1"])
    pdd, thdd = cartpole_accel(th, om, u, F, cp, fr.SYMPY)
    L = sp.sympify(fr.stribeck_level(v, fp, fr.SYMPY))
    unpack = [f"    P_{n} = P[{i}]" for i, n in enumerate(_PARAM_NAMES)]
    repl, red = sp.cse([pdd, thdd], symbols=sp.numbered_symbols("c_"))
    lines = ["@numba.njit(cache=True)", "def accel(x_th, x_om, u_in, F_in, P, out):"] + unpack
    lines += [f"    {a} = {pycode(e)}" for a, e in repl]
    lines += [f"    out[0] = {pycode(red[0])}", f"    out[1] = {pycode(red[1])}", "",
              "@numba.njit(cache=True)", "def level(x_v, P):"] + unpack + [f"    return {pycode(L)}", ""]
    return "\n".join(lines) + "\n"


_HARD_TEMPLATE = """
import math
import numba
import numpy as np

{gen}

{dp5}
@numba.njit(cache=True)
def control(x, P, ctrl, K, nd, exps, coef, umax):
    if ctrl == 0:
        return 0.0
    u = 0.0
    if ctrl == 1:
        u = K[0] * (x[0] - P[14])
        for i in range(1, nd):
            u += K[i] * x[i]
    else:
        for k in range(coef.shape[0]):
            term = coef[k]
            for i in range(nd):
                e = exps[k, i]
                if e > 0:
                    xi = x[0] - P[14] if i == 0 else x[i]
                    term *= xi ** e
            u += term
    if u > umax:
        u = umax
    elif u < -umax:
        u = -umax
    return u


@numba.njit(cache=True)
def stick_force(x, P, ctrl, K, nd, exps, coef, umax, acc):
    # x[2] must be 0; F_st = a0 / (a0 - a1), a0 = p''(F=0), a1 = p''(F=1)
    u = control(x, P, ctrl, K, nd, exps, coef, umax)
    accel(x[1], x[3], u, 0.0, P, acc)
    a0 = acc[0]
    accel(x[1], x[3], u, 1.0, P, acc)
    return a0 / (a0 - acc[0]), u


@numba.njit(cache=True)
def rhs(x, mode, P, ctrl, K, nd, exps, coef, umax, acc, out):
    if mode == 0:
        v0 = x[2]
        x[2] = 0.0
        Fst, u = stick_force(x, P, ctrl, K, nd, exps, coef, umax, acc)
        accel(x[1], x[3], u, Fst, P, acc)
        x[2] = v0
        out[0] = 0.0
        out[1] = x[3]
        out[2] = 0.0
        out[3] = acc[1]
    else:
        u = control(x, P, ctrl, K, nd, exps, coef, umax)
        F = mode * level(x[2], P) + P[9] * x[2]
        accel(x[1], x[3], u, F, P, acc)
        out[0] = x[2]
        out[1] = x[3]
        out[2] = acc[0]
        out[3] = acc[1]


@numba.njit(cache=True)
def dp5(x, K1, hh, mode, P, ctrl, K, nd, exps, coef, umax, acc, W, xn, K7, rtol, atol):
    # one Dormand-Prince 5(4) step from x (K1 = f(x)); returns the RMS error norm; xn, K7 = f(xn)
    n = x.shape[0]
    K2 = W[0]; K3 = W[1]; K4 = W[2]; K5 = W[3]; K6 = W[4]; xt = W[5]
    for i in range(n):
        xt[i] = x[i] + hh * (0.2 * K1[i])
    rhs(xt, mode, P, ctrl, K, nd, exps, coef, umax, acc, K2)
    for i in range(n):
        xt[i] = x[i] + hh * (3.0 / 40.0 * K1[i] + 9.0 / 40.0 * K2[i])
    rhs(xt, mode, P, ctrl, K, nd, exps, coef, umax, acc, K3)
    for i in range(n):
        xt[i] = x[i] + hh * (44.0 / 45.0 * K1[i] - 56.0 / 15.0 * K2[i] + 32.0 / 9.0 * K3[i])
    rhs(xt, mode, P, ctrl, K, nd, exps, coef, umax, acc, K4)
    for i in range(n):
        xt[i] = x[i] + hh * (19372.0 / 6561.0 * K1[i] - 25360.0 / 2187.0 * K2[i] + 64448.0 / 6561.0 * K3[i]
                             - 212.0 / 729.0 * K4[i])
    rhs(xt, mode, P, ctrl, K, nd, exps, coef, umax, acc, K5)
    for i in range(n):
        xt[i] = x[i] + hh * (9017.0 / 3168.0 * K1[i] - 355.0 / 33.0 * K2[i] + 46732.0 / 5247.0 * K3[i]
                             + 49.0 / 176.0 * K4[i] - 5103.0 / 18656.0 * K5[i])
    rhs(xt, mode, P, ctrl, K, nd, exps, coef, umax, acc, K6)
    for i in range(n):
        xn[i] = x[i] + hh * (35.0 / 384.0 * K1[i] + 500.0 / 1113.0 * K3[i] + 125.0 / 192.0 * K4[i]
                             - 2187.0 / 6784.0 * K5[i] + 11.0 / 84.0 * K6[i])
    rhs(xn, mode, P, ctrl, K, nd, exps, coef, umax, acc, K7)
    err = 0.0
    for i in range(n):
        e = hh * (71.0 / 57600.0 * K1[i] - 71.0 / 16695.0 * K3[i] + 71.0 / 1920.0 * K4[i]
                  - 17253.0 / 339200.0 * K5[i] + 22.0 / 525.0 * K6[i] - 1.0 / 40.0 * K7[i])
        sc = atol + rtol * max(abs(x[i]), abs(xn[i]))
        err += (e / sc) ** 2
    return math.sqrt(err / n)


@numba.njit(cache=True)
def event_fn(x, mode, P, ctrl, K, nd, exps, coef, umax, acc):
    # slip: s v (a zero crossing ends the slip); stick: |F_st| - F_break (positive: break away)
    if mode != 0:
        return mode * x[2]
    v0 = x[2]
    x[2] = 0.0
    Fst, u = stick_force(x, P, ctrl, K, nd, exps, coef, umax, acc)
    x[2] = v0
    return abs(Fst) - level(0.0, P)


@numba.njit(cache=True)
def resolve(x, P, ctrl, K, nd, exps, coef, umax, acc):
    # set-valued friction at v = 0: stick iff |F_st| <= F_break, else slip towards sign(F_st)
    if x[2] > 0.0:
        return 1
    if x[2] < 0.0:
        return -1
    Fst, u = stick_force(x, P, ctrl, K, nd, exps, coef, umax, acc)
    if abs(Fst) <= level(0.0, P):
        return 0
    return 1 if Fst > 0 else -1


@numba.njit(cache=True)
def integrate_row(b, X0, P, K, umax, thb, pb, rtol, atol, hmax, dts, n_save, max_steps, max_events, ctrl, nd,
                  exps, coef, out_x, out_u, out_st, status, t_end, x_end, n_steps, n_sw):
    n = X0.shape[1]
    x = X0[b].copy()
    K1 = np.empty(n); K7 = np.empty(n); xn = np.empty(n); xe = np.empty(n); Ke = np.empty(n)
    W = np.empty((6, n))
    acc = np.empty(2)
    Pb = P[b]; Kb = K[b]; ub = umax[b]
    mode = resolve(x, Pb, ctrl, Kb, nd, exps, coef, ub, acc)
    for i in range(n):
        out_x[b, 0, i] = x[i]
    out_u[b, 0] = control(x, Pb, ctrl, Kb, nd, exps, coef, ub)
    out_st[b, 0] = mode == 0
    rhs(x, mode, Pb, ctrl, Kb, nd, exps, coef, ub, acc, K1)
    st = 0
    t = 0.0
    h = min(hmax, 1e-3)
    steps = 0
    sw = 0
    j = 1
    while j < n_save:
        t_fin = (n_save - 1) * dts
        last = False
        hh = h
        if t + hh >= t_fin - 1e-12 * dts:
            hh = t_fin - t
            last = True
        err = dp5(x, K1, hh, mode, Pb, ctrl, Kb, nd, exps, coef, ub, acc, W, xn, K7, rtol, atol)
        steps += 1
        if steps > max_steps:
            st = 4
            break
        if not np.isfinite(err):
            if hh < 1e-10:
                st = 3
                break
            h = 0.25 * hh
            continue
        if err > 1.0:
            h = hh * max(0.2, 0.9 * err ** -0.2)
            if h < 1e-12:
                st = 5
                break
            continue
        g0 = event_fn(x, mode, Pb, ctrl, Kb, nd, exps, coef, ub, acc)
        g1 = event_fn(xn, mode, Pb, ctrl, Kb, nd, exps, coef, ub, acc)
        crossed = (mode != 0 and g1 <= 0.0) or (mode == 0 and g1 > 0.0)
        if crossed:
            # locate the event by the secant (Illinois) method on the step length
            lo, hi, glo, ghi = 0.0, hh, g0, g1
            tau = hh
            for it in range(40):
                tau = hi - ghi * (hi - lo) / (ghi - glo) if ghi != glo else 0.5 * (lo + hi)
                if tau <= lo or tau >= hi:
                    tau = 0.5 * (lo + hi)
                dp5(x, K1, tau, mode, Pb, ctrl, Kb, nd, exps, coef, ub, acc, W, xe, Ke, rtol, atol)
                ge = event_fn(xe, mode, Pb, ctrl, Kb, nd, exps, coef, ub, acc)
                same = (mode != 0 and ge > 0.0) or (mode == 0 and ge <= 0.0)
                if same:
                    lo, glo = tau, ge
                    ghi *= 0.5
                else:
                    hi, ghi = tau, ge
                    glo *= 0.5
                if hi - lo <= 1e-12 + 1e-10 * hh:
                    break
            dp5(x, K1, hi, mode, Pb, ctrl, Kb, nd, exps, coef, ub, acc, W, xe, Ke, rtol, atol)
            while j < n_save and j * dts <= t + hi + 1e-12 * dts:
                dense(x, hi, (j * dts - t) / hi, K1, W[0], W[1], W[2], W[3], W[4], Ke, W[5])
                for i in range(n):
                    out_x[b, j, i] = W[5, i]
                out_u[b, j] = control(W[5], Pb, ctrl, Kb, nd, exps, coef, ub)
                out_st[b, j] = mode == 0
                j += 1
            t = t + hi
            for i in range(n):
                x[i] = xe[i]
            if mode != 0:
                x[2] = 0.0  # the slip ended at v = 0
            else:
                x[2] = 0.0
            new = resolve(x, Pb, ctrl, Kb, nd, exps, coef, ub, acc)
            if mode == 0 and new == 0:  # numerically at the threshold: break away towards sign(F_st)
                Fst, u = stick_force(x, Pb, ctrl, Kb, nd, exps, coef, ub, acc)
                new = 1 if Fst > 0 else -1
            if new != mode:
                sw += 1
            mode = new
            rhs(x, mode, Pb, ctrl, Kb, nd, exps, coef, ub, acc, K1)
            if sw > max_events:
                st = 6
                break
            continue
        t_new = t_fin if last else t + hh
        fc = first_crossing(x, hh, K1, W[0], W[1], W[2], W[3], W[4], K7, thb[b], pb[b], W[5])
        if fc <= 1.0:  # a divergence bound is crossed inside the step: stop there
            t_new = t + fc * hh
            dense(x, hh, fc, K1, W[0], W[1], W[2], W[3], W[4], K7, xn)
            st = 1 if abs(xn[1]) >= thb[b] else 2
        while j < n_save and j * dts <= t_new + 1e-12 * dts:
            dense(x, hh, (j * dts - t) / hh, K1, W[0], W[1], W[2], W[3], W[4], K7, W[5])
            for i in range(n):
                out_x[b, j, i] = W[5, i]
            out_u[b, j] = control(W[5], Pb, ctrl, Kb, nd, exps, coef, ub)
            out_st[b, j] = mode == 0
            j += 1
        t = t_new
        for i in range(n):
            x[i] = xn[i]
            K1[i] = K7[i]
        if st != 0:
            break
        fac = 5.0 if err == 0.0 else min(5.0, max(0.2, 0.9 * err ** -0.2))
        if not last or hh >= h:
            h = min(hmax, hh * fac)
    status[b] = st
    t_end[b] = t
    n_steps[b] = steps
    n_sw[b] = sw
    for i in range(n):
        x_end[b, i] = x[i]


@numba.njit(parallel=True, cache=True)
def integrate(X0, P, K, umax, thb, pb, rtol, atol, hmax, dts, n_save, max_steps, max_events, ctrl, nd, exps, coef,
              out_x, out_u, out_st, status, t_end, x_end, n_steps, n_sw):
    for b in numba.prange(X0.shape[0]):
        integrate_row(b, X0, P, K, umax, thb, pb, rtol, atol, hmax, dts, n_save, max_steps, max_events, ctrl, nd,
                      exps, coef, out_x, out_u, out_st, status, t_end, x_end, n_steps, n_sw)
"""


def _kernel_dir():
    import os
    from pathlib import Path

    d = Path(os.environ.get("FRICCTL_CACHE", Path.home() / ".cache" / "fricctl")) / "kernels"
    d.mkdir(parents=True, exist_ok=True)
    return d


def _kernel(model: str, smoothing: fr.Smoothing, observer: bool, hard: bool = False):
    """Compiled integrator for one structure. The generated module is written to
    ``~/.cache/fricctl/kernels/<hash>.py`` (``$FRICCTL_CACHE``) so numba's on-disk cache
    compiles it once per machine, not once per process."""
    key = (model, smoothing, observer, hard)
    if key in _KERNELS:
        return _KERNELS[key]
    import importlib
    import os

    if hard:
        src = _HARD_TEMPLATE.format(gen=_generated_hard_source(model), dp5=_DP5_DENSE)
    else:
        src = _KERNEL_TEMPLATE.format(deriv="@numba.njit(cache=True)\n" + _generated_deriv_source(model, smoothing, observer),
                                      dp5=_DP5_DENSE)
    digest = hashlib.sha256(src.encode()).hexdigest()[:16]
    path = _kernel_dir() / f"k_{digest}.py"
    if not path.exists():
        tmp = path.with_name(f"{path.name}.tmp-{os.getpid()}")
        tmp.write_text(src)
        os.replace(tmp, path)
    import sys

    # numba's cache must be able to re-import the module by name, so the folder goes on sys.path
    if str(path.parent) not in sys.path:
        sys.path.append(str(path.parent))
    mod = importlib.import_module(path.stem)
    _KERNELS[key] = mod.integrate
    return mod.integrate


def _policy_table(policy, nd: int):
    """Monomial table (exponents (M, n) int, coefficients (M,)) of a NOC policy from its public
    ``u_terms``; checked against ``policy(x)`` at random states (NotBatchable if they differ)."""
    terms = list(policy.u_terms.values())
    exps = np.ascontiguousarray(np.vstack([np.asarray(t.exponents, np.int64) for t in terms]))
    coef = np.ascontiguousarray(np.concatenate([np.asarray(t.coeffs, float).reshape(len(t.exponents), -1)[:, 0]
                                                for t in terms]))
    if exps.shape[1] != nd:
        raise NotBatchable(f"NOC policy has {exps.shape[1]} states, expected {nd}")
    x = np.random.default_rng(1).uniform(-0.3, 0.3, (8, nd))
    mine = (np.prod(x[:, None, :] ** exps[None], axis=2) @ coef)
    ref = np.asarray(policy(x), float).reshape(8, -1)[:, 0]
    if not np.allclose(mine, ref, rtol=1e-9, atol=1e-12):
        raise NotBatchable("NOC policy table does not reproduce policy(x)")
    return exps, coef


def _run_batch_numba(loop, dts: float, n_save: int, T: float, rtol: float, atol: float, hmax: float,
                     max_steps: int = 2_000_000):
    R = loop.rows
    B, n = loop.B, loop.n
    cols = [R.cp.M, R.cp.m, R.cp.l, R.cp.J, R.cp.g, R.cp.b_p, R.fp.F_c, R.fp.F_s, R.fp.v_s, R.fp.F_v,
            R.fp.sigma0, R.fp.sigma1, np.full(B, float(loop.smoothing.a)), np.full(B, float(loop.smoothing.eps)),
            R.p_ref, R.k_obs]
    P = np.ascontiguousarray(np.stack([np.broadcast_to(np.asarray(c, float), (B,)) for c in cols], axis=1))
    X0 = np.ascontiguousarray(loop.initial_state().T)
    nd = loop.n_design
    if loop.ctrl_kind == "none":
        ctrl, K = 0, np.zeros((B, 1))
    elif loop.policy is not None:
        ctrl, K = 2, np.zeros((B, nd))
    else:
        ctrl, K = 1, np.ascontiguousarray(R.K.T)
    if ctrl == 2:
        exps, coef = _policy_table(loop.policy, nd)
    else:
        exps, coef = np.zeros((1, max(nd, 1)), np.int64), np.zeros(1)
    kern = _kernel(loop.model, loop.smoothing, loop.observer)
    out_x = np.full((B, n_save, n), np.nan)
    out_u = np.full((B, n_save), np.nan)
    status = np.zeros(B, np.int64)
    t_end = np.zeros(B)
    x_end = np.zeros((B, n))
    n_steps = np.zeros(B, np.int64)
    kern(X0, P, K, R.u_max.astype(float), R.theta_bound.astype(float), R.pos_bound.astype(float), float(rtol),
         float(atol), float(hmax), float(dts), int(n_save), int(max_steps), int(ctrl), int(max(nd, 1)),
         bool(loop.observer), exps, coef, out_x, out_u, status, t_end, x_end, n_steps)
    st_names, msgs = [], []
    for b in range(B):
        s = int(status[b])
        if s == 0:
            st_names.append("success"); msgs.append("reached t_final")  # noqa: E702
            t_end[b] = T
        elif s == 3:
            st_names.append("nonfinite"); msgs.append(f"non-finite state at t = {t_end[b]:.6g} s")  # noqa: E702
        elif s == 1:
            st_names.append("diverged"); msgs.append(f"|theta| reached the bound {R.theta_bound[b]:g} at t = {t_end[b]:.4g} s")  # noqa: E702
        elif s == 2:
            st_names.append("diverged"); msgs.append(f"|p| reached the bound {R.pos_bound[b]:g} at t = {t_end[b]:.4g} s")  # noqa: E702
        elif s == 4:
            st_names.append("failed"); msgs.append(f"step budget of {max_steps} exhausted at t = {t_end[b]:.4g} s")  # noqa: E702
        else:
            st_names.append("failed"); msgs.append(f"step size underflow at t = {t_end[b]:.4g} s")  # noqa: E702
    return out_x, out_u, st_names, msgs, t_end, x_end, n_steps


def _run_batch_numba_hard(loop, dts: float, n_save: int, T: float, rtol: float, atol: float, hmax: float,
                          max_steps: int = 2_000_000):
    """Hard friction, compiled: per row DP5 between events, events located by the Illinois method."""
    R = loop.rows
    B, n = loop.B, loop.n
    cols = [R.cp.M, R.cp.m, R.cp.l, R.cp.J, R.cp.g, R.cp.b_p, R.fp.F_c, R.fp.F_s, R.fp.v_s, R.fp.F_v,
            R.fp.sigma0, R.fp.sigma1, np.zeros(B), np.zeros(B), R.p_ref, R.k_obs]
    P = np.ascontiguousarray(np.stack([np.broadcast_to(np.asarray(c, float), (B,)) for c in cols], axis=1))
    X0 = np.ascontiguousarray(loop.initial_state().T)
    nd = loop.n_design
    if loop.ctrl_kind == "none":
        ctrl, K = 0, np.zeros((B, 1))
    elif loop.policy is not None:
        ctrl, K = 2, np.zeros((B, nd))
    else:
        ctrl, K = 1, np.ascontiguousarray(R.K.T)
    if ctrl == 2:
        exps, coef = _policy_table(loop.policy, nd)
    else:
        exps, coef = np.zeros((1, max(nd, 1)), np.int64), np.zeros(1)
    kern = _kernel(loop.model, loop.smoothing, False, hard=True)
    out_x = np.full((B, n_save, n), np.nan)
    out_u = np.full((B, n_save), np.nan)
    out_st = np.zeros((B, n_save), np.bool_)
    status = np.zeros(B, np.int64)
    t_end = np.zeros(B)
    x_end = np.zeros((B, n))
    n_steps = np.zeros(B, np.int64)
    n_sw = np.zeros(B, np.int64)
    max_events = int(min(c.simulation.max_events for c in loop.cfgs))
    kern(X0, P, K, R.u_max.astype(float), R.theta_bound.astype(float), R.pos_bound.astype(float), float(rtol),
         float(atol), float(hmax), float(dts), int(n_save), int(max_steps), max_events, int(ctrl), int(max(nd, 1)),
         exps, coef, out_x, out_u, out_st, status, t_end, x_end, n_steps, n_sw)
    st_names, msgs = [], []
    for b in range(B):
        s = int(status[b])
        if s == 0:
            st_names.append("success"); msgs.append("reached t_final")  # noqa: E702
            t_end[b] = T
        elif s == 1:
            st_names.append("diverged"); msgs.append(f"|theta| reached the bound {R.theta_bound[b]:g} at t = {t_end[b]:.4g} s")  # noqa: E702
        elif s == 2:
            st_names.append("diverged"); msgs.append(f"|p| reached the bound {R.pos_bound[b]:g} at t = {t_end[b]:.4g} s")  # noqa: E702
        elif s == 3:
            st_names.append("nonfinite"); msgs.append(f"non-finite state at t = {t_end[b]:.6g} s")  # noqa: E702
        elif s == 6:
            st_names.append("event_budget"); msgs.append(f"more than {max_events} stick/slip switches by t = {t_end[b]:.4g} s")  # noqa: E702
        elif s == 4:
            st_names.append("failed"); msgs.append(f"step budget of {max_steps} exhausted at t = {t_end[b]:.4g} s")  # noqa: E702
        else:
            st_names.append("failed"); msgs.append(f"step size underflow at t = {t_end[b]:.4g} s")  # noqa: E702
    return out_x, out_u, out_st, st_names, msgs, t_end, x_end, n_steps, n_sw
