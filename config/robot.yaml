# The robot, shared by every node ("/**" matches any node name). Each node is started with
#   --params-file config/robot.yaml --params-file config/<its own>.yaml
/**:
  ros__parameters:
    # Relative paths: $FUZZYPI_ROOT/<path> when set (scripts/env.sh, a checkout), else the
    # installed share of the node's package (ament index); see fuzzypi_common/paths.py.
    urdf_path: urdf/thor_rd.urdf
    world_frame: world
    # Base of the arm's kinematic chain; the paper's "base frame ... set to the torso".
    base_link: torso
    # Tool flange of the controlled right arm: the end-effector frame.
    ee_link: r_tool_flange
    # The controlled arm, proximal to distal. This order is the order of every element of
    # /arm_controller/commands (rad/s), as in a ros2_control JointGroupVelocityController.
    arm_joints:
      - r_shoulder_pitch
      - r_shoulder_roll
      - r_shoulder_yaw
      - r_elbow_pitch
      - r_wrist_yaw
      - r_wrist_roll
      - r_wrist_pitch
    # One control step of the whole graph [s]; the simulator advances this much per command.
    control_period: 0.004
    # Joint acceleration limits [rad/s^2], arm_joints order, applied by the IK to every command
    # it emits (a stop, a rejected input or a timeout ramps the arm to rest instead of a jolt);
    # [] = none. A 10 kg humanoid arm would have about [5, 5, 5, 5, 10, 10, 10] (below a Franka
    # Panda's 7.5-20 rad/s^2 datasheet limits). Measured: during the paper's reach the commands
    # accelerate at most 3.6 rad/s^2 (elbow, 5 kg Fuzzy-PI), but the very first command steps
    # from rest to the joint-limit-avoidance drift (0.22 rad/s on the shoulder roll: 54 rad/s^2),
    # which those limits ramp over ~11 steps - a change of the paper's runs, so not yet on.
    arm_acceleration_limits: []
