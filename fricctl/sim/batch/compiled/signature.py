r"""The arguments of the compiled entry points, grouped, and their numba types.

Every entry point (:mod:`.engine`'s four kinds, :mod:`.implicit`'s Rodas4) takes

``(deriv, accel, level, extra, rows, ctl, tol, limits, out, stop, lo, hi)``:

* the generated functions (first-class, typed by their signatures, so that one cache entry serves every
  structure): the smooth field, the accelerations and slip level of hard friction, and ``extra`` — the
  compensators' function (explicit method) or the exact Jacobian (implicit method);
* ``rows`` = (X0 (B, n), P (B, n_P) named by :mod:`.record`, K (B, nd), u_max, θ bound, p bound (B,));
* ``ctl`` = (law code, design size nd, index of the fed-back z, exponents, coefficients) of
  :func:`~fricctl.sim.batch.compiled.field.law_control`;
* ``tol`` = (rtol, atol, hmax, dts); ``limits`` = (n_save, max_steps, max_events);
* ``out`` = (samples x (B, n_save, n), u (B, n_save), stuck flags, outcome code, t and x reached, attempted
  steps, mode switches, Jacobian evaluations, LU factorisations), written in place (a method leaves the
  counts it has none of at zero);
* the stop flag (Ctrl-C: :func:`~fricctl.sim.batch.compiled.threads.run_rows`) and the block of rows lo ≤ b < hi.

:class:`fricctl.sim.batch.compiled.build.RowProblem` builds the groups from a batch.
"""

from __future__ import annotations

from numba import types

from fricctl.sim.batch.compiled.field import ACCEL_T, COMP_T, DERIV_T, JAC_T, LEVEL_T


def _arr(dtype, ndim):
    return types.Array(dtype, ndim, "C")


F1, F2, F3, I1, I2 = (_arr(types.float64, 1), _arr(types.float64, 2), _arr(types.float64, 3), _arr(types.int64, 1),
                      _arr(types.int64, 2))
ROWS_T = types.Tuple((F2, F2, F2, F1, F1, F1))
CTL_T = types.Tuple((types.int64, types.int64, types.int64, I2, F1))
TOL_T = types.UniTuple(types.float64, 4)
LIMITS_T = types.UniTuple(types.int64, 3)
OUT_T = types.Tuple((F3, F2, _arr(types.boolean, 2), I1, F1, F2, I1, I1, I1, I1))


def signature(extra_t):
    """The entry points' signature with ``extra_t`` (COMP_T or JAC_T) in the fourth slot."""
    return types.void(DERIV_T, ACCEL_T, LEVEL_T, extra_t, ROWS_T, CTL_T, TOL_T, LIMITS_T, OUT_T, I1, types.int64,
                      types.int64)


#: The explicit method's entry points (the compensators' function in the fourth slot).
EXPLICIT = signature(COMP_T)
#: The implicit method's entry point (the exact Jacobian in the fourth slot).
IMPLICIT = signature(JAC_T)

__all__ = ["ROWS_T", "CTL_T", "TOL_T", "LIMITS_T", "OUT_T", "EXPLICIT", "IMPLICIT", "signature"]
