name: doa_sigmoid_vs_dirac
description: >
  Domain of attraction over (theta0, omega0) for LQR and NOC (order 3) designed on the augmented Coulomb model, with
  sign(v) smoothed by the sigmoid tanh(a v/2) (a = 10) versus the Dirac/erf approximation erf(v/a)
  (a = 0.2; both have a transition width of about 0.2 m/s). The plant keeps the hard sign (stick/slip
  time stepping in the batched integrator). Decides the seed's claim that the sigmoid gives the
  larger domain of attraction.
base: ../paper/fig6_sigmoid_lqr.yaml
set:
  simulation.t_final: 20
  simulation.dt_save: 0.01
axes:
  controller.kind: [lqr, noc]
  controller.design.smoothing.sign: [sigmoid, dirac]
  controller.design.smoothing.a: [10.0, 0.2]
  plant.initial.theta: {linspace: [-1.2, 1.2, 41]}
  plant.initial.omega: {linspace: [-4.0, 4.0, 41]}
zip: [[controller.design.smoothing.sign, controller.design.smoothing.a]]
study: {kind: doa, theta: plant.initial.theta, omega: plant.initial.omega}
batch: {chunk: 500, rtol: 1.0e-6, atol: 1.0e-8}
