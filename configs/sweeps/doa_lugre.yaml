name: doa_lugre
description: >
  Domain of attraction over (theta0, omega0), LuGre plant, 20 s each; LQR on the viscous design
  vs LQR on the augmented LuGre design (|v| ~ sqrt(v^2 + eps), z from the observer).
base: ../lqr_lugre.yaml
set:
  simulation.t_final: 20
  simulation.dt_save: 0.01
axes:
  plant.initial.theta: {linspace: [-1.2, 1.2, 100]}
  plant.initial.omega: {linspace: [-4.0, 4.0, 100]}
study: {kind: doa, theta: plant.initial.theta, omega: plant.initial.omega}
batch: {chunk: 1000}
