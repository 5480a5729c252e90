name: lqr_lugre
description: LQR designed on the viscous model, LuGre plant, theta0 = 0.2325 rad (seed Fig. 2)
plant:
  kind: cartpole
  friction: {model: lugre}
  initial: {theta: 0.2325}
controller:
  kind: lqr
  design: {model: viscous}
simulation: {t_final: 20}
