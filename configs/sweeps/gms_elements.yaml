name: gms_elements
description: >
  The number of generalized Maxwell-slip elements N = 1, 2, 5, 10, 20 (configs/gms.yaml: LQR designed on
  the viscous model, theta0 = 0.2325 rad), each with the generated distribution of the same total
  presliding stiffness sigma0 = 121 N/m (k_i = sigma0 / N) and shares alpha_i = 2 i / (N (N + 1)) of the
  Stribeck curve (evenly spaced break points, the last at 2N/(N+1) F_s / sigma0): N = 1 is a single
  spring-slip element breaking at F_s / sigma0, a larger N a smoother presliding curve between the same
  initial stiffness and the same sliding force. Runs on the batched engine (cart-pole, one structure
  per N).
base: ../gms.yaml
set:
  simulation.t_final: 20
axes:
  plant.friction.elements: [1, 2, 5, 10, 20]
