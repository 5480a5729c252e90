# Mirrors the seed's Fig. 6b (augmented design, Dirac/erf sign, θ0 = 0.08 rad). Plant defaults: Quanser IP02 + long pendulum (docs/physics.md § Plant, an assumption).
# sign(v) ~ erf(v/a), the integral of twice the Dirac approximation; sharper as a -> 0.
name: fig6_dirac_lqr
description: lqr designed on the Coulomb (Da Vinci) model with sign(v) ~ erf(v/a), a = 0.2; hard-sign plant
plant:
  kind: cartpole
  friction: {model: coulomb}
  initial: {theta: 0.08}
controller:
  kind: lqr
  design:
    model: augmented
    smoothing: {sign: dirac, a: 0.2}
simulation: {t_final: 20.0}
