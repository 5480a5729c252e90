name: stick_slip_exponential
description: >
  The same stick-slip benchmark with the memoryless Stribeck (exponential) model, simulated with
  the event-driven stick/slip state machine (exact: no creep while stuck).
plant:
  kind: block
  mass: 1.0
  spring_k: 2.0
  spring_velocity: 0.1
  friction: {model: exponential, F_v: 0.4, F_c: 1.0, F_s: 1.5, v_s: 0.001}
controller: {kind: none}
simulation: {t_final: 30.0, dt_save: 0.005}
