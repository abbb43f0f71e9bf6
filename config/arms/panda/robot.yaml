# A Franka Emika Panda 7-DOF arm, fixed base: the model that ships with PyBullet (pybullet_data).
# Used in place of config/robot.yaml (same keys, same schema: fuzzypi_common RobotParameters):
#   --params-file config/arms/panda/robot.yaml --params-file config/ik.yaml         (ik_node)
#   --params-file config/arms/panda/robot.yaml --params-file config/fuzzy_pi.yaml \
#       --params-file config/arms/fuzzy_pi.yaml                                     (fuzzy_pi_node)
#   --params-file config/arms/panda/robot.yaml --params-file config/arms/panda/sim.yaml  (sim_node)
#   config/arms/panda/robot.yaml + config/arms/panda/sim.yaml             (fuzzypi_sim.arm_world)
/**:
  ros__parameters:
    # pybullet_data://: PyBullet's bundled data folder (fuzzypi_common/paths.py). Velocity limits
    # 2.175 / 2.61 rad/s, effort 87 / 12 N m (joints 1-4 / 5-7), as the model states them. Its
    # two finger joints (prismatic, hand) are not part of the arm: the arm world holds them.
    urdf_path: pybullet_data://franka_panda/panda.urdf
    world_frame: world
    # The arm's root link, bolted to the world: the "torso" (base frame) of the control stack.
    base_link: panda_link0
    # The flange (0.107 m beyond joint 7, fixed joint panda_joint8), where the hand mounts.
    ee_link: panda_link8
    # Proximal to distal; the order of every /arm_controller/commands element (rad/s).
    arm_joints:
      - panda_joint1
      - panda_joint2
      - panda_joint3
      - panda_joint4
      - panda_joint5
      - panda_joint6
      - panda_joint7
    # [s] the humanoid's period: nothing about these arms asks for another one.
    control_period: 0.004
