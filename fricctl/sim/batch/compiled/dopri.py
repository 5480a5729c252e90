r"""Dormand–Prince 5(4) arithmetic on the stage array, compiled: stages, solution, error, dense output.

The stage derivatives of one step are the rows of ``K`` (shape (7, n)): ``K[0] = f(x)`` on entry,
``K[s] = f(x + h Σ_{j<s} A[s, j] K[j])``, ``K[6] = f(x_{n+1})`` (first same as last). The caller
evaluates f (it knows the vector field); these functions do the tableau sums of
:mod:`fricctl.sim.batch.compiled.tableau`. Zero tableau entries are skipped, so each sum adds the
same terms in the same order as written-out formulas would.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import types
from numba.extending import intrinsic

import fricctl.sim.batch.compiled.cache  # noqa: F401  (numba cache keyed by content; before any @njit)
from fricctl.sim.batch.compiled.tableau import N_STAGES, A, B, E, P

# Stages that enter each sum (the zero entries of B, E and P are left out, as the written-out
# formulas leave them out; the sums then add the same terms in the same order).
_B_STAGES = np.flatnonzero(B)
_E_STAGES = np.flatnonzero(E)
_P_STAGES = np.flatnonzero(np.any(P != 0.0, axis=1))

#: Step-size controller: h_new = h · clip(SAFETY · err^(−1/5), MIN_FACTOR, MAX_FACTOR).
SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 5.0


@numba.njit(inline="always")
def stage_point(x, K, h, s, out):
    r"""Argument of stage s: :math:`x + h \sum_{j<s} A_{sj} k_j`."""
    for i in range(x.shape[0]):
        acc = 0.0
        for j in range(s):
            a = A[s, j]
            if a != 0.0:
                acc += a * K[j, i]
        out[i] = x[i] + h * acc


@numba.njit(inline="always")
def solution(x, K, h, out):
    r"""Fifth-order solution :math:`x_{n+1} = x + h \sum_s B_s k_s`."""
    for i in range(x.shape[0]):
        acc = 0.0
        for j in _B_STAGES:
            acc += B[j] * K[j, i]
        out[i] = x[i] + h * acc


@numba.njit(inline="always")
def error_norm(x, xn, K, h, rtol, atol):
    r"""RMS of the scaled error estimate: :math:`\sqrt{\frac1n \sum_i (e_i / s_i)^2}` with
    :math:`e = h \sum_s E_s k_s` and :math:`s_i = atol + rtol \max(|x_i|, |x_{n+1,i}|)`."""
    n = x.shape[0]
    err = 0.0
    for i in range(n):
        acc = 0.0
        for j in _E_STAGES:
            acc += E[j] * K[j, i]
        e = h * acc
        sc = atol + rtol * max(abs(x[i]), abs(xn[i]))
        err += (e / sc) ** 2
    return math.sqrt(err / n)


@numba.njit
def step_factor(err):
    r"""Next step over this one: :math:`\min(5, \max(0.2, 0.9\, err^{-1/5}))` (5 when err = 0).

    For a rejected step (err > 1) this is the usual shrink :math:`\max(0.2, 0.9\, err^{-1/5})`."""
    if err == 0.0:
        return MAX_FACTOR
    return min(MAX_FACTOR, max(MIN_FACTOR, SAFETY * err ** -0.2))


@numba.njit(inline="always")
def dense(x, K, h, th, bw, out):
    r"""Continuous extension :math:`x(t + \vartheta h) = x + h \sum_s b_s(\vartheta) k_s`,
    :math:`b_s(\vartheta) = \sum_{q=1}^4 P_{sq} \vartheta^q` (``bw``: scratch of length 7 for the b_s)."""
    t1 = th
    t2 = th * th
    t3 = t2 * th
    t4 = t3 * th
    for j in _P_STAGES:  # the ϑ¹ term only exists for k_0
        bw[j] = P[j, 0] * t1 + P[j, 1] * t2 + P[j, 2] * t3 + P[j, 3] * t4 if j == 0 else \
            P[j, 1] * t2 + P[j, 2] * t3 + P[j, 3] * t4
    for i in range(x.shape[0]):
        acc = 0.0
        for j in _P_STAGES:
            acc += bw[j] * K[j, i]
        out[i] = x[i] + h * acc


@numba.njit
def first_crossing(x, K, h, thb, pb, bw, tmp):
    r"""Fraction ϑ ∈ (0, 1] of the step where :math:`|\theta| = \theta_b` or :math:`|p| = p_b` first.

    Bisection (50 halvings) on the continuous extension; 2.0 when neither bound is reached at the
    end of the step."""
    dense(x, K, h, 1.0, bw, tmp)
    if abs(tmp[1]) < thb and abs(tmp[0]) < pb:
        return 2.0
    lo, hi = 0.0, 1.0
    for it in range(50):
        mid = 0.5 * (lo + hi)
        dense(x, K, h, mid, bw, tmp)
        if abs(tmp[1]) >= thb or abs(tmp[0]) >= pb:
            hi = mid
        else:
            lo = mid
    return hi


@numba.njit
def all_finite(x):
    """True when no component of x is NaN or infinite."""
    for i in range(x.shape[0]):
        if not np.isfinite(x[i]):
            return False
    return True


@numba.njit
def workspace(n):
    """Stage array K (7, n) for one step."""
    return np.empty((N_STAGES, n))


@intrinsic
def _data(typingctx, arr):
    """Pointer to the first element of a C-contiguous array."""
    sig = types.CPointer(arr.dtype)(arr)

    def codegen(context, builder, signature, args):
        return context.make_array(signature.args[0])(context, builder, args[0]).data

    return sig, codegen


@numba.njit(inline="always")
def unowned(a):
    """The C-contiguous array ``a`` seen without its reference count (``numba.carray`` over its data).

    An array passed to a compiled function that is not inlined (the generated vector field, called 7
    times a step) is reference counted on every call: an atomic increment and decrement per array,
    which cost more than the field itself. A view has no count (no memory owner): the caller keeps
    ``a`` alive while the view is used. The memory, and so every number, is that of ``a``."""
    return numba.carray(_data(a), a.shape)


@numba.njit(inline="always")
def carve(buf, o, shape):
    """An unowned view (:func:`unowned`) of ``prod(shape)`` elements of the 1-D ``buf`` from offset o, of ``shape``."""
    k = 1
    for d in shape:
        k *= d
    return numba.carray(_data(buf[o:o + k]), shape)
