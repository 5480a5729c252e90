# Mirrors the seed's Fig. 6a (augmented design, sigmoid sign, θ0 = 0.08 rad). Plant defaults: Quanser IP02 + long pendulum (DESIGN.md §2, an assumption).
# The static friction model of the figure is taken as the exponential (Stribeck) model; the plant
# keeps the hard sign (event-driven stick/slip), only the design model is smoothed.
name: fig6_sigmoid_noc
description: noc designed on the Stribeck model with sign(v) ~ tanh(a v/2), a = 100; hard-sign plant
plant:
  kind: cartpole
  friction: {model: exponential}
  initial: {theta: 0.08}
controller:
  kind: noc
  order: 3
  design:
    model: augmented
    smoothing: {sign: sigmoid, a: 100.0}
simulation: {t_final: 20.0}
