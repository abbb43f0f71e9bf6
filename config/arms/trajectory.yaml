# Desired end-effector trajectory of a fixed-base arm (config/arms/fuzzy_pi.yaml points here):
# the same form as config/trajectory.yaml (offsets [m] from the first measured end-effector
# position, world frame, minimum-jerk segments), shorter so a test runs it in seconds.
# Sized for both arms' start postures (config/arms/*/sim.yaml): the end point stays well inside
# their reach and the Jacobian's condition number stays below 4 along it.
waypoints:
  # Hold the start: the integrators start from a zero error.
  - {time: 0.5, offset: [0.0, 0.0, 0.0]}
  # Reach 0.10 m forward, 0.05 m to the right (-y) while rising 0.05 m.
  - {time: 2.5, offset: [0.10, -0.05, 0.05]}
  # Lift 0.15 m more.
  - {time: 4.0, offset: [0.10, -0.05, 0.20]}
