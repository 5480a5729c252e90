name: sigmoid_a
description: >
  Sigmoid a -> infinity (seed eq. 19). LQR designed on the augmented model with
  sign(v) ~ tanh(a v / 2), on the Coulomb and the exponential (Stribeck) plant. For every a the same
  controller runs twice: on the exact plant (hard, set-valued sign: the unsmoothed limit) and on
  the plant smoothed with the same a. dev_p = max_t |p_smoothed(t) - p_exact(t)| measures how well the
  smoothed model reproduces the hard nonlinearity in closed loop; its log-log slope against a is the
  convergence rate. Note: the design's gains grow with a (the smoothed friction has slope F_c a / 2
  at v = 0); past a ~ 1e3 the loop is no longer stabilised at theta0 = 0.2325 rad.
base_config:
  plant:
    kind: cartpole
    friction: {model: coulomb, smooth_plant: {sign: exact}}
    initial: {theta: 0.2325}
  controller:
    kind: lqr
    design:
      model: augmented
      smoothing: {sign: sigmoid, a: 100}
  simulation: {t_final: 20, dt_save: 0.002}
axes:
  plant.friction.model: [coulomb, exponential]
  controller.design.smoothing.a: {logspace: [0, 4, 9]}
  plant.friction.smooth_plant.sign: [exact, sigmoid]
link:
  plant.friction.smooth_plant.a: controller.design.smoothing.a
study:
  kind: convergence
  axis: controller.design.smoothing.a
  reference: {plant.friction.smooth_plant.sign: exact}
