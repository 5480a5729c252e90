name: stick_slip
description: >
  Canudas de Wit et al. (1995) stick-slip benchmark: unit mass pulled through a spring
  (k = 2 N/m) whose far end moves at 0.1 m/s, LuGre friction with the paper's parameters.
  The mass sticks until the spring force reaches about F_s = 1.5 N, slips, and sticks again.
plant:
  kind: block
  mass: 1.0
  spring_k: 2.0
  spring_velocity: 0.1
  friction:
    model: lugre
    sigma0: 1.0e5
    sigma1: 316.22776601683796   # sqrt(1e5)
    F_v: 0.4                     # sigma2
    F_c: 1.0
    F_s: 1.5
    v_s: 0.001
controller: {kind: none}
simulation:
  t_final: 30.0
  dt_save: 0.005
  method: LSODA                  # stiff bristles: sigma0 = 1e5
  rtol: 1.0e-7
  atol: 1.0e-10
