"""Metrics shared by run, sweep and report (docs/physics.md § Metrics).

All integrals use the trapezoidal rule on the stored time grid. "Tail" is the last
``tail_fraction`` of the horizon.

* ``ise_position`` = ∫ (p_ref − p)² dt, ``ise_angle`` = ∫ θ² dt (energy of the error signal)
* ``cost`` = ∫ xᵀQx + uᵀRu dt over the horizon (x = [p − p_ref, θ, v, ω])
* ``control_energy`` = ∫ u² dt
* ``steady_state_error`` = mean of p_ref − p over the tail
* ``lc_amplitude`` (and ``lc_amplitude_theta``) = half peak-to-peak of p (θ) over the tail
* ``lc_frequency_hz`` = dominant frequency of p over the tail (Hann-windowed FFT of the
  de-meaned tail, refined by parabolic interpolation of the log-magnitude peak); 0 when the
  tail amplitude is below ``1e-6`` m (no oscillation to speak of)
* ``peak_force`` = max |u|; ``settle_time_1cm`` = the time after which |p − p_ref| stays below 1 cm
  (inf when it is outside at the end); ``residual`` = ``lc_amplitude`` + |``steady_state_error``|
* ``stabilized``: the run reached t_final with |θ| < bound throughout, and in the tail
  |θ| ≤ ball_theta and |p − p_ref| ≤ ball_p (a small ball or a bounded limit cycle), with the
  peak-to-peak of θ not growing between the two halves of the tail (growth = more than 1.5× and
  above ball_theta).
* ``converged``: stabilized and, in the tail, |θ| ≤ 0.01 rad and |p − p_ref| ≤ 0.01 m (the
  state ends in a small ball rather than a limit cycle or an offset).
"""

from __future__ import annotations

import numpy as np

from fricctl.analysis.spectrum import hann_spectrum, parabolic_peak, strongest_bin

LC_AMPLITUDE_FLOOR = 1e-6


#: band of the settling time ``settle_time_1cm`` (m)
SETTLE_BAND = 0.01


def trapz(y, t):
    return float(np.trapezoid(y, t)) if len(t) > 1 else 0.0


def dominant_frequency(t, y) -> tuple[float, np.ndarray, np.ndarray]:
    """Dominant frequency (Hz) of y(t) on a uniform grid; returns (f, freqs, |Y|).

    f = (k + δ) Δf with k the strongest non-DC bin of the Hann spectrum and δ the log-parabola
    vertex offset (:mod:`fricctl.analysis.spectrum`; k need not be a local maximum).
    """
    t = np.asarray(t)
    y = np.asarray(y, dtype=float)
    if t.size < 8:
        return 0.0, np.zeros(0), np.zeros(0)
    # the median spacing: a run that ended between two grid points appends its last state off the grid
    f, Y = hann_spectrum(t, y, dt=float(np.median(np.diff(t))))
    if Y.size < 3:
        return 0.0, f, Y
    k = strongest_bin(Y)
    return float(parabolic_peak(Y, k, local_max=False) * (f[1] - f[0])), f, Y


def compute_metrics(t, X, u, *, Q=None, R=None, p_ref=0.0, tail_fraction=0.25, ball_theta=0.2,
                    ball_p=1.0, converged_tol=0.01, reached_end=True, kind="cartpole") -> dict:
    """Metrics of one trajectory (see module docstring). X has columns [p, θ, v, ω, ...].

    Samples with a non-finite p or θ are dropped first; the rest is :func:`compute_metrics_batch`
    of one row."""
    t = np.asarray(t, dtype=float)
    X = np.asarray(X, dtype=float)
    u = np.asarray(u, dtype=float)
    ok = np.all(np.isfinite(X[:, :2]), axis=1)
    t, X, u = t[ok], X[ok], u[ok]
    if t.size < 2:
        return {"stabilized": False, "converged": False, "n_samples": int(t.size)}
    return compute_metrics_batch(t, X[None], u[None], Q=Q, R=R, p_ref=p_ref, tail_fraction=tail_fraction,
                                 ball_theta=ball_theta, ball_p=ball_p, converged_tol=converged_tol,
                                 reached_end=np.array([reached_end]), kind=kind)[0]


