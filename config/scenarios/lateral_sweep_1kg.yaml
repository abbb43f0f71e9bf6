# Side-to-side moves in front of the body: the Y axis and the roll/yaw joints work, the pitch
# momentum the Fuzzy-PI listens to barely moves.
description: lateral sweep of 0.16 m each way, 2 s per move, holding 1 kg
duration: 9.0                # [s]
metric_window: [0.5, 9.0]    # [s]
seed: 0
trajectory:
  waypoints:
    - {time: 0.5, offset: [0.0, 0.0, 0.0]}
    - {time: 2.5, offset: [0.05, 0.08, 0.05]}    # inward (towards the body's midline)
    - {time: 3.5, offset: [0.05, 0.08, 0.05]}
    - {time: 5.5, offset: [0.05, -0.08, 0.05]}   # outward
    - {time: 6.5, offset: [0.05, -0.08, 0.05]}
    - {time: 8.5, offset: [0.0, 0.0, 0.0]}
payload:
  mass: 1.0                  # [kg]
