r"""Event location inside an accepted step: the Illinois variant of regula falsi.

The event function g is evaluated on *redone* steps of length τ from the step's start (not on the
continuous extension), so the state at the located event is a full fifth-order step. With
:math:`g(0) = g_0` on the "before" side and :math:`g(h) = g_1` on the "after" side, each iteration
takes the secant point

.. math:: \tau = \tau_{hi} - g_{hi} \frac{\tau_{hi} - \tau_{lo}}{g_{hi} - g_{lo}}

(bisection if it falls outside the bracket), and halves the function value kept at the end that
did not move (Illinois), which converges superlinearly without the one-sided stall of plain regula
falsi. The iteration stops when the bracket is shorter than :math:`10^{-12} + 10^{-10} h` (at most
40 iterations).
"""

from __future__ import annotations

import numba

import fricctl.sim.batch.compiled.cache  # noqa: F401  (numba cache keyed by content; before any @njit)
from fricctl.sim.batch.compiled.stepper import dp5_step_called as dp5_step
from fricctl.sim.batch.compiled.stickslip import crossed, event_fn


@numba.njit
def locate(vf, mode, x, h, g0, g1, Ke, xt, xe, acc, rtol, atol):
    """Length τ* ∈ (0, h] of the step at which the event of ``mode`` happens (the "after" end of the
    final bracket). On return xe is the state after a step of τ* and Ke its stages (Ke[0] = f(x)
    on entry)."""
    lo, hi, glo, ghi = 0.0, h, g0, g1
    for it in range(40):
        tau = hi - ghi * (hi - lo) / (ghi - glo) if ghi != glo else 0.5 * (lo + hi)
        if tau <= lo or tau >= hi:
            tau = 0.5 * (lo + hi)
        dp5_step(vf, mode, x, Ke, tau, xt, xe, acc, rtol, atol)
        ge = event_fn(vf, mode, xe, acc)
        if not crossed(mode, ge):
            lo, glo = tau, ge
            ghi *= 0.5
        else:
            hi, ghi = tau, ge
            glo *= 0.5
        if hi - lo <= 1e-12 + 1e-10 * h:
            break
    dp5_step(vf, mode, x, Ke, hi, xt, xe, acc, rtol, atol)
    return hi
