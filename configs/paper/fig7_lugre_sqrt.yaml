# Mirrors the seed's Fig. 7 (augmented LuGre design with |v| ~ sqrt(v²+ε), θ0 = 0.27 rad). Plant defaults: Quanser IP02 + long pendulum (docs/physics.md § Plant, an assumption).
# z (bristle deflection) is a fifth design state. It cannot be measured: by default the controller
# feeds back the LuGre observer's estimate (z_source: observer); z_source: oracle reads the simulator.
name: fig7_lugre_sqrt
description: LQR on the LuGre-augmented model, |v| ~ sqrt(v^2 + 1e-4), z from the LuGre observer
plant:
  kind: cartpole
  friction: {model: lugre}
  initial: {theta: 0.27}
controller:
  kind: lqr
  design:
    model: augmented
    smoothing: {abs: sqrt, eps: 1.0e-4}
    z_source: observer
# 60 s so the tail (last third, 20 s) holds several periods of the ~0.15 Hz LuGre limit cycle
simulation: {t_final: 60.0}
metrics: {tail_fraction: 0.3333}
