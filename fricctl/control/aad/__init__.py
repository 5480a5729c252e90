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

from fricctl.analysis.spectrum import hann_spectrum, parabolic_peak, pick_peaks
from fricctl.control.aad.block import OBSERVER_LABEL, ORACLE_LABEL, AADBlock, design_friction
from fricctl.control.aad.identification import (MIN_PEAK_AMPLITUDE, Identification, fit_sinusoids, identify,
                                                refine_frequencies, sinusoid_design)

__all__ = ["AADBlock", "Identification", "identify", "hann_spectrum", "pick_peaks",
           "parabolic_peak", "refine_frequencies", "fit_sinusoids", "design_friction", "sinusoid_design",
           "ORACLE_LABEL", "OBSERVER_LABEL", "MIN_PEAK_AMPLITUDE"]
