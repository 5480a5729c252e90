name: lugre_sigma0
description: >
  sigma0 -> infinity: does the LuGre plant converge to the exact event-driven Stribeck (exponential)
  plant of the same F_c, F_s, v_s, F_v? LuGre's g(v) is that plant's Stribeck curve divided by sigma0 and
  its sigma2 is the same F_v, so as the bristles stiffen (presliding displacement F_s / sigma0 -> 0)
  the only difference left is the bristle dynamics. sigma1 is scaled as a damping ratio of the bristle
  mode, sigma1 = 2 zeta sqrt(sigma0 m_eff), zeta = 0.5 (the Canudas de Wit benchmark's sigma1 = sqrt(sigma0)
  at 1 kg), m_eff = M + m J / (J + m l^2) = 0.625 kg: the cart's apparent mass at frequencies well above
  the pendulum's (the pole's centre of mass stays put, only its rotation follows the cart). Closed loop:
  the seed's Fig. 2 case (LQR designed on the viscous model, theta0 = 0.2325 rad), the same controller on
  both plants. The exact plant does not read sigma0: its runs at every sigma0 are the same run (a check),
  the reference of the LuGre run at that sigma0. Metrics compared with the exact plant's:
  limit-cycle amplitude and steady-state error over the last 5 s, time at |v| < 1e-4 m/s (one definition
  of stuck for both plants), first breakaway and stick-slip period (docs/physics.md § Metrics);
  their log-log slopes against sigma0 are fitted from sigma0 = 1e4 N/m up. The block benchmark of the
  same study is lugre_sigma0_stick_slip.yaml.
base: ../lqr_lugre.yaml
set:
  plant.J: 0.007882592391666667     # the default rod's m L^2 / 12 (unchanged), written so derive can read it
  simulation.t_final: 20
  simulation.dt_save: 0.002
  simulation.rtol: 1.0e-10           # the tail metrics differ from the exact plant by ~1e-9 m at sigma0 = 1e7
  simulation.atol: 1.0e-12
axes:
  plant.friction.model: [lugre, exponential]   # lugre first: the options check reads the first value of each axis (sigma0 is lugre's)
  plant.friction.sigma0: {logspace: [2, 7, 11]}
derive:
  # zeta = 0.5; m_eff = M + m J / (J + m l^2) (0.625 kg with the defaults)
  plant.friction.sigma1: "2 * 0.5 * sqrt(plant.friction.sigma0 * (plant.M + plant.m * plant.J / (plant.J + plant.m * plant.l**2)))"
study:
  kind: convergence
  axis: plant.friction.sigma0
  reference: {plant.friction.model: exponential}
  metrics: [lc_amplitude, steady_state_error, slow_fraction, first_breakaway_time, n_breakaways, stuck_fraction]
  fit: {min: 1.0e+4}
batch: {engine: scipy}
