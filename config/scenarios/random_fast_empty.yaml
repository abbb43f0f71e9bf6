# Seeded random moves, fast, empty hand: the arm's own dynamics and the speed limit.
description: six random moves of 0.7-1.2 s each, no payload
duration: 10.0               # [s]
metric_window: [0.5, 10.0]   # [s]
seed: 12
trajectory:
  random:
    moves: 6
    move_time: [0.7, 1.2]    # [s] fast
    hold_time: [0.2, 0.5]    # [s]
payload:
  mass: 0.0
