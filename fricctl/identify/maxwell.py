r"""GMS element stiffnesses from a presliding record: a non-negative least squares on play operators.

In presliding (|v| ≪ v_s, so s(v) = F_s) each GMS element is, in the limit C → ∞, a Maxwell-slip element: a
spring k_i whose deflection is the play operator of the displacement x with half-width Δ_i = α_i F_s/k_i,

.. math::

    z_i[n] = \min(Δ_i, \max(−Δ_i, z_i[n−1] + x[n] − x[n−1])),\qquad z_i[0] = 0,

so the friction force F = Σ_i k_i z_i is *linear* in the stiffnesses once the break points Δ_i are fixed
(Lampaert, Al-Bender, Swevers 2002; Al-Bender et al. 2005): the columns z_i are computed from x alone and
k ≥ 0 is the non-negative least-squares solution of Z k ≈ F (:func:`fit_stiffnesses`, ``scipy.optimize.nnls``).
A record shows only the break points its strokes reach: an element with Δ_i beyond the largest stroke is a pure
spring, and the sum of the pure springs' stiffnesses is all the record determines of them
(:func:`break_points` therefore puts one element at Δ = ∞, the others at a round spacing inside the largest stroke). The shares follow from the thresholds k_i Δ_i and
the static level F_s of a separate (staircase / break-away) fit: α_i = k_i Δ_i / F_s, the pure spring taking
the rest (:func:`shares`).
"""

from __future__ import annotations

import numpy as np


def play(x: np.ndarray, half_widths) -> np.ndarray:
    """(n, N) deflections of N Maxwell-slip elements (play operators of half-width Δ_i; ∞: a pure spring)
    driven by the displacement samples x (n,), from rest at x[0]."""
    x = np.asarray(x, float)
    D = np.asarray(half_widths, float)
    Z = np.zeros((x.size, D.size))
    z = np.zeros(D.size)
    for n in range(1, x.size):
        z = np.clip(z + (x[n] - x[n - 1]), -D, D)
        Z[n] = z
    return Z


#: mantissas of the break-point spacing (a round number of m: 1, 1.5, 2, 2.5, 3, 4, 5, 6, 8 × 10^j)
ROUND_SPACINGS = (1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0)
#: the largest finite break point lies within this fraction of the largest stroke (so the strokes do clamp it)
REACH = 0.9


def round_down(x: float) -> float:
    """The largest m × 10^j ≤ x with m in :data:`ROUND_SPACINGS`."""
    j = np.floor(np.log10(x))
    m = x / 10 ** j
    return float(max(c for c in ROUND_SPACINGS if c <= m * (1 + 1e-12)) * 10 ** j)


def largest_stroke(x: np.ndarray) -> float:
    """Half the peak-to-peak travel of a record of displacement x: the largest play that the record clamps."""
    x = np.asarray(x, float)
    return 0.5 * float(np.max(x) - np.min(x)) if x.size else 0.0


def break_points(x: np.ndarray, n: int, stroke: float | None = None) -> np.ndarray:
    """N break points for a record of displacement x: N − 1 evenly spaced at a round spacing
    (:func:`round_down` of ``REACH`` × the largest stroke / (N − 1)), so that the last finite one lies inside
    the strokes and a repeated record of a slightly different stroke gets the same grid; then ∞ (the elements
    the record cannot break, lumped as one spring). ``stroke``: the largest stroke of several records
    (default: :func:`largest_stroke` of x)."""
    half = largest_stroke(x) if stroke is None else float(stroke)
    if n < 2 or not half > 0:
        return np.full(max(n, 1), np.inf)
    step = round_down(REACH * half / (n - 1))
    return np.append(step * np.arange(1, n), np.inf)


def fit_stiffnesses(x: np.ndarray, F: np.ndarray, half_widths) -> tuple[np.ndarray, float]:
    """k ≥ 0 (N/m) minimising ‖Σ k_i z_i − F‖ with z_i the play operators of x (:func:`play`); and the RMS
    residual (N)."""
    from scipy.optimize import nnls

    Z = play(x, half_widths)
    k, rnorm = nnls(Z, np.asarray(F, float))
    return k, float(rnorm / np.sqrt(max(len(F), 1)))


def shares(k, half_widths, F_s: float) -> np.ndarray:
    """α_i = k_i Δ_i / F_s of the elements with a finite break point; the pure spring(s) (Δ = ∞) share the rest
    (refused when the finite thresholds already exceed F_s)."""
    k, D = np.asarray(k, float), np.asarray(half_widths, float)
    fin = np.isfinite(D)
    a = np.zeros(k.size)
    a[fin] = k[fin] * D[fin] / F_s
    rest = 1.0 - a[fin].sum()
    if rest < 0:
        raise ValueError(f"the fitted element thresholds sum to {a[fin].sum() * F_s:g} N > F_s = {F_s:g} N")
    inf = ~fin
    if inf.any():
        w = k[inf] / k[inf].sum() if k[inf].sum() > 0 else np.full(inf.sum(), 1.0 / inf.sum())
        a[inf] = rest * w
    return a


__all__ = ["play", "break_points", "largest_stroke", "round_down", "fit_stiffnesses", "shares"]
