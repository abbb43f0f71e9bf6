# Every realism setting at once, moderate: what a controller would meet on a real THOR-RD-like
# robot holding the tool.
description: the paper's reach holding 5 kg with sensors, delay, slower arm, compliant body, a push
duration: 10.0               # [s]
metric_window: [6.0, 10.0]   # [s]
seed: 21
trajectory:
  file: config/trajectory.yaml
payload:
  mass: 5.0                  # [kg]
realism:
  encoder_noise: 1.0e-4      # [rad]
  encoder_counts: 4096
  gyro_noise: 0.002          # [rad/s]
  accel_noise: 0.01          # [m/s^2]
  gyro_bias: [0.001, -0.001, 0.0005]
  accel_bias: [0.02, -0.01, 0.0]
  transport_delay: 2         # [control periods]
  arm_bandwidth_scale: 0.5
  arm_torque_scale: 0.8
  lower_body_stiffness_scale: 0.6
  lower_body_damping_scale: 0.6
  push_force: 40.0           # [N]
  push_direction: [1.0, 0.0, 0.0]
  push_start: 8.0            # [s]
  push_duration: 0.2         # [s]
