# A slow, weak arm with the heaviest load: velocity loops at half their bandwidth and motors at
# 60 % of the URDF torque, so the shoulder works near its limit during the lift.
description: lift of 0.2 m in 3 s holding 8 kg with a weak, slow arm
duration: 7.0                # [s]
metric_window: [0.5, 7.0]    # [s]
seed: 0
trajectory:
  waypoints:
    - {time: 0.5, offset: [0.0, 0.0, 0.0]}
    - {time: 3.5, offset: [0.06, -0.02, 0.20]}
payload:
  mass: 8.0                  # [kg]
realism:
  arm_bandwidth_scale: 0.5   # 20 rad/s velocity loops
  arm_torque_scale: 0.6      # of the URDF effort limits
