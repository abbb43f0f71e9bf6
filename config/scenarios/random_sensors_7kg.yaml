# Random moves on real sensors: encoder noise and quantisation, a MEMS IMU, two control periods
# of transport delay. The same seed gives every controller the same noise.
description: four random moves holding 7 kg, with sensor noise, quantisation and delay
duration: 10.0               # [s]
metric_window: [0.5, 10.0]   # [s]
seed: 13
trajectory:
  random:
    moves: 4
    move_time: [1.2, 2.5]    # [s]
    hold_time: [0.3, 0.8]    # [s]
payload:
  mass: 7.0                  # [kg]
realism:
  encoder_noise: 1.0e-4      # [rad] electrical noise of an absolute encoder
  encoder_counts: 4096       # 12-bit output-side encoder: 1.5 mrad steps
  gyro_noise: 0.002          # [rad/s] MEMS IMU at 250 Hz
  accel_noise: 0.01          # [m/s^2]
  gyro_bias: [0.001, -0.001, 0.0005]   # [rad/s] after calibration
  accel_bias: [0.02, -0.01, 0.0]       # [m/s^2]
  transport_delay: 2         # [control periods] 8 ms: fieldbus + controller PC
