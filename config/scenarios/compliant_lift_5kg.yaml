# The paper's reach on a series-elastic body: ankles, hips and waist at half their stiffness and
# damping, so the torso sways by degrees (4.4 deg peak with the tool; at the default 1.7 deg).
description: the paper's reach holding 5 kg on a compliant lower body (0.5)
duration: 10.0               # [s]
metric_window: [6.0, 10.0]   # [s]
seed: 0
trajectory:
  file: config/trajectory.yaml
payload:
  mass: 5.0                  # [kg]
realism:
  lower_body_stiffness_scale: 0.5
  lower_body_damping_scale: 0.5
