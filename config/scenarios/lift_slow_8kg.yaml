# The heaviest load of the library lifted slowly: 8 kg is where the shoulder needs ~60 % of its
# 120 N m and the torso leans most.
description: lift of 0.25 m in 4 s holding 8 kg
duration: 8.0                # [s]
metric_window: [4.0, 8.0]    # [s] the second half of the lift and the hold
seed: 0
trajectory:
  waypoints:
    - {time: 0.5, offset: [0.0, 0.0, 0.0]}
    - {time: 4.5, offset: [0.05, -0.02, 0.25]}   # lift, slightly forward
payload:
  mass: 8.0                  # [kg] a full toolbox
