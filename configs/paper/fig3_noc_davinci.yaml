# Mirrors the seed's Fig. 3 (NOC with friction, θ0 = 0.4235 rad). Plant defaults: Quanser IP02 + long pendulum (docs/physics.md § Plant, an assumption).
name: fig3_noc_davinci
description: NOC (order 5) designed on the viscous model, davinci plant, theta0 = 0.4235 rad
plant:
  kind: cartpole
  friction: {model: davinci}
  initial: {theta: 0.4235}
controller:
  kind: noc
  order: 5
  design: {model: viscous}
# 60 s so the tail (last third, 20 s) holds several periods of the ~0.15 Hz LuGre limit cycle
simulation: {t_final: 60.0}
metrics: {tail_fraction: 0.3333}
