# Seeded random moves inside the arm's reachable, non-singular workspace (every waypoint and the
# straight path to it checked by the arm's kinematics), slow.
description: four random moves of 2.0-3.0 s each holding 4 kg
duration: 12.0               # [s]
metric_window: [0.5, 12.0]   # [s]
seed: 11
trajectory:
  random:
    moves: 4
    move_time: [2.0, 3.0]    # [s] slow
    hold_time: [0.3, 0.6]    # [s]
payload:
  mass: 4.0                  # [kg]
