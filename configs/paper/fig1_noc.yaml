# Mirrors the seed's Fig. 1 (NOC vs LQR, frictionless, θ0 = 0.5232 rad). Plant defaults: Quanser IP02 + long pendulum (docs/physics.md § Plant, an assumption).
name: fig1_noc
description: noc on the frictionless cart-pole from theta0 = 0.5232 rad
plant:
  kind: cartpole
  friction: {model: none}
  initial: {theta: 0.5232}
controller:
  kind: noc
  order: 5
  design: {model: nominal}
simulation: {t_final: 20.0}
