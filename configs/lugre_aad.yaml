# Headline experiment (issue 4): two-layer remedy = NOC designed on the viscous model + AAD
# compensator fed by the momentum disturbance observer (measured signals only), LuGre plant.
#
#   fricctl run configs/lugre_aad.yaml      # two 60 s runs (identification + compensated), prints before/after
#
# Choices (see the issue-4 report for the numbers behind them):
# - theta0 = 0.3488 rad: seed Fig. 5.
# - controller: NOC order 3 on the viscous design model (LQR gives practically the same numbers:
#   without AAD both reach the same 0.143 Hz limit cycle, p ±0.177 m, θ ±0.058 rad).
# - t_final = 60 s: the uncompensated loop is on its limit cycle (period ≈ 7 s) after ≈ 10 s; the
#   identification window is the last half (30–60 s, ≈ 4 periods, FFT bins 0.033 Hz, refined by
#   parabolic interpolation + nonlinear least squares). The metrics' tail is the last 15 s.
# - harmonics = 1: the fundamental (≈ 0.142 Hz, amplitude ≈ 0.79 N) dominates d = F − F_v v.
#   The next spectral peaks are at ≈ 2.98 Hz (the micro stick-slip spikes) and ≈ 0.43 Hz (3rd
#   harmonic); with them (harmonics 2, 3 or automatic) the compensated loop falls into a new limit
#   cycle at 0.2–0.5 Hz instead (p amplitude 0.04–0.19 m). Measured, not assumed.
# - gamma = 20: normalised gradient, m² = 1 + ψᵀψ = 2, averaged time constant 2 m²/Γ = 0.2 s
#   (fast against the 7 s period). Γ = 5 is too slow (a 0.41 Hz cycle survives); Γ ≥ 20 stops the
#   oscillation; larger Γ leaves more slow creep in the 60 s window.
# - observer_bandwidth λ = 50 rad/s (≈ 8 Hz): r = λ/(s+λ) d; the regressor is filtered the same way,
#   so the estimate is not biased by the lag.
# Outcome (honest): the oscillation is removed, but the cart ends stuck (LuGre bristle at its
# break-away deflection) at an offset of ≈ 0.3 m: a sum of sinusoids cannot cancel static friction,
# and the controller's position gain (3.16 N/m) cannot pull the cart through F_s = 0.844 N within
# |p| < F_s/K_p ≈ 0.27 m. The steady-state error and ∫p² get worse; ∫θ² and ∫u² improve.
name: lugre_aad
description: NOC (viscous design) + AAD with the momentum disturbance observer, LuGre plant, theta0 = 0.3488 rad (seed Fig. 5)
plant:
  kind: cartpole
  friction: {model: lugre}
  initial: {theta: 0.3488}
controller:
  kind: noc
  order: 3
  design: {model: viscous}
compensator:
  kind: aad
  source: observer          # 'oracle' reads the simulator's friction force (idealised, labelled so)
  observer_bandwidth: 50.0
  harmonics: 1
  gamma: 20.0
simulation: {t_final: 60}
