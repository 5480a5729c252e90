name: compensators
description: >
  Compensator benchmark (issue 12, docs/compensators.md): every compensator beside the seed's AAD on the
  Coulomb, exponential (Stribeck) and LuGre cart-pole, LQR on the viscous design, from two initial angles;
  the model-based ones exact and with their friction levels and sigma0/sigma1 scaled by 0.7 and 1.3
  (estimate.scale). Scipy engine (the batched engine does not take compensators yet): run with
  `fricctl sweep configs/benchmarks/compensators.yaml -o results/compensators.h5 -j 2`, then
  `fricctl report results/compensators.h5` for the ranking tables and the Pareto figure.
  Rig axis (ideal vs IP02 preset): not included, the rig issue had not landed when this was written.
base_config:
  plant:
    kind: cartpole
    friction: {model: lugre}
    initial: {theta: 0.2325}
  controller: {kind: lqr, design: {model: viscous}}
  simulation: {t_final: 20, dt_save: 0.002}
axes:
  plant.friction.model: [coulomb, exponential, lugre]
  plant.initial.theta: [0.2325, 0.3488]
  rig: [ideal, quanser_ip02]
  compensator:
    - {kind: none}
    - {kind: model_feedforward, estimate: {scale: 0.7}}
    - {kind: model_feedforward}
    - {kind: model_feedforward, estimate: {scale: 1.3}}
    - {kind: lugre_observer, estimate: {scale: 0.7}}
    - {kind: lugre_observer}
    - {kind: lugre_observer, estimate: {scale: 1.3}}
    - {kind: adaptive_coulomb}
    - {kind: integral}
    - {kind: dither, amplitude: 1.0, frequency_hz: 10.0}
    - {kind: aad}
    - {kind: aad, sigma: 0.1, bias: cancel, sign_regressor: true}
    - [{kind: integral}, {kind: lugre_observer, estimate: {scale: 0.7}}]
    - [{kind: integral}, {kind: lugre_observer}]
    - [{kind: integral}, {kind: lugre_observer, estimate: {scale: 1.3}}]
study: {kind: grid}
