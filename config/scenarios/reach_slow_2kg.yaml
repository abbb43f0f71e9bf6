# A slow forward reach with a light load: the easy case every controller should track well.
description: forward reach of 0.14 m in 4 s holding 2 kg, then hold
duration: 8.0                # [s]
metric_window: [5.0, 8.0]    # [s] the end of the move and the hold
seed: 0
trajectory:
  waypoints:
    - {time: 0.5, offset: [0.0, 0.0, 0.0]}      # hold the start: integrators start at zero error
    - {time: 4.5, offset: [0.14, -0.02, 0.02]}  # reach forward (~0.065 m/s peak)
payload:
  mass: 2.0                  # [kg] a drill
