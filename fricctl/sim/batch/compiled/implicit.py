r"""The implicit row integrator: Rodas4 (:mod:`.rodas`) for stiff smooth-friction loops, rows on threads.

For LuGre with realistic bristles (σ0 = 10⁵–10⁶ N/m) the explicit Dormand–Prince step is bounded by the
bristle dynamics (eigenvalues of order σ0|v|/g(v) and :math:`\sqrt{\sigma_0/M}`), not by the motion a user
studies; an L-stable linearly implicit method takes steps set by accuracy alone (docs/solvers.md).

Per row, as :mod:`.engine` does for the explicit method: steps accepted when the RMS error norm of
:math:`k_6` is ≤ 1, next step :math:`h \cdot \min(6, \max(0.2, 0.9\,err^{-1/4}))`, at most ``hmax``, the last
one ending on :math:`t_{final}`; a non-finite step or a singular :math:`W` is retried at h/4 (outcomes
NONFINITE / SINGULAR below 1e-10 s); save points and the divergence bounds from the continuous extension;
the budgets and the Ctrl-C flag as in :mod:`.engine`. Counted per row: attempted steps, Jacobian
evaluations, LU factorisations. Smooth friction without compensators only (the kinds of
:mod:`.build`: ``smooth_rodas``); set-valued friction has the event-driven explicit kernel.
"""

from __future__ import annotations

import threading
import warnings

import numba
import numpy as np
from numba.core.errors import NumbaExperimentalFeatureWarning

import fricctl.sim.batch.compiled.cache  # noqa: F401  (numba cache keyed by content; before any @njit)
import fricctl.sim.batch.compiled.dopri as dopri  # noqa: PLR0402 (not through the package: no cycle)
import fricctl.sim.batch.compiled.rodas as rodas  # noqa: PLR0402
from fricctl.sim.batch.compiled.field import I_PREF, control, row_field
from fricctl.sim.batch.compiled.signature import IMPLICIT
from fricctl.sim.batch.compiled.outcomes import (
    BOUND_P,
    BOUND_THETA,
    INTERRUPTED,
    NONFINITE,
    SINGULAR,
    STEP_BUDGET,
    SUCCESS,
    UNDERFLOW,
)


