"""Adaptive anti-disturbance (AAD) friction compensator (docs/physics.md § AAD compensator, seed eqs. 13–18).

The friction the controller's design model does not contain is treated as a residual
disturbance force ``d`` acting on the cart like friction (it enters the cart equation as −d)::

    F = F_design(v) + d,     d(t) ≈ Σ_j A_j sin(ω_j t + φ_j) = Σ_j α_j1 sin ω_j t + α_j2 cos ω_j t
    α_j1 = A_j cos φ_j,  α_j2 = A_j sin φ_j,  A_j = √(α_j1² + α_j2²),  φ_j = atan2(α_j2, α_j1)

``F_design`` is the friction already in the design model: 0 (``nominal``), F_v v (``viscous``),
the smoothed static model (``augmented`` Coulomb/Stribeck). Augmented LuGre designs are refused.

**Offline identification.** One run of the same closed loop without compensation. The disturbance
signal over a window after the transient (default: the last half) is de-meaned, Hann-windowed and
Fourier transformed; the dominant peaks give ω_j (a fixed number, or all peaks whose power is at
least ``power_threshold`` × the largest). Each peak is refined beyond the bin spacing Δf = 1/T_w by
parabolic interpolation of the log-magnitude, then by a nonlinear least-squares fit of
``c + Σ a_j sin ω_j t + b_j cos ω_j t`` to the windowed samples over the ω_j (variable projection:
the linear coefficients are solved exactly for each trial ω).

**Online adaptation** (normalised gradient, Ioannou & Sun)::

    θ = [α_11, α_12, α_21, …],   ψ = [sin ω_1 t, cos ω_1 t, sin ω_2 t, …]
    ε = (y − θᵀψ_f) / m²,   m² = 1 + ψ_fᵀψ_f,   θ̇ = Γ ε ψ_f,   u = u_ctrl + θᵀψ

with y the measured disturbance and Γ scalar or diagonal. The estimate d̂ = θᵀψ is *added* to the
control, so that u − F = u_ctrl + d̂ − F_design − d ≈ u_ctrl − F_design: the friction the design
model lacks is cancelled. θ is integrated with the plant by the same solver.

**Where y comes from.**

* ``oracle`` (idealised; reads the simulator's friction force): y = d = F − F_design(v), ψ_f = ψ.
* ``observer`` (default; measured signals p, θ, v, ω, applied u and the design model only): the
  generalised momentum of the cart equation, ``P = (M+m) v + m l ω cos θ``, obeys exactly
  ``Ṗ = u − F = u − F_design(v) − d`` (no acceleration needed). The observer state P̂ with::

      P̂̇ = u − F_design(v) − r,   r = λ (P̂ − P),   P̂(0) = P(0)

  gives ė = d − r for e = P̂ − P, hence ``ṙ = λ (d − r)``, r(0) = 0: r is d through the first-order
  low-pass λ/(s + λ). To keep the amplitude and phase of θ unbiased, the regressor is passed through
  the same filter's steady-state response (filtered-regressor form): for each ω_j,
  ``ψ_f,j = g_j [sin(ω_j t + ϕ_j), cos(ω_j t + ϕ_j)]`` with ``g_j = 1/√(1 + (ω_j/λ)²)``,
  ``ϕ_j = −atan(ω_j/λ)``, so that r ≈ θᵀψ_f when d = θᵀψ. As λ → ∞ this is the law of the issue
  with y = d. The design-model parameters (``experiments.design_params``) are used: a mass error
  shows up in r as a model residual, as it would on a rig.

The observer state is always simulated (also with the oracle, for comparison); it never reads F.
For the observer the identification undoes the known low-pass: the spectrum of r is divided by
|H(jω)| = 1/√(1 + (ω/λ)²) before the peaks are ranked, and the fitted amplitudes and phases are
corrected, so observer and oracle pick the same frequencies. A disturbance whose largest spectral
peak is below ``MIN_PEAK_AMPLITUDE`` (a stuck cart: d is a constant holding force) is not compensated.

**Constant part of d** (``bias``). A sum of sinusoids cannot represent a constant. Under a constant
error e the law gives θ̇ = Γ e ψ/m², so θ rotates at −ω_j with amplitude ≈ Γ e/(m² ω_j) while
θᵀψ stays (almost) constant: A_j(t), φ_j(t) then no longer describe an oscillation. ``bias:
estimate`` adds a constant regressor (absorbs the DC part, not fed to u); ``bias: cancel`` also
adds it to u (adaptive integral action on the friction). Default ``none`` is the seed's law.

**What it does on the LuGre cart-pole** (configs/lugre_aad.yaml, NOC or LQR on the viscous
design): the uncompensated loop hunts in a 0.143 Hz limit cycle (p ±0.177 m, θ ±0.057 rad). With
AAD on the fundamental the oscillation never forms: θ → 0 and the cart creeps into a stuck state
(bristle at its break-away deflection z = −F_s/σ0) at p ≈ −0.31 m. Sinusoids cannot cancel static
friction, and the controller's position gain K_p = 3.16 N/m cannot pull the cart through
F_s = 0.844 N within |p| < F_s/K_p ≈ 0.27 m, so the limit cycle is traded for an offset.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np
from scipy.optimize import least_squares

from fricctl.errors import DesignError
import fricctl.physics.friction as fr
from fricctl.physics.plant import CartPoleParams

ORACLE_LABEL = "oracle (idealised: reads the simulator's friction force)"
OBSERVER_LABEL = "observer"

#: peaks weaker than this fraction of the strongest peak's power are never picked (Hann side lobes
#: are at −31 dB = 7.9e-4)
PEAK_FLOOR = 1e-3
#: minimum separation (bins) between picked peaks; the Hann main lobe is ±2 bins wide
PEAK_SEPARATION = 3
#: a disturbance whose strongest spectral peak is below this amplitude (N) is not oscillating (e.g. a
#: stuck cart: d is the constant holding force); nothing is compensated
MIN_PEAK_AMPLITUDE = 1e-4


# --------------------------------------------------------------------------- identification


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


def hann_spectrum(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Amplitude spectrum of the de-meaned, Hann-windowed signal on a uniform grid.

    ``|Y_k| = 2 |Σ_n w_n (y_n − ȳ) e^{−2πi k n/N}| / Σ_n w_n``, so a sinusoid of amplitude A on a
    bin has peak A (and ≥ 0.85 A anywhere between bins). Returns (frequencies in Hz, |Y|).
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    dt = (t[-1] - t[0]) / (t.size - 1)
    w = np.hanning(y.size)
    Y = np.fft.rfft((y - y.mean()) * w)
    return np.fft.rfftfreq(y.size, dt), 2.0 * np.abs(Y) / w.sum()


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


def parabolic_peak(mag: np.ndarray, k: int) -> float:
    """Fractional bin of the peak at k: vertex of the parabola through log|Y| at k−1, k, k+1.

    δ = ½ (a − c)/(a − 2b + c), with a, b, c = log|Y_{k−1}|, log|Y_k|, log|Y_{k+1}|; |δ| ≤ ½.
    """
    if k < 1 or k >= mag.size - 1 or min(mag[k - 1], mag[k], mag[k + 1]) <= 0:
        return float(k)
    a, b, c = np.log(mag[k - 1]), np.log(mag[k]), np.log(mag[k + 1])
    den = a - 2 * b + c
    delta = 0.5 * (a - c) / den if den < 0 else 0.0
    return float(k + np.clip(delta, -0.5, 0.5))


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


# --------------------------------------------------------------------------- online block


def design_friction(info, plant_friction: fr.FrictionParams, smoothing: fr.Smoothing) -> Callable[[float], float]:
    """F_design(v): the friction force the controller's design model already contains.

    0 for ``nominal`` (or a frictionless plant), F_v v for ``viscous``, the smoothed static model
    for an ``augmented`` Coulomb/Stribeck design. Augmented LuGre is refused (DesignError): its
    friction depends on the design model's z state, not on measured signals alone.
    """
    dm = info.design_model
    kind = dm.kind if dm is not None else "nominal"
    if kind == "nominal" or plant_friction.model == "none":
        return lambda v: 0.0
    if kind == "viscous" or plant_friction.model == "viscous":
        Fv = plant_friction.F_v
        return lambda v: Fv * v
    if plant_friction.model == "lugre":
        raise DesignError("compensator: aad is not supported with an augmented LuGre design (its friction "
                         "depends on the design model's z state); use controller.design.model viscous or nominal")
    p = replace(plant_friction, smoothing=fr.Smoothing(sign=smoothing.sign, a=smoothing.a))
    return lambda v: float(fr.static_friction(v, p))


@dataclass
class AADBlock:
    """AAD compensator block (``Compensator`` protocol of ``fricctl.sim.loop``).

    States ``xs = [α_11, α_12, …, α_N1, α_N2, P̂]``: the 2N adaptive parameters and the momentum
    observer's P̂ (always simulated; used for the adaptation only with ``source='observer'``).

    Parameters
    ----------
    omegas : array
        ω_j (rad/s).
    gamma : array
        Diagonal of Γ (length 2N; a scalar is broadcast).
    source : {"observer", "oracle"}
    bandwidth : float
        λ (rad/s) of the observer's low-pass ṙ = λ (d − r).
    params : CartPoleParams
        Design-model plant parameters (M, m, l) for the momentum P.
    f_design : callable
        F_design(v).
    P0 : float
        Momentum at t = 0 from the initial state, so that r(0) = 0.
    """

    omegas: np.ndarray
    gamma: np.ndarray
    source: str
    bandwidth: float
    params: CartPoleParams
    f_design: Callable[[float], float]
    P0: float = 0.0
    theta0: np.ndarray | None = None
    bias: str = "none"
    _gain: np.ndarray = field(default_factory=lambda: np.zeros(0))
    _phase: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self):
        self.omegas = np.asarray(self.omegas, dtype=float).reshape(-1)
        if self.bias not in ("none", "estimate", "cancel"):
            raise DesignError(f"compensator.bias: unknown {self.bias!r}")
        n = 2 * self.omegas.size + (self.bias != "none")
        g = np.asarray(self.gamma, dtype=float).reshape(-1)
        if g.size == 1:
            g = np.full(n, g[0])
        elif g.size == n - 1 and self.bias != "none":
            g = np.append(g, g.mean())  # bias gain: mean of the given diagonal
        if g.size != n:
            raise DesignError(f"compensator.gamma: expected a scalar or {n} values (2 per frequency"
                             f"{', +1 for the bias' if self.bias != 'none' else ''}), got {g.size}")
        self.gamma = g
        lam = self.bandwidth
        if self.source == "observer":
            self._gain = 1.0 / np.sqrt(1.0 + (self.omegas / lam) ** 2)
            self._phase = -np.arctan(self.omegas / lam)
        else:
            self._gain = np.ones(self.omegas.size)
            self._phase = np.zeros(self.omegas.size)

    # -- layout
    @property
    def n_theta(self) -> int:
        return 2 * self.omegas.size

    @property
    def n_bias(self) -> int:
        return 0 if self.bias == "none" else 1

    @property
    def n_states(self) -> int:
        return self.n_theta + self.n_bias + 1

    @property
    def state_names(self) -> tuple[str, ...]:
        names = []
        for j in range(self.omegas.size):
            names += [f"aad_alpha{j + 1}_1", f"aad_alpha{j + 1}_2"]
        if self.n_bias:
            names.append("aad_bias")
        return tuple(names) + ("aad_Phat",)

    def initial_state(self) -> np.ndarray:
        th = np.zeros(self.n_theta) if self.theta0 is None else np.asarray(self.theta0, dtype=float)
        return np.concatenate([th, np.zeros(self.n_bias), [self.P0]])

    # -- signals
    def regressor(self, t: float) -> np.ndarray:
        """ψ(t) = [sin ω_1 t, cos ω_1 t, …]."""
        wt = self.omegas * t
        return np.column_stack([np.sin(wt), np.cos(wt)]).reshape(-1)

    def filtered_regressor(self, t: float) -> np.ndarray:
        """ψ_f(t): ψ through the observer's low-pass in steady state (= ψ for the oracle)."""
        wt = self.omegas * t + self._phase
        return (self._gain[:, None] * np.column_stack([np.sin(wt), np.cos(wt)])).reshape(-1)

    def momentum(self, xp: np.ndarray) -> float:
        """P = (M+m) v + m l ω cos θ (design parameters)."""
        p = self.params
        return (p.M + p.m) * xp[2] + p.m * p.l * xp[3] * np.cos(xp[1])

    def observer_output(self, xp, xs) -> float:
        """r = λ (P̂ − P), the low-passed disturbance estimate."""
        return self.bandwidth * (xs[-1] - self.momentum(xp))

    def output(self, t, xp, xs) -> float:
        """d̂ = θᵀψ (+ b with ``bias='cancel'``), added to the control."""
        out = float(xs[: self.n_theta] @ self.regressor(t)) if self.n_theta else 0.0
        if self.bias == "cancel":
            out += float(xs[self.n_theta])
        return out

    def derivative(self, t, xp, xs, u, F) -> np.ndarray:
        """[θ̇, (ḃ), P̂̇]: θ̇ = Γ ε φ, ε = (y − θᵀφ)/(1 + φᵀφ), φ = [ψ_f (, 1)]; P̂̇ = u − F_design(v) − r."""
        out = np.empty(self.n_states)
        r = self.observer_output(xp, xs)
        out[-1] = u - self.f_design(xp[2]) - r
        n = self.n_theta + self.n_bias
        if n:
            y = r if self.source == "observer" else F - self.f_design(xp[2])
            phi = self.filtered_regressor(t)
            if self.n_bias:
                phi = np.append(phi, 1.0)
            th = xs[:n]
            eps = (y - th @ phi) / (1.0 + phi @ phi)
            out[:n] = self.gamma * eps * phi
        return out

    def amplitudes_phases(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A_j = √(α_j1² + α_j2²), φ_j = atan2(α_j2, α_j1) for θ of shape (..., 2N)."""
        a1, a2 = theta[..., 0::2], theta[..., 1::2]
        return np.hypot(a1, a2), np.arctan2(a2, a1)


class DisturbedLoop:
    """A closed loop with an external force d_ext(t) acting on the cart like friction (tests).

    The plant sees F + d_ext(t) (the cart equation gets −d_ext); the oracle sees it too, the observer
    sees it through the momentum residual. All other attributes are those of the wrapped loop.
    """

    def __init__(self, loop, disturbance: Callable[[float], float]):
        self._loop = loop
        self.disturbance = disturbance

    def __getattr__(self, name):
        return getattr(self._loop, name)

    def rhs(self, t, X, F):
        return self._loop.rhs(t, X, F + self.disturbance(t))


__all__ = ["AADBlock", "DisturbedLoop", "Identification", "identify", "hann_spectrum", "pick_peaks",
           "parabolic_peak", "refine_frequencies", "fit_sinusoids", "design_friction", "sinusoid_design",
           "ORACLE_LABEL", "OBSERVER_LABEL", "MIN_PEAK_AMPLITUDE"]
