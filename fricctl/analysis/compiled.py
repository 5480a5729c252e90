"""The compiled part of the metrics (:mod:`fricctl.analysis.metrics`): numpy's float64 sums and one
pass over a row that computes its trajectory metrics with numpy's arithmetic in numpy's order.

A sum of n float64 numbers depends on the order of its additions. ``ndarray.sum()`` of a contiguous
1-D float64 array is the reduction from the identity, 0 + S(a₀ … a_{n−1}), of numpy's pairwise sum
S (``numpy/_core/src/umath/loops_utils.h.src``, ``pairwise_sum``):

* n < 8: ((((−0 + a₀) + a₁) + …) + a_{n−1}) (from −0, so that a sum of −0 alone stays −0);
* 8 ≤ n ≤ 128: eight accumulators r_j = a_j + a_{j+8} + a_{j+16} + … over the first m = n − (n mod 8)
  terms, then ((r₀ + r₁) + (r₂ + r₃)) + ((r₄ + r₅) + (r₆ + r₇)), then + a_m + … + a_{n−1} one by one;
* n > 128: S(a₀ … a_{h−1}) + S(a_h … a_{n−1}) with h = ⌊n/2⌋ − (⌊n/2⌋ mod 8).

The reduction's leading 0 + S turns a −0 sum into +0. ``mean`` is that sum / n. Elementwise float64
arithmetic is IEEE-identical in numba and numpy (no fastmath, no contraction to FMA), maxima and minima
are exact selections, so :func:`row_metrics` gives numpy's numbers bit for bit (tests/test_metrics_batch.py
checks the sums on every length up to 3000 and on signed zeros, NaN and ±inf, and the metrics against
the numpy implementation on batched trajectories).

Every compiled function of the metrics lives in this one file: numba's cache of it is keyed by this
file's content alone (``$FRICCTL_CACHE/numba/metrics-<digest>``, :mod:`fricctl.sim.batch.compiled.cache`;
not the installed package's ``__pycache__``), so a compiled caller in another file would keep the
machine code of an edited callee here.
"""

from __future__ import annotations

import numba
import numpy as np

import fricctl.sim.batch.compiled.cache  # noqa: F401  (numba cache keyed by content; before any @njit)

#: band of the settling time ``settle_time_1cm`` (m)
SETTLE_BAND = 0.01
_MAX = np.finfo(float).max

#: numpy's PW_BLOCKSIZE: blocks up to this length are summed by eight accumulators
BLOCK = 128


