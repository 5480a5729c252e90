# Mirrors the seed's Fig. 2 (LQR with friction, θ0 = 0.2325 rad). Plant defaults: Quanser IP02 + long pendulum (docs/physics.md § Plant, an assumption).
name: fig2_lqr_lugre
description: LQR designed on the viscous model (only the known linear friction), lugre plant, theta0 = 0.2325 rad
plant:
  kind: cartpole
  friction: {model: lugre}
  initial: {theta: 0.2325}
controller:
  kind: lqr
  design: {model: viscous}
# 60 s so the tail (last third, 20 s) holds several periods of the ~0.15 Hz LuGre limit cycle
simulation: {t_final: 60.0}
metrics: {tail_fraction: 0.3333}
