name: dahl
description: >
  LQR designed on the viscous model, cart on a track with Dahl friction (alpha = 1: a presliding
  spring of stiffness sigma0 that saturates at F_c; no stiction, no Stribeck drop), theta0 = 0.2325 rad.
  The Table 1 levels: F_c = 0.431 N, sigma0 = 121 N/m, F_v = 3 N s/m.
plant:
  kind: cartpole
  friction: {model: dahl}
  initial: {theta: 0.2325}
controller:
  kind: lqr
  design: {model: viscous}
simulation: {t_final: 20}
