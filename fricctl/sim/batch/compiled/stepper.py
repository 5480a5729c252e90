r"""One Dormand–Prince 5(4) step of a row's closed loop, and the save-grid fill from its extension.

:func:`dp5_step` loops over the stages of :mod:`fricctl.sim.batch.compiled.tableau`: with
``K[0] = f(x)`` given, :math:`k_s = f(x + h \sum_{j<s} A_{sj} k_j)` for s = 1..5, then
:math:`x_{n+1} = x + h \sum_s B_s k_s`, :math:`k_6 = f(x_{n+1})`, and returns the RMS error norm of
:func:`fricctl.sim.batch.compiled.dopri.error_norm`.
"""

from __future__ import annotations

import numba

import fricctl.sim.batch.compiled.cache  # noqa: F401  (numba cache keyed by content; before any @njit)
import fricctl.sim.batch.compiled.dopri as dopri  # noqa: PLR0402 (not through the package: no cycle)
from fricctl.sim.batch.compiled.field import control, rhs


def _dp5_step(vf, mode, x, K, h, xt, xn, acc, rtol, atol):
    """Step of length h from x (``K[0] = f(x)``): xn, stages K[1..6], return the error norm."""
    for s in range(1, K.shape[0] - 1):
        dopri.stage_point(x, K, h, s, xt)
        rhs(vf, mode, xt, acc, K, s)
    dopri.solution(x, K, h, xn)
    rhs(vf, mode, xn, acc, K, K.shape[0] - 1)
    return dopri.error_norm(x, xn, K, h, rtol, atol)


#: the integrator's step, inlined into its loop (called, together with the field, a LuGre batch took 43 % more CPU)
dp5_step = numba.njit(inline="always")(_dp5_step)
#: the same step as a function of its own, for the event location (rare: at events only), where a copy
#: inlined at each of its two calls would cost compile time and no run time
dp5_step_called = numba.njit(_dp5_step)


@numba.njit
def fill_save(vf, mode, b, x, K, h, t, t_new, j, dts, n_save, bw, tmp, out_x, out_u, out_st):
    """Save points j·dts ≤ t_new (+1e-12 dts) of the step [t, t + h] from the continuous
    extension: state, control and the stuck flag. Returns the next unfilled index j."""
    while j < n_save and j * dts <= t_new + 1e-12 * dts:
        dopri.dense(x, K, h, (j * dts - t) / h, bw, tmp)
        for i in range(x.shape[0]):
            out_x[b, j, i] = tmp[i]
        out_u[b, j] = control(vf, tmp)
        out_st[b, j] = mode == 0
        j += 1
    return j
