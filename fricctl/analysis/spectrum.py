"""One spectrum helper for metrics and identification (docs/physics.md § Metrics, § AAD compensator).

A uniformly sampled signal is de-meaned, Hann-windowed and Fourier transformed
(:func:`hann_spectrum`); peaks are local maxima of the amplitude spectrum (:func:`pick_peaks`),
refined beyond the bin spacing by the vertex of the parabola through the log-magnitude at the
peak and its neighbours (:func:`parabolic_peak`). The log makes the refinement independent of the
spectrum's scale, so the normalisation of |Y| does not move a frequency.
"""

from __future__ import annotations

import numpy as np

#: peaks weaker than this fraction of the strongest peak's power are never picked (Hann side lobes
#: are at −31 dB = 7.9e-4)
PEAK_FLOOR = 1e-3
#: minimum separation (bins) between picked peaks; the Hann main lobe is ±2 bins wide
PEAK_SEPARATION = 3


def hann_spectrum(t: np.ndarray, y: np.ndarray, dt: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Amplitude spectrum of the de-meaned, Hann-windowed signal on a uniform grid.

    ``|Y_k| = 2 |Σ_n w_n (y_n − ȳ) e^{−2πi k n/N}| / Σ_n w_n``, so a sinusoid of amplitude A on a
    bin has peak A (and ≥ 0.85 A anywhere between bins). ``dt``: the sample spacing, by default
    (t_N − t_1)/(N − 1). ``y`` may hold several signals along its first axes (the transform runs along
    the last one, each row as on its own). Returns (frequencies in Hz, |Y|).
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if dt is None:
        dt = (t[-1] - t[0]) / (t.size - 1)
    n = y.shape[-1]
    w = np.hanning(n)
    # the mean of each row on its own (a 1-D pairwise sum: an axis reduction may sum in another order)
    mean = y.mean() if y.ndim == 1 else np.array([r.mean() for r in y.reshape(-1, n)]).reshape(*y.shape[:-1], 1)
    Y = np.fft.rfft((y - mean) * w)
    return np.fft.rfftfreq(n, dt), 2.0 * np.abs(Y) / w.sum()


def pick_peaks(mag: np.ndarray, n: int, power_threshold: float = 0.05) -> np.ndarray:
    """Indices of the dominant spectral peaks (local maxima, DC bin excluded).

    ``n > 0``: the n strongest; ``n = 0``: all with power |Y|² ≥ power_threshold × the strongest.
    Peaks below ``PEAK_FLOOR`` of the strongest power or within ``PEAK_SEPARATION`` bins of a
    stronger picked peak are skipped (Hann side lobes and leakage).
    """
    k = np.arange(1, mag.size - 1)
    is_max = (mag[k] > mag[k - 1]) & (mag[k] >= mag[k + 1])
    cand = k[is_max]
    if cand.size == 0:
        return np.zeros(0, dtype=int)
    cand = cand[np.argsort(mag[cand])[::-1]]
    pmax = mag[cand[0]] ** 2
    floor = pmax * (power_threshold if n == 0 else PEAK_FLOOR)
    chosen: list[int] = []
    for c in cand:
        if mag[c] ** 2 < floor:
            break
        if any(abs(c - q) < PEAK_SEPARATION for q in chosen):
            continue
        chosen.append(int(c))
        if n > 0 and len(chosen) >= n:
            break
    return np.array(chosen, dtype=int)


def parabolic_peak(mag: np.ndarray, k: int, local_max: bool = True) -> float:
    """Fractional bin of the peak at k: vertex of the parabola through log|Y| at k−1, k, k+1.

    δ = ½ (a − c)/(a − 2b + c), with a, b, c = log|Y_{k−1}|, log|Y_k|, log|Y_{k+1}|.

    ``local_max=True`` (k is a local maximum, as :func:`pick_peaks` returns): a parabola that does
    not open downwards gives δ = 0, and |δ| ≤ ½. ``local_max=False`` (k is only the strongest bin,
    as for the limit-cycle frequency of :mod:`fricctl.analysis.metrics`, whose stored numbers use
    this form): the vertex of any non-degenerate parabola, δ unbounded — at a spectrum still falling
    from DC it extrapolates towards the lower neighbour.
    """
    if k < 1 or k >= mag.size - 1 or min(mag[k - 1], mag[k], mag[k + 1]) <= 0:
        return float(k)
    a, b, c = np.log(mag[k - 1]), np.log(mag[k]), np.log(mag[k + 1])
    den = a - 2 * b + c
    if not local_max:
        return float(k + (0.5 * (a - c) / den if den != 0 else 0.0))
    delta = 0.5 * (a - c) / den if den < 0 else 0.0
    return float(k + np.clip(delta, -0.5, 0.5))


def strongest_bin(mag: np.ndarray) -> int:
    """Index of the largest |Y_k| over k ≥ 1 (the DC bin excluded)."""
    return int(np.argmax(mag[1:]) + 1)


__all__ = ["hann_spectrum", "pick_peaks", "parabolic_peak", "strongest_bin", "PEAK_FLOOR", "PEAK_SEPARATION"]
