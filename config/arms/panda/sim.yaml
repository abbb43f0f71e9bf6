# The fixed-base arm world of the Panda (fuzzypi_sim/arm_world.py, ArmWorldConfig), read with
# config/arms/panda/robot.yaml. One '/**' section, as config/sim.yaml: sim_node's file
#   scripts/run_node.sh fuzzypi_sim sim_node --ros-args \
#       --params-file config/arms/panda/robot.yaml --params-file config/arms/panda/sim.yaml
# The driver's own parameters (mode, stop_after, lockstep_min_subscribers, ...) keep the defaults
# config/sim.yaml repeats (fuzzypi_sim/parameters.py); set them with -p as for the humanoid.
/**:
  ros__parameters:
    # The kind of plant sim_node steps (fuzzypi_sim/plants.py): this arm, not the humanoid.
    plant: arm
    # Start posture, arm_joints order [rad]: Franka's own "ready" pose (q4 = -3 pi/4, q6 = pi/2,
    # q7 = pi/4): the flange points down 0.31 m in front of the base and 0.59 m up. Every joint is
    # >= 0.78 rad from its limits; the position Jacobian's condition number is 2.3 (singular
    # values 0.58, 0.52, 0.26 m), far from the IK's singularity_lower of 25.
    initial_arm: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
    physics_step: 0.001     # 4 physics steps per control period, as the humanoid's world
    solver_iterations: 50   # Bullet's default
