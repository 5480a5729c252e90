name: compensators
description: >
  Compensator benchmark (issue 12, docs/compensators.md): every compensator beside the seed's AAD on the
  Coulomb, exponential (Stribeck) and LuGre cart-pole, LQR on the viscous design, from two initial angles,
  on the ideal rig and on the Quanser IP02 preset (500 Hz, encoders, motor with its 10 V limit, end stops);
  the model-based ones exact and with their friction levels and sigma0/sigma1 scaled by 0.7 and 1.3
  (estimate.scale). Run with `fricctl sweep configs/benchmarks/compensators.yaml -o results/compensators.h5
  -j 2`, then `fricctl report results/compensators.h5` for the ranking tables per rig and friction model,
  the grid and the Pareto figure. `fricctl reproduce` runs it too (rig axis cut to --rig; --quick: exact
  parameters from the largest angle). The ideal-rig points keep the keys they had without the rig axis.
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
