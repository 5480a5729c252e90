name: robust_mass
description: >
  Robustness grid: cart mass M and pole mass m of the TRUE plant each scaled over +-50 % of nominal
  (5 x 5), the controller always designed on the nominal values (controller.design.nominal; J is given
  too, so the design inertia stays nominal while the plant's rod inertia m L^2/12 follows m). LuGre
  plant, viscous design; LQR vs NOC (order 3), each without and with the AAD compensator.
base: ../lqr_lugre.yaml
set:
  controller.design.nominal: {M: 0.57, m: 0.23, J: 0.007882592391666667}
  simulation.t_final: 20
  simulation.dt_save: 0.002
axes:
  plant.M: {linspace: [0.5, 1.5, 5], scale: true}
  plant.m: {linspace: [0.5, 1.5, 5], scale: true}
  controller.kind: [lqr, noc]
  compensator.kind: [none, aad]
study: {kind: robustness, M: plant.M, m: plant.m}
