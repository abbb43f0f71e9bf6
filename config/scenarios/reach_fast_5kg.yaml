# A fast forward reach with the paper's tool: the peak hand speed (~0.3 m/s) is 2.5x the paper's
# reach, so the arm's inertia and the torso's reaction both matter.
description: forward reach of 0.14 m in 0.9 s holding 5 kg, then back
duration: 6.0                # [s]
metric_window: [0.5, 6.0]    # [s] both moves and the holds
seed: 0
trajectory:
  waypoints:
    - {time: 0.5, offset: [0.0, 0.0, 0.0]}
    - {time: 1.4, offset: [0.14, -0.02, 0.03]}   # fast reach
    - {time: 3.0, offset: [0.14, -0.02, 0.03]}   # hold
    - {time: 3.9, offset: [0.0, 0.0, 0.0]}       # fast return
payload:
  mass: 5.0                  # [kg] the paper's tool
