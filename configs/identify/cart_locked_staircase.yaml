name: identify_cart_locked_staircase
description: >
  Friction-map experiment on the cart of the cart-pole with its pendulum locked (clamped to the
  cart, so it cannot swing): one body of mass M + m = 0.57 + 0.23 kg on the track. The velocity PI
  loop holds 12 logarithmically spaced speeds from 5 mm/s to 0.5 m/s, each forward then backward;
  in steady sliding the controller's force is the friction force (F_c, F_s, v_s, F_v). The run
  file is valid DATA for `fricctl identify`, which reads the mass M + m from it.
plant:
  kind: cartpole_locked
  friction: {model: lugre}
controller: {kind: velocity_pi, kp: 50.0, ki: 500.0, v_min: 0.005, v_max: 0.5, steps: 12, dwell: 2.0, travel: 0.05}
simulation:
  t_final: 80.0
  dt_save: 0.002
