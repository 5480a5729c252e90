name: lugre_eps
description: >
  epsilon -> 0 for the LuGre |v| approximation |v| ~ sqrt(v^2 + eps) (seed eq. 21). LQR designed on
  the augmented 5-state LuGre model (z a state); the plant keeps the exact |v|. z is fed back from
  the simulator (oracle) or from the LuGre observer zhat' = v - |v| zhat / g(v) - k e. Each run is
  compared with the smallest-eps run of the same z source: dev_p = max_t |p_eps(t) - p_ref(t)|.
  The linearisation depends on eps through dz'/dz = -sqrt(eps) sigma0 / F_s, so a rate ~ eps^(1/2)
  is expected.
base: ../lqr_lugre.yaml
set:
  controller.design: {model: augmented, smoothing: {abs: sqrt, eps: 1.0e-4}, z_source: oracle}
  simulation.t_final: 20
  simulation.dt_save: 0.002
axes:
  controller.design.z_source: [oracle, observer]
  controller.design.smoothing.eps: {logspace: [-10, -2, 9]}
study: {kind: convergence, axis: controller.design.smoothing.eps, reference: min}
