name: gms
description: >
  LQR designed on the viscous model, cart on a track with generalized Maxwell-slip friction
  (Al-Bender, Lampaert, Swevers 2005): N = 4 elements in parallel, each a spring k_i that slips at its
  share alpha_i of the Stribeck curve s(v) = F_c + (F_s - F_c) exp(-(v/v_s)^2); theta0 = 0.2325 rad.
  The Table 1 levels (F_c = 0.431 N, F_s = 0.844 N, v_s = 0.105 m/s, F_v = 3 N s/m); total presliding
  stiffness sigma0 = 121 N/m; elements 1 to 20 (k and alpha lists, or the generated equal k_i = sigma0/N
  and alpha_i = 2i/(N(N+1))); attraction rate C = 100 N/s.
plant:
  kind: cartpole
  friction: {model: gms, elements: 4}
  initial: {theta: 0.2325}
controller:
  kind: lqr
  design: {model: viscous}
simulation: {t_final: 20}
