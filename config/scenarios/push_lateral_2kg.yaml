# A sideways shove while the arm holds still in front of the body: only the body moves the hand.
description: hold a 2 kg load still, pushed from the right with 80 N for 0.15 s at 2 s
duration: 6.0                # [s]
metric_window: [1.5, 6.0]    # [s] around and after the push
seed: 0
trajectory:
  waypoints:
    - {time: 0.5, offset: [0.0, 0.0, 0.0]}
    - {time: 1.5, offset: [0.03, 0.0, 0.03]}
payload:
  mass: 2.0                  # [kg]
realism:
  push_force: 80.0           # [N] (12 N s)
  push_direction: [0.0, 1.0, 0.0]   # to the robot's left
  push_start: 2.0            # [s]
  push_duration: 0.15        # [s]
