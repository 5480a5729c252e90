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

import functools

import numpy as np

from fricctl.analysis.compiled import SETTLE_BAND, row_metrics
from fricctl.analysis.spectrum import hann_spectrum, parabolic_peak, strongest_bin

LC_AMPLITUDE_FLOOR = 1e-6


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
    of one row (fewer than 2 samples left: not stabilized, with their number ``n_samples``)."""
    return compute_metrics_rows([t], [X], [u], Q=Q, R=R, p_ref=p_ref, tail_fraction=tail_fraction,
                                ball_theta=ball_theta, ball_p=ball_p, converged_tol=converged_tol,
                                reached_end=[reached_end], kind=kind)[0]


def _finite_part(t, X, u):
    """The samples (t, X, u) of one row with a finite p and θ."""
    t, X, u = np.asarray(t, dtype=float), np.asarray(X, dtype=float), np.asarray(u, dtype=float)
    ok = np.all(np.isfinite(X[:, :2]), axis=1)
    return (t[ok], X[ok], u[ok]) if not ok.all() else (t, X, u)


#: the metrics of a cart-pole row in their order (the columns of :func:`row_metrics`' output, which
#: adds a last one: 1 when p and θ are finite throughout)
NAMES = ("ise_position", "control_energy", "steady_state_error", "lc_amplitude", "lc_frequency_hz",
         "final_position", "max_abs_position", "peak_force", "settle_time_1cm", "residual",
         "ise_angle", "lc_amplitude_theta", "lc_frequency_theta_hz", "max_abs_theta", "cost",
         "stabilized", "converged")
#: the columns of a block row (no pole: no angle metrics, no cost)
_BLOCK_COLS = list(range(10)) + [15, 16]
_FLAGS = ("stabilized", "converged")


@functools.lru_cache(maxsize=64)
def _hann(n: int) -> tuple[np.ndarray, float]:
    """``np.hanning(n)`` and its sum (read-only: shared by the calls)."""
    w = np.hanning(n)
    w.flags.writeable = False
    return w, w.sum()


def _frequencies(W, amp, df, wsum) -> np.ndarray:
    r"""The limit-cycle frequency (Hz) of each row: :func:`dominant_frequency` of its tail, from its
    windowed, de-meaned samples W (B, n) = :math:`(y - \bar y) w` and its bin spacing Δf (B,); 0 where
    ``amp`` ≤ :data:`LC_AMPLITUDE_FLOOR` or n < 8.

    :math:`|Y_k| = 2 |\mathrm{rfft}(W)_k| / \sum w` (:func:`fricctl.analysis.spectrum.hann_spectrum`),
    k the strongest bin above DC, f = (k + δ) Δf with the log-parabola offset
    δ = ½ (a − c)/(a − 2b + c) of :func:`fricctl.analysis.spectrum.parabolic_peak` (``local_max=False``),
    here over the rows at once: the same numpy operations on the same numbers (the FFT of a row does not
    depend on the other rows, and numpy's log of an array is its log of each element), so the same digits.
    """
    f = np.zeros(W.shape[0])
    rows = np.flatnonzero(amp > LC_AMPLITUDE_FLOOR)
    if W.shape[1] < 8 or rows.size == 0:
        return f
    mag = 2.0 * np.abs(np.fft.rfft(W[rows])) / wsum
    n = mag.shape[-1]
    k = np.argmax(mag[:, 1:], axis=-1) + 1  # the strongest non-DC bin of each row
    inner = k < n - 1
    kc = np.where(inner, k, 1)
    r = np.arange(rows.size)
    ma, mb, mc = mag[r, kc - 1], mag[r, kc], mag[r, kc + 1]
    low = np.where(mb < ma, mb, ma)  # min(a, b, c) as Python's min compares
    low = np.where(mc < low, mc, low)
    with np.errstate(all="ignore"):  # the rows that fail the test below keep k
        a, b, c = np.log(ma), np.log(mb), np.log(mc)
        den = a - 2 * b + c
        delta = np.where(den != 0, 0.5 * (a - c) / den, 0.0)
    peak = np.where(inner & ~(low <= 0), k + delta, k.astype(float))
    f[rows] = peak * df[rows]
    return f


class _Grid:
    """A time grid's tail (indices of t ≥ t_end − tail_fraction · horizon), window and bin spacing
    Δf = ``rfftfreq(n, median Δt)[1]`` − ``[0]`` of the tail's spectrum."""

    __slots__ = ("t", "tail", "w", "wsum", "df")

    def __init__(self, t, tail_fraction):
        self.t = t = np.ascontiguousarray(t, dtype=float)
        self.tail = np.flatnonzero(t >= t[-1] - tail_fraction * (t[-1] - t[0]))
        nt = self.tail.size
        self.w, self.wsum = _hann(nt)
        self.df = 0.0
        if nt >= 8:
            # the median spacing: a run that ended between two grid points appends its last state off the grid
            f = np.fft.rfftfreq(nt, float(np.median(np.diff(t[self.tail]))))
            self.df = f[1] - f[0]


def compute_metrics_rows(ts, X, u, *, Q=None, R=None, p_ref=0.0, tail_fraction=0.25, ball_theta=0.2,
                         ball_p=1.0, converged_tol=0.01, reached_end=None, kind="cartpole",
                         slow: tuple[int, float] | None = None) -> list[dict]:
    """:func:`compute_metrics` of B rows, row b on its own grid ``ts[b]`` (rows that share a grid pass
    the same array: its tail and spectrum set-up are computed once).

    Each row is measured by one compiled pass (:func:`fricctl.analysis.compiled.row_metrics`, numpy's
    arithmetic in numpy's order); the limit-cycle frequencies of the rows whose tails have one length
    by one FFT over them (:func:`_frequencies`). A row with a non-finite p or θ sample is measured
    without those samples, as :func:`compute_metrics` does. Parameters as :func:`compute_metrics_batch`;
    ``slow`` = (column c, speed s): each row's metrics also hold ``n_slow``, the number of its samples
    with |x[:, c]| < s (in the same pass over the trajectory).
    """
    B = len(X)
    reached_end = np.ones(B, bool) if reached_end is None else np.asarray(reached_end, bool)
    cartpole = kind == "cartpole"
    Qm = np.eye(4) if Q is None or not cartpole else np.ascontiguousarray(np.asarray(Q, dtype=float)[:4, :4])
    Rm = 1.0 if R is None else float(np.asarray(R).reshape(-1)[0])
    grids: dict = {}
    rows = []
    by_length: dict = {}
    for b in range(B):
        t = ts[b]
        g = grids.get(id(t))
        if g is None:
            if np.size(t) < 2:
                rows.append(None)
                continue
            g = grids[id(t)] = (_Grid(t, tail_fraction), t)  # t kept: its id stays unique
        g = g[0]
        rows.append(g)
        by_length.setdefault(g.tail.size, []).append(b)
    out = np.zeros((B, len(NAMES) + 2))
    slow_col, slow_speed = (-1, 0.0) if slow is None else (int(slow[0]), float(slow[1]))
    wins = {}
    scalars = (Rm, float(p_ref), cartpole)
    limits = (float(ball_theta), float(ball_p), float(converged_tol))
    for nt, idx in by_length.items():
        wp = np.empty((len(idx), nt))
        wth = np.empty((len(idx), nt)) if cartpole else wp
        wins[nt] = (idx, wp, wth)
        for i, b in enumerate(idx):
            g = rows[b]
            xb = np.ascontiguousarray(X[b], dtype=float)
            ub = np.ascontiguousarray(u[b], dtype=float)
            T = g.t.size
            if xb.shape[0] != T or ub.shape != (T,) or xb.shape[1] < max(4 if cartpole else 2, slow_col + 1):
                raise ValueError(f"row {b}: x {xb.shape} and u {ub.shape} do not fit its grid of {T} samples")
            row_metrics(g.t, xb, ub, g.tail, Qm, *scalars, bool(reached_end[b]), *limits, g.w, slow_col, slow_speed,
                        out[b], wp[i], wth[i])
    for nt, (idx, wp, wth) in wins.items():
        df = np.array([rows[b].df for b in idx])
        wsum = rows[idx[0]].wsum
        out[idx, 4] = _frequencies(wp, out[idx, 3], df, wsum)
        if cartpole:
            out[idx, 12] = _frequencies(wth, out[idx, 11], df, wsum)
    finite = out[:, len(NAMES)] == 1.0
    n_slow = out[:, len(NAMES) + 1].astype(int).tolist()
    cols = list(range(len(NAMES))) if cartpole else _BLOCK_COLS
    names = [NAMES[c] for c in cols]
    vals = out[:, cols].tolist()
    mets: list = []
    for b in range(B):
        if rows[b] is None or not finite[b]:  # not ≥ 2 samples all finite: the finite part alone
            tb, xb, ub = _finite_part(ts[b], X[b], u[b])
            m = ({"stabilized": False, "converged": False, "n_samples": int(tb.size)} if tb.size < 2 else
                 compute_metrics_rows([tb], [xb], [ub], Q=Q, R=R, p_ref=p_ref, tail_fraction=tail_fraction,
                                      ball_theta=ball_theta, ball_p=ball_p, converged_tol=converged_tol,
                                      reached_end=reached_end[b:b + 1], kind=kind)[0])
            if slow is not None:
                m["n_slow"] = int(np.count_nonzero(np.abs(np.asarray(X[b], float)[:, slow_col]) < slow_speed))
            mets.append(m)
            continue
        m = dict(zip(names, vals[b]))
        for n in _FLAGS:
            m[n] = m[n] == 1.0
        if slow is not None:
            m["n_slow"] = n_slow[b]
        mets.append(m)
    return mets


def compute_metrics_batch(t, X, u, *, Q=None, R=None, p_ref=0.0, tail_fraction=0.25, ball_theta=0.2,
                          ball_p=1.0, converged_tol=0.01, reached_end=None, kind="cartpole") -> list[dict]:
    """Metrics (see module docstring) of B trajectories on one time grid.

    Parameters
    ----------
    t : ndarray, shape (T,), T ≥ 2
        The grid, shared by the rows.
    X : ndarray, shape (B, T, n), or a sequence of B arrays (T, n)
        Columns [p, θ, v, ω, ...] (a block: [p, v, ...]).
    u : ndarray, shape (B, T), or a sequence of B arrays (T,)
    Q : ndarray (≥ 4, ≥ 4), optional; R : float or 1×1, optional
        Cost weights shared by the rows (identity and 1 when not given).
    reached_end : ndarray of bool, shape (B,)
        The run reached t_final (True for every row when not given).

    Row b equals :func:`compute_metrics` of that row exactly (:func:`compute_metrics_rows`, every row
    on the grid t).
    """
    t = np.ascontiguousarray(t, dtype=float)
    return compute_metrics_rows([t] * len(X), X, u, Q=Q, R=R, p_ref=p_ref, tail_fraction=tail_fraction,
                                ball_theta=ball_theta, ball_p=ball_p, converged_tol=converged_tol,
                                reached_end=reached_end, kind=kind)


#: Contact speed below which a sample counts as stuck in the stick metrics (m/s): the LuGre plant's
#: ``stuck_fraction`` threshold (:func:`fricctl.experiment.measure._slow`), applied to every plant alike
STICK_SPEED = 1e-4
#: Shortest stick phase the breakaway metrics count (s, first to last slow sample): a velocity that only
#: passes through zero (a sign reversal while sliding, a bristle ring-down) is not a stick phase
STICK_MIN_DURATION = 0.01


def stick_phases(t, v, speed: float = STICK_SPEED, min_duration: float = STICK_MIN_DURATION) -> list:
    """The stick phases of a velocity record: ``(i0, i1)`` index ranges (i1 exclusive) of the maximal runs of
    samples with |v| < ``speed`` whose first and last samples are at least ``min_duration`` apart (to 1e-9
    relative: the save grid's round-off)."""
    t = np.asarray(t, dtype=float)
    slow = np.abs(np.asarray(v, dtype=float)) < speed
    if slow.size == 0:
        return []
    d = np.diff(np.r_[0, slow.astype(np.int8), 0])
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    least = min_duration * (1 - 1e-9)  # a phase of exactly min_duration on a grid of its divisors counts
    return [(int(a), int(b)) for a, b in zip(starts, ends) if t[b - 1] - t[a] >= least]


def slow_time(t, v, speed: float = STICK_SPEED) -> float:
    """Time (s) with |v| < ``speed``, v linear between the samples: on each interval the length of the part
    where the line from v_k to v_k+1 lies strictly inside (−speed, speed)."""
    t = np.asarray(t, dtype=float)
    v = np.asarray(v, dtype=float)
    if t.size < 2:
        return 0.0
    v0, v1 = v[:-1], v[1:]
    dv = v1 - v0
    flat = dv == 0
    with np.errstate(divide="ignore", invalid="ignore"):
        a = np.where(flat, 0.0, (-speed - v0) / dv)
        b = np.where(flat, 0.0, (speed - v0) / dv)
    lo = np.clip(np.minimum(a, b), 0.0, 1.0)
    hi = np.clip(np.maximum(a, b), 0.0, 1.0)
    share = np.where(flat, (np.abs(v0) < speed).astype(float), hi - lo)
    share = np.where(np.isfinite(share), share, 0.0)
    return float(np.sum(share * np.diff(t)))


def stick_metrics(t, v, speed: float = STICK_SPEED, min_duration: float = STICK_MIN_DURATION) -> dict:
    """Stick/slip metrics of a contact velocity record v(t), one definition for every friction model.

    * ``slow_fraction``: share of the time with |v| < ``speed``, v linear between samples (:func:`slow_time`;
      a set-valued plant's stick phases and a LuGre plant's presliding alike; for LuGre it is
      ``stuck_fraction`` without the rounding to whole samples);
    * ``breakaway_times``: when |v| rises through ``speed`` at the end of each stick phase
      (:func:`stick_phases`; a phase that lasts to the end has none), interpolated linearly in |v| between the
      phase's last sample and the next, so that a time is not rounded to the save grid;
    * ``n_breakaways``, ``first_breakaway_time`` (NaN: none) and ``stick_slip_period``, the median interval
      between successive breakaways (NaN: fewer than two).
    """
    t = np.asarray(t, dtype=float)
    v = np.asarray(v, dtype=float)
    n = t.size
    span = float(t[-1] - t[0]) if n > 1 else 0.0
    av = np.abs(v)
    times = []
    for _, b in stick_phases(t, v, speed, min_duration):
        if b < n:  # av[b - 1] < speed ≤ av[b]
            times.append(float(t[b - 1] + (speed - av[b - 1]) / (av[b] - av[b - 1]) * (t[b] - t[b - 1])))
    return {"slow_fraction": slow_time(t, v, speed) / span if span > 0 else float(n == 1 and abs(v[0]) < speed),
            "n_breakaways": len(times),
            "first_breakaway_time": times[0] if times else float("nan"),
            "stick_slip_period": float(np.median(np.diff(times))) if len(times) > 1 else float("nan"),
            "breakaway_times": times}
