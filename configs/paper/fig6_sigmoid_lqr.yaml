# Mirrors the seed's Fig. 6a (augmented design, sigmoid sign, θ0 = 0.08 rad). Plant defaults: Quanser IP02 + long pendulum (docs/physics.md § Plant, an assumption).
# The static friction model of the figure is taken as Coulomb + viscous (Da Vinci); the plant
# keeps the hard sign (event-driven stick/slip), only the design model is smoothed.
name: fig6_sigmoid_lqr
description: lqr designed on the Coulomb (Da Vinci) model with sign(v) ~ tanh(a v/2), a = 10; hard-sign plant
plant:
  kind: cartpole
  friction: {model: coulomb}
  initial: {theta: 0.08}
controller:
  kind: lqr
  design:
    model: augmented
    smoothing: {sign: sigmoid, a: 10.0}
simulation: {t_final: 20.0}
