# The fixed-base arm world of the iiwa (fuzzypi_sim/arm_world.py, ArmWorldConfig), read with
# config/arms/iiwa/robot.yaml. One '/**' section, as config/sim.yaml: sim_node's file
#   scripts/run_node.sh fuzzypi_sim sim_node --ros-args \
#       --params-file config/arms/iiwa/robot.yaml --params-file config/arms/iiwa/sim.yaml
# The driver's own parameters (mode, stop_after, lockstep_min_subscribers, ...) keep the defaults
# config/sim.yaml repeats (fuzzypi_sim/parameters.py); set them with -p as for the humanoid.
/**:
  ros__parameters:
    # The kind of plant sim_node steps (fuzzypi_sim/plants.py): this arm, not the humanoid.
    plant: arm
    # Start posture, arm_joints order [rad]: shoulder forward (0.5), elbow bent (-1.6), wrist
    # (1.0) so the flange points down 0.55 m in front of the base and 0.45 m up. Every joint is
    # >= 0.5 rad from its limits; the position Jacobian's condition number is 2.4 (singular values
    # 0.71, 0.66, 0.29 m), far from the IK's singularity_lower of 25.
    initial_arm: [0.0, 0.5, 0.0, -1.6, 0.0, 1.0, 0.0]
    physics_step: 0.001     # 4 physics steps per control period, as the humanoid's world
    solver_iterations: 50   # Bullet's default
