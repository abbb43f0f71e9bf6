# fuzzy_pi_node on a fixed-base arm (config/arms/<arm>/robot.yaml): layered after
# config/fuzzy_pi.yaml, so only what a fixed-base arm changes is here (a later params file wins).
fuzzy_pi_node:
  ros__parameters:
    # No body to balance: the torso-momentum input of eq. 15 is the humanoid's. Held at ZO, the
    # gains are scheduled on the end-effector error alone (Table 1's s_dot = ZO row); the PI
    # (mode: pi) never reads it. The driver still publishes the momentum (zeros) for pairing.
    momentum_input: none
    # A short reach and lift sized for both arms (offsets from the start, as config/trajectory.yaml).
    trajectory_path: config/arms/trajectory.yaml
