r"""The compiled row integrator: adaptive Dormand–Prince 5(4), save grid, bounds, stick/slip events.

Each row b is integrated on its own (blocks of rows on threads: the entry points release the GIL,
:mod:`fricctl.sim.batch.compiled.threads`):

* steps of :func:`~fricctl.sim.batch.compiled.stepper.dp5_step`, accepted when the RMS error norm
  is ≤ 1, next step :math:`h \cdot \min(5, \max(0.2, 0.9\,err^{-1/5}))`, at most ``hmax``; the last
  step ends exactly on :math:`t_{final}`; a non-finite step is retried at h/4;
* save points inside an accepted step come from the continuous extension;
* a divergence bound (|θ| ≥ θ_b or |p| ≥ p_b) crossed inside a step stops the row there (bisection
  on the extension);
* hard friction (``hard``): the mode's event (:mod:`~fricctl.sim.batch.compiled.stickslip`) is
  checked at the end of each accepted step, located by
  :func:`~fricctl.sim.batch.compiled.events.locate`, and the row restarts at the event in the mode
  re-resolved there.

The outcome of each row is an integer code (:data:`~fricctl.sim.batch.compiled.outcomes.OUTCOMES`).
The vector field enters as first-class functions (:mod:`~fricctl.sim.batch.compiled.field`), so
:func:`integrate` is compiled once per machine for every structure, per kind (smooth or hard friction,
with or without compensators): :func:`kernel`, announced, locked against a second process and marked
ready by :mod:`fricctl.sim.batch.compiled.build`.
"""

from __future__ import annotations

import threading
import warnings

import numba
import numpy as np
from numba.core.errors import NumbaExperimentalFeatureWarning

import fricctl.sim.batch.compiled.cache  # noqa: F401  (numba cache keyed by content; before any @njit)
import fricctl.sim.batch.compiled.dopri as dopri  # noqa: PLR0402 (not through the package: no cycle)
from fricctl.sim.batch.compiled.events import locate
from fricctl.sim.batch.compiled.field import I_PREF, control, rhs, row_field
from fricctl.sim.batch.compiled.outcomes import (
    BOUND_P,
    BOUND_THETA,
    EVENT_BUDGET,
    INTERRUPTED,
    NONFINITE,
    STEP_BUDGET,
    SUCCESS,
    UNDERFLOW,
)
from fricctl.sim.batch.compiled.signature import EXPLICIT
from fricctl.sim.batch.compiled.stepper import dp5_step, fill_save
from fricctl.sim.batch.compiled.stickslip import crossed, event_fn, resolve, switch
from fricctl.sim.batch.compiled.tableau import N_STAGES