@numba.njit
def integrate_row_rodas(b, deriv, accel, level, jac, rows, ctl, tol, limits, out, stop):
    X0, P, K, umax, thb, pb = rows
    ctrl, nd, zi, exps, coef = ctl
    rtol, atol, hmax, dts = tol
    n_save, max_steps, _max_events = limits
    out_x, out_u, _out_st, status, t_end, x_end, n_steps, _n_sw, n_jac, n_lu = out
    n = X0.shape[1]
    nx = max(nd, 1)
    buf = np.empty(5 * n + 2 + nx + 6 * n + 2 * n + n + n * (n + 1) + 2 * n * n)
    o = 0
    x = dopri.carve(buf, o, (n,))
    o += n
    xn = dopri.carve(buf, o, (n,))
    o += n
    xt = dopri.carve(buf, o, (n,))
    o += n
    g = dopri.carve(buf, o, (n,))
    o += n
    tmp = dopri.carve(buf, o, (n,))
    o += n
    acc = dopri.carve(buf, o, (2,))
    o += 2
    xd = dopri.carve(buf, o, (nx,))
    o += nx
    Ks = dopri.carve(buf, o, (6, n))
    o += 6 * n
    D = dopri.carve(buf, o, (2, n))
    o += 2 * n
    F = dopri.carve(buf, o, (1, n))
    o += n
    Jf = dopri.carve(buf, o, (n, n + 1))
    o += n * (n + 1)
    J = dopri.carve(buf, o, (n, n))
    o += n * n
    W = dopri.carve(buf, o, (n, n))
    piv = np.zeros(n, np.int64)
    out_x, out_u = dopri.unowned(out_x), dopri.unowned(out_u)
    for i in range(n):
        x[i] = X0[b, i]
    law = (ctrl, dopri.unowned(K[b]), nd, zi, dopri.unowned(exps), dopri.unowned(coef), umax[b], P[b, I_PREF], xd)
    # the explicit kernel's row tuple (field.row_field; accel and level: the unused placeholders, passed in as
    # arguments: a compiled function referenced as a global is a dynamic address numba cannot cache): the same field and law
    vf = row_field(deriv, accel, level, False, law, dopri.unowned(P[b]), None)
    for i in range(n):
        out_x[b, 0, i] = x[i]
    out_u[b, 0] = control(vf, x)
    st = SUCCESS
    t = 0.0
    h = min(hmax, 1e-3)
    steps = 0
    nj = 0
    nl = 0
    j = 1
    t_fin = (n_save - 1) * dts
    fresh = False  # J is that of the current x
    while j < n_save:
        last = False
        hh = h
        if t + hh >= t_fin - 1e-12 * dts:
            hh = t_fin - t
            last = True
        if not fresh:
            rodas.closed_loop_jacobian(vf, jac, x, Jf, g, J)
            nj += 1
            fresh = True
        steps += 1
        if steps > max_steps:
            st = STEP_BUDGET
            break
        if (steps & 1023) == 0 and stop[0] != 0:  # Ctrl-C / SIGTERM: back to Python within ~1024 steps
            st = INTERRUPTED
            break
        nl += 1
        if not rodas.lu_factor(J, hh, W, piv):
            if hh < 1e-10:
                st = SINGULAR
                break
            h = 0.25 * hh
            continue
        rodas.step(vf, x, hh, W, piv, Ks, xt, F, acc, xn)
        err = rodas.error_norm(x, xn, Ks, rtol, atol)
        if not np.isfinite(err) or not dopri.all_finite(xn):
            if hh < 1e-10:
                st = NONFINITE
                t = t + hh
                for i in range(n):
                    x[i] = xn[i]
                break
            h = 0.25 * hh
            continue
        if err > 1.0:
            h = hh * rodas.step_factor(err)
            if h < 1e-12:
                st = UNDERFLOW
                break
            continue
        rodas.dense_coefficients(Ks, D)
        t_new = t_fin if last else t + hh
        fc = rodas.first_crossing(x, xn, D, thb[b], pb[b], tmp)
        if fc <= 1.0:  # a divergence bound is crossed inside the step: stop there
            t_new = t + fc * hh
            rodas.dense(x, xn, D, fc, xt)  # the state at the crossing (xn stays the step's end: the extension needs it)
            st = BOUND_THETA if abs(xt[1]) >= thb[b] else BOUND_P
        j = rodas.fill_save(vf, b, x, xn, D, hh, t, t_new, j, dts, n_save, tmp, out_x, out_u)
        t = t_new
        for i in range(n):
            x[i] = xt[i] if st != SUCCESS else xn[i]
        fresh = False
        if st != SUCCESS:
            break
        if not last or hh >= h:
            h = min(hmax, hh * rodas.step_factor(err))
    status[b] = st
    t_end[b] = t
    n_steps[b] = steps
    n_jac[b] = nj
    n_lu[b] = nl
    for i in range(n):  # = x; the last use of buf, which owns the views
        x_end[b, i] = buf[i]


#: Signature of the entry point (:mod:`.signature`, the Jacobian in the fourth slot; compiled for it explicitly).
SIGNATURE = IMPLICIT


@numba.njit(nogil=True, cache=True)
def integrate_smooth_rodas(deriv, accel, level, jac, rows, ctl, tol, limits, out, stop, lo, hi):
    for b in range(lo, hi):
        integrate_row_rodas(b, deriv, accel, level, jac, rows, ctl, tol, limits, out, stop)


_LOCK = threading.Lock()


def compile_entry():
    """Compile (or load from numba's cache) the entry point for :data:`SIGNATURE`, once; nothing else may
    compile it afterwards (:func:`fricctl.sim.batch.compiled.engine.compile_entry`'s rule)."""
    k = integrate_smooth_rodas
    with _LOCK:
        if not k.overloads:
            with warnings.catch_warnings():  # numba calls first-class function types "experimental"
                warnings.simplefilter("ignore", NumbaExperimentalFeatureWarning)
                k.compile(SIGNATURE)
            k.disable_compile()
    return k


def is_loaded() -> bool:
    return bool(integrate_smooth_rodas.overloads)


__all__ = ["SIGNATURE", "compile_entry", "integrate_smooth_rodas", "is_loaded"]
