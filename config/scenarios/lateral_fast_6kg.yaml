# Fast lateral moves with a heavy load: the yaw momentum is large and the feet's roll matters.
description: lateral moves of 0.14 m in 0.8 s each holding 6 kg
duration: 6.0                # [s]
metric_window: [0.5, 6.0]    # [s]
seed: 0
trajectory:
  waypoints:
    - {time: 0.5, offset: [0.0, 0.0, 0.0]}
    - {time: 1.3, offset: [0.04, 0.07, 0.04]}
    - {time: 2.3, offset: [0.04, 0.07, 0.04]}
    - {time: 3.1, offset: [0.04, -0.07, 0.04]}
    - {time: 4.1, offset: [0.04, -0.07, 0.04]}
    - {time: 4.9, offset: [0.0, 0.0, 0.0]}
payload:
  mass: 6.0                  # [kg]