def _row_integrator(hard: bool):
    """The row integrator of one kind: ``hard`` is a constant of the closure, so numba prunes the other kind's
    branches before typing them (``numba.literally`` would first type the function with a plain bool and
    compile the stick/slip code into the smooth kernel too: 75 s of a cold compile, measured).

    Each kind's function gets a name of its own. numba names a compiled function by its qualified name,
    a per-process counter and its argument types, and the smooth and hard row integrators take the same
    argument types: compiled in two processes (the counter alike) and loaded from the cache into a third,
    the two would carry one symbol, and the JIT linker may bind a hard kernel's call to the smooth row
    integrator (found by the bit-for-bit check of this change: a Coulomb loop with compensators stood still)."""

    def integrate_row(b, deriv, accel, level, comp, rows, ctl, tol, limits, out, stop):
        X0, P, K, umax, thb, pb = rows
        ctrl, nd, zi, exps, coef = ctl
        rtol, atol, hmax, dts = tol
        n_save, max_steps, max_events = limits
        out_x, out_u, out_st, status, t_end, x_end, n_steps, n_sw, _nj, _nl = out
        n = X0.shape[1]
        ns, nx = N_STAGES, max(nd, 1)
        # the row's scratch arrays in one buffer, and every array the steps pass on seen without its reference
        # count (dopri.unowned: no atomic increment/decrement per call of the field; buf lives to the end)
        buf = np.empty(4 * n + 2 + ns + nx + 2 * ns * n)
        x = dopri.carve(buf, 0, (n,))
        xn = dopri.carve(buf, n, (n,))
        xt = dopri.carve(buf, 2 * n, (n,))
        xe = dopri.carve(buf, 3 * n, (n,))
        acc = dopri.carve(buf, 4 * n, (2,))
        bw = dopri.carve(buf, 4 * n + 2, (ns,))
        xd = dopri.carve(buf, 4 * n + 2 + ns, (nx,))
        Kst = dopri.carve(buf, 4 * n + 2 + ns + nx, (ns, n))
        Ke = dopri.carve(buf, 4 * n + 2 + ns + nx + ns * n, (ns, n))
        out_x, out_u, out_st = dopri.unowned(out_x), dopri.unowned(out_u), dopri.unowned(out_st)
        for i in range(n):
            x[i] = X0[b, i]
        law = (ctrl, dopri.unowned(K[b]), nd, zi, dopri.unowned(exps), dopri.unowned(coef), umax[b], P[b, I_PREF], xd)
        vf = row_field(deriv, accel, level, hard, law, dopri.unowned(P[b]), comp)  # comp None: no compensators (field.applied)
        mode = resolve(vf, x, acc) if hard else 1
        for i in range(n):
            out_x[b, 0, i] = x[i]
        out_u[b, 0] = control(vf, x)
        out_st[b, 0] = mode == 0
        rhs(vf, mode, x, acc, Kst, 0)
        st = SUCCESS
        t = 0.0
        h = min(hmax, 1e-3)
        steps = 0
        sw = 0
        j = 1
        t_fin = (n_save - 1) * dts
        while j < n_save:
            last = False
            hh = h
            if t + hh >= t_fin - 1e-12 * dts:
                hh = t_fin - t
                last = True
            err = dp5_step(vf, mode, x, Kst, hh, xt, xn, acc, rtol, atol)
            steps += 1
            if steps > max_steps:
                st = STEP_BUDGET
                break
            if (steps & 1023) == 0 and stop[0] != 0:  # Ctrl-C / SIGTERM: back to Python within ~1024 steps
                st = INTERRUPTED
                break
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
                h = hh * dopri.step_factor(err)
                if h < 1e-12:
                    st = UNDERFLOW
                    break
                continue
            if hard:
                g1 = event_fn(vf, mode, xn, acc)
                if crossed(mode, g1):
                    g0 = event_fn(vf, mode, x, acc)
                    for i in range(n):
                        Ke[0, i] = Kst[0, i]
                    tau = locate(vf, mode, x, hh, g0, g1, Ke, xt, xe, acc, rtol, atol)
                    j = fill_save(vf, mode, b, x, Ke, tau, t, t + tau, j, dts, n_save, bw, xt, out_x, out_u, out_st)
                    t = t + tau
                    for i in range(n):
                        x[i] = xe[i]
                    new = switch(vf, mode, x, acc)
                    if new != mode:
                        sw += 1
                    mode = new
                    rhs(vf, mode, x, acc, Kst, 0)
                    if sw > max_events:
                        st = EVENT_BUDGET
                        break
                    continue
            t_new = t_fin if last else t + hh
            fc = dopri.first_crossing(x, Kst, hh, thb[b], pb[b], bw, xt)
            if fc <= 1.0:  # a divergence bound is crossed inside the step: stop there
                t_new = t + fc * hh
                dopri.dense(x, Kst, hh, fc, bw, xn)
                st = BOUND_THETA if abs(xn[1]) >= thb[b] else BOUND_P
            j = fill_save(vf, mode, b, x, Kst, hh, t, t_new, j, dts, n_save, bw, xt, out_x, out_u, out_st)
            t = t_new
            for i in range(n):
                x[i] = xn[i]
            for i in range(n):
                Kst[0, i] = Kst[Kst.shape[0] - 1, i]
            if st != SUCCESS:
                break
            if not last or hh >= h:
                h = min(hmax, hh * dopri.step_factor(err))
        status[b] = st
        t_end[b] = t
        n_steps[b] = steps
        n_sw[b] = sw
        for i in range(n):  # = x; the last use of buf, which owns the views
            x_end[b, i] = buf[i]

    integrate_row.__name__ = integrate_row.__qualname__ = "integrate_row_" + ("hard" if hard else "smooth")
    return numba.njit(integrate_row)


