name: breakaway_block
description: >
  Constant force on a block with Stribeck friction (Table 1 levels): below F_s = 0.844 N the
  block must stay exactly at rest; try --set controller.amplitude=0.9 to see it break away.
plant:
  kind: block
  mass: 1.0
  friction: {model: exponential}
controller: {kind: open_loop, signal: constant, amplitude: 0.8}
simulation: {t_final: 5.0, dt_save: 0.01}
