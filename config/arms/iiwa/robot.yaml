# A KUKA LBR iiwa 7-DOF arm, fixed base: the model that ships with PyBullet (pybullet_data).
# Used in place of config/robot.yaml (same keys, same schema: fuzzypi_common RobotParameters):
#   --params-file config/arms/iiwa/robot.yaml --params-file config/ik.yaml          (ik_node)
#   --params-file config/arms/iiwa/robot.yaml --params-file config/fuzzy_pi.yaml \
#       --params-file config/arms/fuzzy_pi.yaml                                     (fuzzy_pi_node)
#   --params-file config/arms/iiwa/robot.yaml --params-file config/arms/iiwa/sim.yaml  (sim_node)
#   config/arms/iiwa/robot.yaml + config/arms/iiwa/sim.yaml               (fuzzypi_sim.arm_world)
/**:
  ros__parameters:
    # pybullet_data://: PyBullet's bundled data folder (fuzzypi_common/paths.py). Velocity limits
    # 10 rad/s and effort limits 300 N m on every joint, as that model states them.
    urdf_path: pybullet_data://kuka_iiwa/model.urdf
    world_frame: world
    # The arm's root link, bolted to the world: the "torso" (base frame) of the control stack.
    base_link: lbr_iiwa_link_0
    # The flange: the model has no tool frame beyond the last link.
    ee_link: lbr_iiwa_link_7
    # Proximal to distal; the order of every /arm_controller/commands element (rad/s).
    arm_joints:
      - lbr_iiwa_joint_1
      - lbr_iiwa_joint_2
      - lbr_iiwa_joint_3
      - lbr_iiwa_joint_4
      - lbr_iiwa_joint_5
      - lbr_iiwa_joint_6
      - lbr_iiwa_joint_7
    # [s] the humanoid's period: nothing about these arms asks for another one.
    control_period: 0.004
