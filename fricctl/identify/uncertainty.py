"""Uncertainty of a least-squares fit at its optimum: covariance, intervals, correlation, identifiability.

For residuals r(θ) ∈ ℝⁿ with Jacobian J = ∂r/∂θ at the optimum θ̂ (p parameters)::

    s² = ‖r(θ̂)‖² / (n − p)                    (residual variance)
    C  = s² (JᵀJ)⁻¹                           (covariance, Gauss–Newton; pseudo-inverse by SVD)
    se_i = sqrt(C_ii),  ρ_ij = C_ij / (se_i se_j)
    θ̂_i ± t_{0.975, n−p} se_i                 (95 % interval, Student t)

(Seber & Wild, *Nonlinear Regression*, 1989, § 5.1). The intervals are exact for a linear model with
independent Gaussian errors and asymptotic otherwise; residuals that are correlated in time (a
filtered or quantised time series) make them too narrow, which the docs say where it applies.

A parameter the data cannot determine shows as a tiny singular value of the column-scaled J
(its direction is flat), or as an interval wider than the value itself: both are reported as
warnings, never hidden (:func:`identifiability`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.stats

#: Relative singular value below which a direction of the scaled Jacobian counts as not determined.
SV_TOL = 1e-6


@dataclass
class FitStats:
    """Values with their statistics (see the module docstring for the formulas)."""

    names: list
    values: np.ndarray
    stderr: np.ndarray
    ci_low: np.ndarray
    ci_high: np.ndarray
    corr: np.ndarray
    rss: float
    n: int
    dof: int
    rms: float
    singular_values: np.ndarray
    warnings: list = field(default_factory=list)
    bootstrap: dict | None = None  # name -> (low, high) 95 % percentile interval, and "n"
    #: per parameter: None, "lower" or "upper" (the estimate at that bound of its physical range)
    at_bound: list = field(default_factory=list)
    #: per parameter: how its ci_low/ci_high were made ("linearised" or "profile")
    interval_method: list = field(default_factory=list)
    #: per parameter: the physical range (low, high) its interval is kept in (None: not checked)
    ranges: list = field(default_factory=list)
    #: the linearised interval, kept when a profile interval replaces it (benchmarks)
    lin_low: np.ndarray | None = None
    lin_high: np.ndarray | None = None
    #: what the profile intervals used (cut, convention), when any was computed
    profile: dict | None = None
    #: a robust fit's loss: {"loss", "f_scale", "objective"} (None: least squares)
    loss: dict | None = None

    def as_dict(self) -> dict:
        return {n: float(v) for n, v in zip(self.names, self.values)}


def summarize(resid: np.ndarray, J: np.ndarray, names, values, units: dict | None = None,
              at_bound=(), hac: bool = False, extra_cov: np.ndarray | None = None,
              cov: np.ndarray | None = None) -> FitStats:
    """Statistics of the fit whose residuals at the optimum are ``resid`` and Jacobian ``J`` (n × p).

    ``hac``: residuals correlated in time (a simulated record): the covariance is Newey–West's
    instead of s²(JᵀJ)⁻¹ (:func:`newey_west`). ``extra_cov`` (p × p, in the parameters' units) is
    added to the covariance: an error source the residuals do not show (noise in a model's input).
    ``cov`` (p × p, the parameters' units): the covariance, computed by the caller, replaces both
    (the output-error route: :mod:`fricctl.identify.oecov`); J still gives identifiability.
    """
    resid = np.asarray(resid, float)
    J = np.asarray(J, float)
    n, p = J.shape
    dof = max(n - p, 1)
    rss = float(resid @ resid)
    if p == 0:  # a prediction, nothing fitted
        e = np.zeros(0)
        return FitStats(list(names), np.asarray(values, float), e, e, e, np.zeros((0, 0)), rss, n, n,
                        float(np.sqrt(rss / n)) if n else float("nan"), e)
    s2 = rss / dof
    given = cov
    scale = np.linalg.norm(J, axis=0)
    scale[scale == 0] = 1.0
    Js = J / scale  # column-scaled: singular values independent of the parameters' units
    U, sv, Vt = np.linalg.svd(Js, full_matrices=False)
    good = sv > SV_TOL * sv[0] if sv.size and sv[0] > 0 else np.zeros(p, bool)
    inv = np.zeros(p)
    inv[good] = 1.0 / sv[good] ** 2
    cov_s = (Vt.T * inv) @ Vt
    cov = s2 * cov_s / np.outer(scale, scale)
    if hac:
        Jpinv = (Vt.T * np.where(good, 1.0 / np.where(sv > 0, sv, 1), 0.0)) @ U.T  # (JsᵀJs)⁻¹ Jsᵀ
        cov = newey_west(resid, Jpinv) / np.outer(scale, scale)
    if extra_cov is not None:
        cov = cov + np.asarray(extra_cov, float)
    if given is not None:
        cov = np.asarray(given, float)
    se = np.sqrt(np.clip(np.diag(cov), 0, None))
    # a flat direction: its parameters get an infinite standard error, not a pseudo-inverse's zero
    flat_params = set()
    for k in np.flatnonzero(~good):
        for i in np.flatnonzero(np.abs(Vt[k]) > 0.1):
            flat_params.add(int(i))
    for i in flat_params:
        se[i] = np.inf
    tq = float(scipy.stats.t.ppf(0.975, dof))
    values = np.asarray(values, float)
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se, se)
    corr[~np.isfinite(corr)] = np.nan
    np.fill_diagonal(corr, 1.0)
    st = FitStats(list(names), values, se, values - tq * se, values + tq * se, corr, rss, n, n - p,
                  float(np.sqrt(rss / n)) if n else float("nan"), sv)
    st.warnings = identifiability(st, flat_params, at_bound)
    return st


def newey_west(resid: np.ndarray, Jpinv: np.ndarray, L: int | None = None) -> np.ndarray:
    """Heteroscedasticity- and autocorrelation-consistent covariance (Newey & West, Econometrica 55, 1987).

    With the score g_t = J_tᵀ r_t and A = (JᵀJ)⁻¹ (here ``Jpinv`` = A Jᵀ)::

        C = A (Γ₀ + Σ_{l=1}^{L} (1 − l/(L+1)) (Γ_l + Γ_lᵀ)) A,   Γ_l = Σ_t g_t g_{t+l}ᵀ

    L is :func:`bandwidth` unless given: the length over which the errors of a simulated record stay
    correlated. ``resid`` (n,) gives one (p, p) matrix; (n, K) gives K of them, (K, p, p), each with
    the same L (the cross-products by FFT, O(n log n) per pair of parameters).
    """
    R = np.asarray(resid, float)
    one = R.ndim == 1
    R = R[:, None] if one else R
    n = R.shape[0]
    if L is None:
        L = bandwidth(R[:, 0])
    L = int(min(L, n - 1))
    W = Jpinv[None, :, :] * R.T[:, None, :]  # (K, p, n): column t of each is A J_tᵀ r_t
    F = np.fft.rfft(W, 2 * n, axis=-1)
    X = np.fft.irfft(np.conj(F[:, :, None, :]) * F[:, None, :, :], 2 * n, axis=-1)[..., :L + 1]  # Σ_t W_i,t W_j,t+l
    w = 1 - np.arange(L + 1) / (L + 1)
    G = np.einsum("kijl,l->kij", X[..., 1:], w[1:]) if L else np.zeros(X.shape[:3])
    C = X[..., 0] + G + np.swapaxes(G, 1, 2)
    return C[0] if one else C


def _autocov(r: np.ndarray) -> np.ndarray:
    """Autocovariances γ_l = Σ_t r_t r_{t+l} / n, l = 0 … n−1 (r centred), by FFT."""
    n = r.size
    f = np.fft.rfft(r, 2 * n)
    return np.fft.irfft(f * np.conj(f))[:n] / n


def bandwidth(resid: np.ndarray) -> int:
    """Lag window L of the long-run variance, chosen from the data's autocorrelation ρ_l.

    L is the **last** lag up to n/4 where ρ_l exceeds max(0.05, 2/√n) (above its estimate's noise),
    at least n^{1/3}. The last, not the first: the quantisation error of a periodically forced record
    repeats every period (ρ ≈ 0.45 one 0.5 s period later in the pre-sliding sine, after falling
    below 0.05 within two samples), and a window cut at the first drop would treat the periods as
    independent.
    """
    r = np.asarray(resid, float) - np.mean(resid)
    n = r.size
    g = _autocov(r)
    lo = int(round(n ** (1 / 3)))
    if n < 8 or g[0] <= 0:
        return int(min(lo, max(n // 4, 0)))
    ac = g[: n // 4 + 1] / g[0]
    above = np.flatnonzero(ac[1:] > max(0.05, 2 / np.sqrt(n))) + 1
    L = int(above[-1]) if above.size else 0
    return int(min(max(L, lo), n // 4))


def mean_variance(x: np.ndarray) -> float:
    """Variance of the mean of a series whose samples may be correlated (Bartlett long-run variance)::

        Var(x̄) = (γ₀ + 2 Σ_{l=1}^{L} (1 − l/(L+1)) γ_l) / N,   γ_l the autocovariance at lag l

    with L from :func:`bandwidth`; for white samples this is s²/N.
    """
    r = np.asarray(x, float) - np.mean(x)
    n = r.size
    if n < 2:
        return 0.0
    g = _autocov(r)
    if g[0] <= 0:
        return 0.0
    L = bandwidth(r)
    lags = np.arange(1, L + 1)
    return float(max(g[0] + 2 * np.sum((1 - lags / (L + 1)) * g[1:L + 1]), 0.0) / n)


def identifiability(st: FitStats, flat_params=(), at_bound=()) -> list[str]:
    """Warnings about parameters the data does not determine (flat direction, interval wider than the value)."""
    out = []
    if st.n - len(st.names) <= 0:
        out.append(f"only {st.n} data for {len(st.names)} parameters: no residual degrees of freedom")
    for i, name in enumerate(st.names):
        if i in flat_params:
            out.append(f"{name}: not identifiable from these data (flat direction of the Jacobian, "
                       f"singular value < {SV_TOL:g} of the largest)")
        elif np.isfinite(st.stderr[i]) and st.stderr[i] * 1.96 > abs(st.values[i]):
            out.append(f"{name}: poorly determined (95 % interval ±{1.96 * st.stderr[i]:.3g} wider than the "
                       f"value {st.values[i]:.3g})")
        if name in at_bound:
            out.append(f"{name}: at its bound ({st.values[i]:.3g}); the interval assumes an interior optimum")
    return out


def percentile_intervals(samples: np.ndarray, names) -> dict:
    """95 % percentile intervals of bootstrap replicates (rows) per parameter (columns)."""
    lo, hi = np.percentile(samples, [2.5, 97.5], axis=0)
    return {n: (float(a), float(b)) for n, a, b in zip(names, lo, hi)}


__all__ = ["FitStats", "summarize", "newey_west", "bandwidth", "mean_variance", "identifiability", "percentile_intervals", "SV_TOL"]
