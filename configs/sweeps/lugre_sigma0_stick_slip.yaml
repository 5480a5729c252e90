name: lugre_sigma0_stick_slip
description: >
  sigma0 -> infinity on the Canudas de Wit et al. (1995) stick-slip benchmark (configs/benchmarks/
  stick_slip.yaml: unit mass pulled through a spring k = 2 N/m whose end moves at 0.1 m/s; F_c = 1 N,
  F_s = 1.5 N, v_s = 0.001 m/s, F_v = sigma2 = 0.4 N s/m), LuGre against the exact event-driven
  exponential plant of the same F_c, F_s, v_s, F_v (configs/benchmarks/stick_slip_exponential.yaml).
  sigma1 = 2 zeta sqrt(sigma0 m), zeta = 0.5, m = the block's 1 kg: the benchmark's own
  sigma1 = sqrt(1e5) at sigma0 = 1e5. The exact plant does not read sigma0 (its runs are one run).
  Metrics compared with the exact plant's: time at |v| < 1e-4 m/s, first breakaway (exact: the spring
  force reaches F_s at t = F_s / (k 0.1 m/s) = 7.5 s), stick-slip period, and the limit cycle of p over
  the last 7.5 s; slopes fitted from sigma0 = 1e5 N/m up. The cart-pole half of the study is lugre_sigma0.yaml.
base: ../benchmarks/stick_slip.yaml
set:
  simulation.rtol: 1.0e-9     # the benchmark's 1e-7 / 1e-10, tightened: the deviations reach 1e-3 of the signals
  simulation.atol: 1.0e-12
axes:
  plant.friction.model: [lugre, exponential]   # lugre first: the options check reads the first value of each axis (sigma0 is lugre's)
  plant.friction.sigma0: {logspace: [2, 7, 11]}
derive:
  plant.friction.sigma1: "2 * 0.5 * sqrt(plant.friction.sigma0 * plant.mass)"   # zeta = 0.5, m = 1 kg
study:
  kind: convergence
  axis: plant.friction.sigma0
  reference: {plant.friction.model: exponential}
  metrics: [slow_fraction, first_breakaway_time, stick_slip_period, n_breakaways, lc_amplitude, steady_state_error, stuck_fraction]
  fit: {min: 1.0e+5}   # at 1e4 the cycle is another one (8 breakaways, period 4.0 s), at 3e4 lc and sse are not yet monotone
batch: {engine: scipy}
