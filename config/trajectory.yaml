# Desired end-effector trajectory of the 10 s reach (paper Figs. 6-8; the shape is not published).
# Read by fuzzypi_control.controllers (fuzzy_pi_node's parameter `trajectory_path` points here).
# Offsets [m] from the end-effector position measured at the first control step, world frame
# (REP-103: x forward, y left, z up), reached at `time` [s] after that step. (0 s, 0 m) is
# implicit; minimum-jerk rest-to-rest segments between waypoints; the last point is held after.
# Reach-and-lift: a forward reach first, then the lift whose centre-of-mass shift comes after
# ~6 s (the paper's "after approximately six seconds"). Sized for reach: the simulator's start
# posture (config/sim.yaml) puts the flange ~0.48 m in front of and ~0.23 m below the shoulder
# of an arm ~0.68 m long when straight, so the targets stay at <= ~87 % of full extension
# (shoulder-flange distance ~0.59 m at both waypoints below), clear of the elbow singularity.
waypoints:
  # Hold the start for 0.5 s: the graph settles and the integrators start from a zero error.
  - {time: 0.5, offset: [0.0, 0.0, 0.0]}
  # Reach forward 0.08 m and 0.04 m outward (-y is to the robot's right), rising 0.05 m.
  - {time: 4.5, offset: [0.08, -0.04, 0.05]}
  # Short pause: the two phases stay distinct in Figs. 6-8.
  - {time: 5.5, offset: [0.08, -0.04, 0.05]}
  # Lift 0.3 m in total while extending to 0.10 m forward: the big CoM shift, ~6-9.5 s.
  - {time: 9.5, offset: [0.10, -0.06, 0.30]}