def _trapz_rows(y, t):
    """Trapezoidal rule Σ Δt (y_k + y_{k+1}) / 2 of each row of y (B, T): numpy's ``trapezoid`` terms over
    the batch, summed row by row (numpy sums a 1-D array pairwise; a reduction along an axis of a 2-D
    array may sum in another order, which would change the last digits)."""
    z = np.diff(t) * (y[:, 1:] + y[:, :-1]) / 2.0
    return np.array([r.sum() for r in z])


def quadratic_form(xs, Q):
    r""":math:`x_d^T Q x_d` per sample, xs component-major (a sequence of 4 arrays of one shape):
    :math:`\sum_i \sum_j (x_i Q_{ij}) x_j` accumulated in this order, which is the order (and so the
    rounding) of ``np.einsum("ti,ij,tj->t", xd, Q, xd)`` over samples xd (T, 4).

    A zero :math:`Q_{ij}` adds ±0, which changes no sum (the accumulator starts at +0 and an exact
    cancellation rounds to +0, so it is never −0): its term is skipped when every x is finite (inf · 0
    would be NaN)."""
    acc = np.zeros(np.shape(xs[0]))
    finite = all(np.isfinite(x).all() for x in xs)
    for i in range(Q.shape[0]):
        for j in range(Q.shape[1]):
            if Q[i, j] != 0.0 or not finite:
                acc += xs[i] * Q[i, j] * xs[j]
    return acc


def _mean_rows(y):
    """Mean of each row of y (B, T), each a 1-D numpy mean (see :func:`_trapz_rows`)."""
    return np.array([r.mean() for r in y])


def _frequencies(t, Y, amp) -> list:
    """:func:`dominant_frequency` of each row of Y (B, n) on the grid t, 0 where ``amp`` ≤ the floor."""
    if t.size < 8:
        return [0.0] * Y.shape[0]
    f, mag = hann_spectrum(t, Y, dt=float(np.median(np.diff(t))))
    if mag.shape[-1] < 3:
        return [0.0] * Y.shape[0]
    k = np.argmax(mag[:, 1:], axis=-1) + 1  # strongest non-DC bin of each row
    df = f[1] - f[0]
    return [float(parabolic_peak(mag[b], int(k[b]), local_max=False) * df) if amp[b] > LC_AMPLITUDE_FLOOR else 0.0
            for b in range(Y.shape[0])]