_ROW_SMOOTH = _row_integrator(False)
_ROW_HARD = _row_integrator(True)


#: Signature of the entry points (:mod:`.signature`: the generated functions, the grouped arguments, the stop
#: flag, the block of rows); compiled for it explicitly (:func:`compile_entry`).
SIGNATURE = EXPLICIT

#: The kinds of entry point: (hard friction, with compensators) -> name (build.KINDS's)
KIND_NAMES = {(False, False): "smooth", (True, False): "hard", (False, True): "smooth_comp", (True, True): "hard_comp"}


def _entry_point(hard: bool, with_comp: bool):
    """The entry point of one kind: rows lo ≤ b < hi of the row integrator, the GIL released
    (:func:`fricctl.sim.batch.compiled.threads.run_rows` spreads the blocks). ``hard`` and ``with_comp`` are
    constants of the closure: numba prunes the three other branches before typing, so each kind's machine
    code holds one row integrator; a loop without compensators passes None, so that the field carries no
    call of them (:func:`~fricctl.sim.batch.compiled.field.applied`). One definition, four compiled kinds,
    each under a name of its own (numba caches a closure by name and its cells: bools, so the cache holds)."""

    def integrate(deriv, accel, level, comp, rows, ctl, tol, limits, out, stop, lo, hi):
        for b in range(lo, hi):
            if hard:
                if with_comp:
                    _ROW_HARD(b, deriv, accel, level, comp, rows, ctl, tol, limits, out, stop)
                else:
                    _ROW_HARD(b, deriv, accel, level, None, rows, ctl, tol, limits, out, stop)
            elif with_comp:
                _ROW_SMOOTH(b, deriv, accel, level, comp, rows, ctl, tol, limits, out, stop)
            else:
                _ROW_SMOOTH(b, deriv, accel, level, None, rows, ctl, tol, limits, out, stop)

    integrate.__name__ = integrate.__qualname__ = "integrate_" + KIND_NAMES[(hard, with_comp)]
    return numba.njit(nogil=True, cache=True)(integrate)


#: Serialises the first use of an entry point: sweeps run chunks in threads (Dask local-threads), and a
#: call racing the explicit compile would make numba compile a second version typed by the functions'
#: identity (physics inlined: results that differ in the last digits from the cached version).
_KERNEL_LOCK = threading.Lock()

#: (hard, with compensators) -> entry point
_ENTRIES = {key: _entry_point(*key) for key in KIND_NAMES}


def compile_entry(hard: bool, with_comp: bool):
    """Compile (or load from numba's cache) one entry point for :data:`SIGNATURE`; nothing else may compile
    it afterwards. Called by :func:`fricctl.sim.batch.compiled.build.ensure`, which announces it."""
    k = _ENTRIES[(bool(hard), bool(with_comp))]
    with _KERNEL_LOCK:
        if not k.overloads:
            with warnings.catch_warnings():  # numba calls first-class function types "experimental"
                warnings.simplefilter("ignore", NumbaExperimentalFeatureWarning)
                k.compile(SIGNATURE)
            k.disable_compile()  # a call with other argument types must not compile a second version
    return k


def is_loaded(hard: bool, with_comp: bool) -> bool:
    """Whether this process already holds the entry point's machine code."""
    return bool(_ENTRIES[(bool(hard), bool(with_comp))].overloads)