@numba.njit(cache=True)
def block_sum(a, lo, n):
    """numpy's S of ``a[lo:lo + n]`` for n ≤ :data:`BLOCK` (sequential from −0 below 8 terms, else eight
    accumulators)."""
    if n < 8:
        res = -0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = lo + 8
    while i < lo + n - n % 8:
        r0 += a[i]
        r1 += a[i + 1]
        r2 += a[i + 2]
        r3 += a[i + 3]
        r4 += a[i + 4]
        r5 += a[i + 5]
        r6 += a[i + 6]
        r7 += a[i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < lo + n:
        res += a[i]
        i += 1
    return res


@numba.njit(cache=True)
def pairwise_sum(a, lo, n):
    """numpy's pairwise sum S of ``a[lo:lo + n]`` (see the module docstring for the order).

    S(left half) + S(right half) evaluated depth first, left before right, with an explicit stack
    (numba's cache does not reload a self-recursive function)."""
    if n <= BLOCK:
        return block_sum(a, lo, n)
    depth = 64  # each split at least halves n (less 8), so 64 levels hold any array
    los = np.empty(depth, np.int64)
    ns = np.empty(depth, np.int64)
    left = np.empty(depth)
    right_next = np.zeros(depth, np.bool_)  # frame k: its left sum is known, its right one is pending
    top = 0
    los[0] = lo
    ns[0] = n
    while True:
        while ns[top] > BLOCK:  # down the left children to a block
            h = ns[top] // 2
            h -= h % 8
            right_next[top] = False
            los[top + 1] = los[top]
            ns[top + 1] = h
            top += 1
        val = block_sum(a, los[top], ns[top])
        while True:  # up, until a frame still needs its right half
            top -= 1
            if top < 0:
                return val
            if not right_next[top]:
                left[top] = val
                right_next[top] = True
                h = ns[top] // 2
                h -= h % 8
                los[top + 1] = los[top] + h
                ns[top + 1] = ns[top] - h
                top += 1
                break
            val = left[top] + val


@numba.njit(cache=True)
def np_sum(a, n):
    """``a[:n].sum()`` as numpy computes it for a contiguous float64 array: 0 + S(a₀ … a_{n−1})."""
    return 0.0 + pairwise_sum(a, 0, n)


@numba.njit(cache=True)
def np_mean(a, n):
    """``a[:n].mean()`` as numpy computes it: :func:`np_sum` / n."""
    return np_sum(a, n) / n


@numba.njit(cache=True, inline="always")
def _running_max(m, v):
    """One step of numpy's maximum from the first element: v when larger or NaN (NaN wins), else m."""
    return v if v > m or v != v else m


@numba.njit(cache=True, inline="always")
def _trapezoid(dt, y1, y0):
    """One trapezoid term Δt (y_{k+1} + y_k) / 2 in numpy's order (``np.diff(t) * (y[1:] + y[:-1]) / 2.0``)."""
    return dt * (y1 + y0) / 2.0


@numba.njit(cache=True)
def nan_max(a, lo, hi):
    """numpy's ``a[lo:hi].max()``: NaN when an element is NaN (the value of a zero maximum is the first zero's)."""
    m = a[lo]
    for i in range(lo + 1, hi):
        m = _running_max(m, a[i])
    return m


@numba.njit(cache=True)
def nan_min(a, lo, hi):
    """numpy's ``a[lo:hi].min()`` (see :func:`nan_max`)."""
    m = a[lo]
    for i in range(lo + 1, hi):
        if a[i] < m or a[i] != a[i]:
            m = a[i]
    return m


@numba.njit(cache=True)
def nan_to_num(v):
    """``np.nan_to_num`` of one number: NaN → 0, ±inf → ± the largest float."""
    if v != v:
        return 0.0
    if v == np.inf:
        return _MAX
    if v == -np.inf:
        return -_MAX
    return v


@numba.njit(cache=True, inline="always")
def _cost_density(x0, x1, x2, x3, Q, diagonal):
    r""":math:`x_d^T Q x_d = \sum_i \sum_j (x_i Q_{ij}) x_j`, accumulated from +0 in this order (einsum's).

    A zero weight adds ±0 to a sum that is never −0 (it starts at +0 and an exact cancellation rounds
    to +0): that changes nothing when x_d is finite, so a diagonal Q (``diagonal``) adds its four
    diagonal terms only; with a non-finite x_d every term counts (inf · 0 = NaN)."""
    acc = 0.0
    if diagonal and np.isfinite(x0) and np.isfinite(x1) and np.isfinite(x2) and np.isfinite(x3):
        acc += x0 * Q[0, 0] * x0
        acc += x1 * Q[1, 1] * x1
        acc += x2 * Q[2, 2] * x2
        acc += x3 * Q[3, 3] * x3
        return acc
    for i in range(4):
        xi = x0 if i == 0 else (x1 if i == 1 else (x2 if i == 2 else x3))
        acc += xi * Q[i, 0] * x0
        acc += xi * Q[i, 1] * x1
        acc += xi * Q[i, 2] * x2
        acc += xi * Q[i, 3] * x3
    return acc


@numba.njit(cache=True)
def _tail(x, col, tail, w, win):
    """The tail samples of column ``col``: their peak-to-peak half (max − min)/2, and their de-meaned,
    windowed values (y_j − ȳ) w_j into ``win`` (the input of the Hann spectrum). Returns (the tail, half
    peak-to-peak)."""
    nt = tail.size
    y = np.empty(nt)
    for j in range(nt):
        y[j] = x[tail[j], col]
    mean = np_mean(y, nt)
    for j in range(nt):
        win[j] = (y[j] - mean) * w[j]
    return y, 0.5 * (nan_max(y, 0, nt) - nan_min(y, 0, nt))


@numba.njit(cache=True, error_model="numpy")
def row_metrics(t, x, u, tail, Q, R, p_ref, cartpole, reached, ball_theta, ball_p, converged_tol, w,
                slow_col, slow_speed, out, wp, wth):
    r"""The metrics of one row (module docstring of :mod:`fricctl.analysis.metrics`) into ``out``
    (columns ``NAMES`` there; the two frequencies are left 0 for its ``_frequencies``, the flags are
    0/1; then a column 1 when p and θ are finite throughout, else 0, and one with the number of samples
    with |x[:, slow_col]| < slow_speed when slow_col ≥ 0), and the de-meaned, windowed tails
    :math:`(p_j - \bar p) w_j` into ``wp`` and :math:`(\theta_j - \bar\theta) w_j` into ``wth``.

    Each number is numpy's expression it replaces, bit for bit: the same elementwise IEEE operations,
    the sums by :func:`np_sum`, the maxima and minima exact selections. The integrands are formed in one
    pass over the samples (trapezoid terms Δt_k (y_{k+1} + y_k)/2 as ``np.diff(t) * (y[1:] + y[:-1]) / 2.0``).
    ``tail``: the indices of the tail samples (ascending); ``t`` (T,), ``x`` (T, n ≥ 4, a block n ≥ 2),
    ``u`` (T,); ``Q`` (4, 4) and R the cost weights.
    """
    T = t.size
    nt = tail.size
    z_e = np.empty(T)  # trapezoid terms of e², u², θ² and the cost density
    z_u = np.empty(T)
    z_th = np.empty(T)
    z_c = np.empty(T)
    diagonal = True
    for i in range(4):
        for j in range(4):
            if i != j and Q[i, j] != 0.0:
                diagonal = False
    e_prev = u_prev = th_prev = c_prev = 0.0
    last = -1  # the last sample outside the settling band
    finite = True
    n_slow = 0
    max_p, max_u = abs(x[0, 0]), abs(nan_to_num(u[0]))
    max_th = abs(x[0, 1]) if cartpole else 0.0
    for k in range(T):
        finite = finite and np.isfinite(x[k, 0]) and np.isfinite(x[k, 1])
        if slow_col >= 0 and abs(x[k, slow_col]) < slow_speed:
            n_slow += 1
        e = p_ref - x[k, 0]  # e = p_ref − p
        e2 = e * e
        uk = nan_to_num(u[k])  # NaN → 0, ±inf → ±max
        u2 = uk * uk
        if abs(e) > SETTLE_BAND:
            last = k
        max_p = _running_max(max_p, abs(x[k, 0]))
        max_u = _running_max(max_u, abs(uk))
        dt = t[k] - t[k - 1] if k > 0 else 0.0
        if k > 0:
            z_e[k - 1] = _trapezoid(dt, e2, e_prev)
            z_u[k - 1] = _trapezoid(dt, u2, u_prev)
        e_prev, u_prev = e2, u2
        if cartpole:
            th = x[k, 1]
            th2 = th * th
            # x_dᵀ Q x_d + R u² (u as given)
            c = _cost_density(x[k, 0] - p_ref, th, x[k, 2], x[k, 3], Q, diagonal) + R * (u[k] * u[k])
            max_th = _running_max(max_th, abs(th))
            if k > 0:
                z_th[k - 1] = _trapezoid(dt, th2, th_prev)
                z_c[k - 1] = _trapezoid(dt, c, c_prev)
            th_prev, c_prev = th2, c
    out[17] = 1.0 if finite else 0.0
    out[18] = n_slow
    out[0] = np_sum(z_e, T - 1)  # ise_position = ∫ e² dt
    out[1] = np_sum(z_u, T - 1)  # control_energy = ∫ u² dt
    pt, lc = _tail(x, 0, tail, w, wp)
    y = np.empty(nt)
    for j in range(nt):  # steady_state_error = mean of p_ref − p over the tail
        y[j] = p_ref - pt[j]
    sse = np_mean(y, nt)
    out[2] = sse
    out[3] = lc
    out[4] = 0.0
    out[5] = x[T - 1, 0]
    out[6] = max_p
    out[7] = max_u
    out[8] = t[0] if last < 0 else (t[last + 1] if last + 1 < T else np.inf)
    out[9] = lc + abs(sse)
    for j in range(nt):
        y[j] = abs(pt[j] - p_ref)
    p_tail = nan_max(y, 0, nt)
    if not cartpole:  # a block: stabilised = reached the end; converged = at rest at the reference
        for j in range(nt):
            y[j] = abs(x[tail[j], 1])
        out[15] = 1.0 if reached else 0.0
        out[16] = 1.0 if reached and p_tail <= converged_tol and nan_max(y, 0, nt) <= converged_tol else 0.0
        return
    out[10] = np_sum(z_th, T - 1)  # ise_angle = ∫ θ² dt
    tht, lct = _tail(x, 1, tail, w, wth)
    out[11] = lct
    out[12] = 0.0
    out[13] = max_th
    out[14] = np_sum(z_c, T - 1)  # cost = ∫ x_dᵀ Q x_d + R u² dt
    # growth: the peak-to-peak of θ in the second half of the tail against the first
    h = nt // 2
    a1 = nan_max(tht, 0, h) - nan_min(tht, 0, h) if h > 1 else 0.0
    a2 = nan_max(tht, h, nt) - nan_min(tht, h, nt) if nt - h > 1 else 0.0
    # slow divergence that has not reached the bound yet; irregular stick-slip hunting well inside the
    # ball is not growth
    growing = a2 > 1.5 * a1 + 1e-3 and a2 > ball_theta
    for j in range(nt):
        y[j] = abs(tht[j])
    th_tail = nan_max(y, 0, nt)
    stab = reached and th_tail <= ball_theta and p_tail <= ball_p and not growing
    out[15] = 1.0 if stab else 0.0
    out[16] = 1.0 if stab and th_tail <= converged_tol and p_tail <= converged_tol else 0.0


__all__ = ["block_sum", "pairwise_sum", "np_sum", "np_mean", "nan_max", "nan_min", "nan_to_num",
           "row_metrics", "BLOCK", "SETTLE_BAND"]