def compute_metrics_batch(t, X, u, *, Q=None, R=None, p_ref=0.0, tail_fraction=0.25, ball_theta=0.2,
                          ball_p=1.0, converged_tol=0.01, reached_end=None, kind="cartpole") -> list[dict]:
    """Metrics (see module docstring) of B trajectories on one time grid, computed over the batch.

    Parameters
    ----------
    t : ndarray, shape (T,), T ≥ 2
        The grid, shared by the rows (every sample finite: a row that stopped early goes through
        :func:`compute_metrics`).
    X : ndarray, shape (B, T, n)
        Columns [p, θ, v, ω, ...].
    u : ndarray, shape (B, T)
    Q : ndarray (≥ 4, ≥ 4), optional; R : float or 1×1, optional
        Cost weights shared by the rows (identity and 1 when not given).
    reached_end : ndarray of bool, shape (B,)
        The run reached t_final (True for every row when not given).

    Every reduction runs along the time axis of one row at a time (the same pairwise sums, FFT and
    comparisons as a single row), so row b equals :func:`compute_metrics` of that row exactly.
    """
    t = np.asarray(t, dtype=float)
    X = np.asarray(X, dtype=float)
    u = np.asarray(u, dtype=float)
    B = X.shape[0]
    reached_end = np.ones(B, bool) if reached_end is None else np.asarray(reached_end, bool)
    p = np.ascontiguousarray(X[:, :, 0])
    e = p_ref - p
    cols: dict = {}
    cols["ise_position"] = _trapz_rows(e**2, t)
    cols["control_energy"] = _trapz_rows(np.nan_to_num(u) ** 2, t)
    horizon = t[-1] - t[0]
    tail = t >= t[-1] - tail_fraction * horizon
    tt = t[tail]
    pt = p[:, tail]
    cols["steady_state_error"] = _mean_rows(p_ref - pt)
    lc = 0.5 * (pt.max(axis=-1) - pt.min(axis=-1))
    cols["lc_amplitude"] = lc
    cols["lc_frequency_hz"] = _frequencies(tt, pt, lc)
    cols["final_position"] = p[:, -1]
    cols["max_abs_position"] = np.max(np.abs(p), axis=-1)
    cols["peak_force"] = np.max(np.abs(np.nan_to_num(u)), axis=-1) if u.shape[-1] else np.zeros(B)
    # time after which |p − p_ref| stays within SETTLE_BAND (inf if it is outside at the end)
    far = np.abs(e) > SETTLE_BAND
    last = far.shape[-1] - 1 - np.argmax(far[:, ::-1], axis=-1)  # last sample outside the band
    settle = np.where(last + 1 < t.size, t[np.minimum(last + 1, t.size - 1)], np.inf)
    cols["settle_time_1cm"] = np.where(far.any(axis=-1), settle, t[0])
    cols["residual"] = lc + np.abs(cols["steady_state_error"])
    if kind == "cartpole":
        th = np.ascontiguousarray(X[:, :, 1])
        cols["ise_angle"] = _trapz_rows(th**2, t)
        tht = th[:, tail]
        lct = 0.5 * (tht.max(axis=-1) - tht.min(axis=-1))
        cols["lc_amplitude_theta"] = lct
        cols["lc_frequency_theta_hz"] = _frequencies(tt, tht, lct)
        cols["max_abs_theta"] = np.max(np.abs(th), axis=-1)
        xs = [p - p_ref, th, X[:, :, 2], X[:, :, 3]]  # the components of x_d (elementwise: strides change no digit)
        Qm = np.eye(4) if Q is None else np.asarray(Q)[:4, :4]
        Rm = 1.0 if R is None else float(np.asarray(R).reshape(-1)[0])
        cols["cost"] = _trapz_rows(quadratic_form(xs, Qm) + Rm * u**2, t)
        # growth check: amplitude in the second half of the tail vs the first
        idx = np.flatnonzero(tail)
        h = idx.size // 2
        a1 = np.ptp(th[:, idx[:h]], axis=-1) if h > 1 else np.zeros(B)
        a2 = np.ptp(th[:, idx[h:]], axis=-1) if idx.size - h > 1 else np.zeros(B)
        # slow divergence that has not reached the bound yet; irregular stick-slip hunting well
        # inside the ball is not growth
        growing = (a2 > 1.5 * a1 + 1e-3) & (a2 > ball_theta)
        th_tail = np.max(np.abs(tht), axis=-1)
        p_tail = np.max(np.abs(pt - p_ref), axis=-1)
        stab = reached_end & (th_tail <= ball_theta) & (p_tail <= ball_p) & ~growing
        cols["stabilized"] = stab
        cols["converged"] = stab & (th_tail <= converged_tol) & (p_tail <= converged_tol)
    else:  # block: no pole to hold; "converged" = at rest at the reference over the tail
        cols["stabilized"] = reached_end.copy()
        cols["converged"] = reached_end & (np.max(np.abs(pt - p_ref), axis=-1) <= converged_tol) \
            & (np.max(np.abs(X[:, tail, 1]), axis=-1) <= converged_tol)
    names = list(cols)
    flags = ("stabilized", "converged")
    conv = [(n, bool if n in flags else float, cols[n]) for n in names]
    return [{n: typ(v[b]) for n, typ, v in conv} for b in range(B)]
