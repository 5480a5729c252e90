"""Offline spectral identification of a disturbance signal (docs/physics.md § AAD compensator).

Over a window after the transient the signal is de-meaned, Hann-windowed and Fourier transformed
(:mod:`fricctl.analysis.spectrum`); the dominant peaks give ω_j (a fixed number, or all peaks whose
power is at least ``power_threshold`` × the largest). Each peak is refined beyond the bin spacing
Δf = 1/T_w by parabolic interpolation of the log-magnitude, then by a nonlinear least-squares fit
of ``c + Σ a_j sin ω_j t + b_j cos ω_j t`` to the samples over the ω_j (variable projection: the
linear coefficients are solved exactly for each trial ω).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fricctl.analysis.spectrum import hann_spectrum, parabolic_peak, pick_peaks

#: a disturbance whose strongest spectral peak is below this amplitude (N) is not oscillating (e.g. a
#: stuck cart: d is the constant holding force); nothing is compensated
MIN_PEAK_AMPLITUDE = 1e-4


@dataclass
class Identification:
    """Result of the offline spectral identification of a disturbance signal."""

    frequencies_hz: np.ndarray  # refined, chosen frequencies (Hz), by decreasing power
    coarse_hz: np.ndarray  # parabolic-interpolation estimates (Hz)
    amplitudes: np.ndarray  # A_j from the least-squares fit
    phases: np.ndarray  # φ_j (rad) at the window's time origin t = 0 of the run
    spectrum_freqs: np.ndarray  # Hz
    spectrum_magnitude: np.ndarray  # amplitude spectrum, 2|Y|/Σw (a sinusoid of amplitude A peaks at ≈A)
    bin_hz: float
    window: tuple[float, float]
    method: str = "fft+parabolic+nls"
    nls_ok: bool = True
    offset: float = 0.0


def sinusoid_design(t: np.ndarray, omegas: np.ndarray) -> np.ndarray:
    """Columns [1, sin ω_1 t, cos ω_1 t, sin ω_2 t, …]."""
    cols = [np.ones_like(t)]
    for w in omegas:
        cols += [np.sin(w * t), np.cos(w * t)]
    return np.column_stack(cols)


def fit_sinusoids(t, y, omegas) -> tuple[np.ndarray, np.ndarray]:
    """Linear least squares of y ≈ c + Σ α_j1 sin ω_j t + α_j2 cos ω_j t. Returns (coef, residual)."""
    A = sinusoid_design(t, omegas)
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    return coef, y - A @ coef


def refine_frequencies(t, y, f0_hz, bin_hz) -> tuple[np.ndarray, bool]:
    """Nonlinear least-squares refinement of the frequencies (variable projection).

    Minimises ‖y − Φ(ω) c*(ω)‖² over ω, with c*(ω) the linear least-squares coefficients, each
    ω_j bounded to its estimate ± 1 bin. Returns (frequencies in Hz, success); on failure the
    start values are returned.
    """
    f0 = np.asarray(f0_hz, dtype=float)
    if f0.size == 0:
        return f0, True
    ts = t - t[0]  # better conditioned; frequencies do not depend on the origin
    scale = np.std(y) or 1.0

    def resid(f):
        return fit_sinusoids(ts, y / scale, 2 * np.pi * f)[1]

    lo = np.maximum(f0 - bin_hz, 1e-9)
    hi = f0 + bin_hz
    try:
        from scipy.optimize import least_squares  # imported when used: 0.12 s, which a sweep without the AAD never needs

        sol = least_squares(resid, f0, bounds=(lo, hi), x_scale=bin_hz, xtol=1e-12, ftol=1e-12, gtol=1e-12,
                            max_nfev=200)
    except (ValueError, np.linalg.LinAlgError):
        return f0, False
    if not sol.success or not np.all(np.isfinite(sol.x)) or sol.cost > 0.5 * np.sum(resid(f0) ** 2) + 1e-300:
        return f0, False
    return sol.x, True


def identify(t, y, window: tuple[float, float], harmonics: int = 3, power_threshold: float = 0.05,
             lowpass: float | None = None) -> Identification:
    """Dominant frequencies of y(t) in ``window`` (see module docstring).

    Parameters
    ----------
    t, y : arrays
        Uniformly sampled disturbance signal.
    window : (t0, t1)
        Analysis window (s).
    harmonics : int
        Number of frequencies; 0 = automatic by ``power_threshold``.
    power_threshold : float
        Automatic mode: keep peaks whose power is at least this fraction of the strongest.
    lowpass : float, optional
        y is d through λ/(s + λ) with this λ (rad/s), as the observer's r is: the spectrum is divided
        by |H(jω)| = 1/√(1 + (ω/λ)²) before peaks are ranked, and the fitted amplitudes and phases
        are corrected by 1/|H| and +atan(ω/λ), so the result describes d, not r.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    sel = (t >= window[0] - 1e-12) & (t <= window[1] + 1e-12) & np.isfinite(y)
    tw, yw = t[sel], y[sel]
    if tw.size < 16:
        raise ValueError(f"identification window [{window[0]:g}, {window[1]:g}] s holds only {tw.size} samples")
    freqs, mag = hann_spectrum(tw, yw)
    if lowpass is not None:
        mag = mag * np.sqrt(1.0 + (2 * np.pi * freqs / lowpass) ** 2)
    bin_hz = float(freqs[1] - freqs[0])
    peaks = pick_peaks(mag, harmonics, power_threshold)
    coarse = np.array([parabolic_peak(mag, k) * bin_hz for k in peaks])
    fine, ok = refine_frequencies(tw, yw, coarse, bin_hz)
    coef, _ = fit_sinusoids(tw, yw, 2 * np.pi * fine)
    a1, a2 = coef[1::2], coef[2::2]
    amps, phases = np.hypot(a1, a2), np.arctan2(a2, a1)
    if lowpass is not None:
        wl = 2 * np.pi * np.asarray(fine) / lowpass
        amps = amps * np.sqrt(1.0 + wl**2)
        phases = np.angle(np.exp(1j * (phases + np.arctan(wl))))
    return Identification(
        frequencies_hz=np.asarray(fine), coarse_hz=coarse, amplitudes=amps, phases=phases,
        spectrum_freqs=freqs, spectrum_magnitude=mag, bin_hz=bin_hz, window=(float(tw[0]), float(tw[-1])),
        nls_ok=ok, offset=float(coef[0]),
    )


__all__ = ["Identification", "identify", "refine_frequencies", "fit_sinusoids", "sinusoid_design",
           "MIN_PEAK_AMPLITUDE"]
