# A quick lift: the gravity load changes fast along the move.
description: lift of 0.2 m in 1 s holding 3 kg, hold, lower again
duration: 6.0                # [s]
metric_window: [0.5, 6.0]    # [s]
seed: 0
trajectory:
  waypoints:
    - {time: 0.5, offset: [0.0, 0.0, 0.0]}
    - {time: 1.5, offset: [0.04, 0.0, 0.20]}     # fast lift (~0.38 m/s peak)
    - {time: 3.0, offset: [0.04, 0.0, 0.20]}
    - {time: 4.0, offset: [0.0, 0.0, 0.0]}       # fast lowering
payload:
  mass: 3.0                  # [kg]
