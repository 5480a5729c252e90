name: lugre_aad
description: LQR (viscous design) + AAD with the momentum disturbance observer, LuGre plant, theta0 = 0.3488 rad (seed Fig. 5)
plant:
  kind: cartpole
  friction: {model: lugre}
  initial: {theta: 0.3488}
controller:
  kind: lqr
  design: {model: viscous}
compensator:
  kind: aad
  source: observer
simulation: {t_final: 60}
