name: identify_gms_presliding
description: >
  Presliding experiment for `fricctl identify --model gms`: a slow sinusoidal force (0.68 N at 0.2 Hz,
  below the break-away force F_s = 0.844 N) on the block from rest, for four periods. The block creeps
  back and forth by about 4 mm without sliding, so every GMS element whose break point lies inside the
  strokes is loaded to its threshold and released again; the speed stays below 1 cm/s, far below v_s,
  where the element thresholds are alpha_i F_s. Give it with the velocity staircase
  (configs/identify/staircase.yaml), which gives F_s for the shares. The plant's friction: the Table 1
  levels and a 4-element GMS of break points Delta_i = alpha_i F_s / k_i = 1, 2, 3 mm (inside the strokes)
  and 6.03 mm (the spring the strokes never break), k = 100, 80, 60, 67 N/m (sigma0 = 307 N/m).
plant:
  kind: block
  mass: 1.0
  friction:
    model: gms
    elements: 4
    k: [100.0, 80.0, 60.0, 67.0]
    alpha: [0.1184834123, 0.1895734597, 0.2132701422, 0.4786729858]
controller: {kind: open_loop, signal: sine, amplitude: 0.68, frequency_hz: 0.2}
simulation:
  t_final: 20.0
  dt_save: 0.002
