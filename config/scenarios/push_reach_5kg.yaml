# The paper's reach with the 5 kg tool and a shove on the torso during the lift: a disturbance
# the hand did not cause, which the torso's momentum reports at once.
description: the paper's reach holding 5 kg, pushed forward with 60 N for 0.2 s at 7 s
duration: 10.0               # [s]
metric_window: [6.0, 10.0]   # [s] Table 2's window, the push inside it
seed: 0
trajectory:
  file: config/trajectory.yaml
payload:
  mass: 5.0                  # [kg]
realism:
  push_force: 60.0           # [N] a firm nudge (12 N s)
  push_direction: [1.0, 0.0, 0.0]   # forward
  push_start: 7.0            # [s] in the middle of the lift
  push_duration: 0.2         # [s]
