# The paper's reach, but the 5 kg tool is picked up in the pause before the lift: the stance
# settled and the controller started without it, then it meets an inertia it was not tuned for.
description: the paper's reach, the 5 kg tool picked up at 5 s
duration: 10.0               # [s]
metric_window: [5.0, 10.0]   # [s] from the pickup on
seed: 0
trajectory:
  file: config/trajectory.yaml
payload:
  mass: 5.0                  # [kg]
  pickup_time: 5.0           # [s] during the pause of the reach (4.5-5.5 s)
