name: doa_lugre
description: >
  Domain of attraction over (theta0, omega0), LuGre plant, 20 s each, 101 x 101 grid (contains
  theta0 = 0 and omega0 = 0); LQR vs NOC (order 3), both designed on the viscous model. Reports the
  stabilised set and, per controller, the largest stabilised |theta0| at omega0 = 0. Batch tolerance
  rtol 1e-5: on a 30 x 30 sub-grid the stabilised flags equal those at rtol 1e-7 (benchmarks/bench_batch.py).
base: ../lqr_lugre.yaml
set:
  simulation.t_final: 20
  simulation.dt_save: 0.01
axes:
  controller.kind: [lqr, noc]
  plant.initial.theta: {linspace: [-1.2, 1.2, 101]}
  plant.initial.omega: {linspace: [-4.0, 4.0, 101]}
study: {kind: doa, theta: plant.initial.theta, omega: plant.initial.omega}
batch: {chunk: 1000, rtol: 1.0e-5, atol: 1.0e-7}
