<?xml version="1.0"?>
<!-- A 7-DOF test arm for the kinematics tests (not the THOR-RD model): the chain torso ->
     r_tool_flange with the arm_joints names of config/robot.yaml, deliberately awkward so the PoE
     builder is exercised: the torso is not the URDF root, joint frames carry rpy rotations, axes are
     not unit-aligned, a fixed joint sits inside the chain, inertial frames are offset from the link
     frames (PyBullet's Jacobian point is COM-relative), and a second branch has a movable joint. -->
<robot name="seven_dof_test_arm">
  <link name="pelvis">
    <inertial><origin xyz="0 0 0.05"/><mass value="5"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="torso">
    <inertial><origin xyz="0 0 0.2"/><mass value="10"/><inertia ixx="0.3" iyy="0.3" izz="0.2" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="waist_fixed" type="fixed">
    <parent link="pelvis"/><child link="torso"/>
    <origin xyz="0.01 0 0.3" rpy="0 0.05 0"/>
  </joint>
  <!-- a movable joint outside the arm chain -->
  <link name="head">
    <inertial><origin xyz="0 0 0.05"/><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="neck_yaw" type="revolute">
    <parent link="torso"/><child link="head"/>
    <origin xyz="0 0 0.45"/><axis xyz="0 0 1"/>
    <limit lower="-1.0" upper="1.0" effort="10" velocity="2.0"/>
  </joint>
  <link name="r_shoulder_link1">
    <inertial><origin xyz="0 -0.02 0" rpy="0.1 0 0"/><mass value="1.5"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="r_shoulder_pitch" type="revolute">
    <parent link="torso"/><child link="r_shoulder_link1"/>
    <origin xyz="0.02 -0.22 0.38" rpy="0.0 0.0 0.0"/><axis xyz="0 1 0"/>
    <limit lower="-3.1" upper="1.2" effort="60" velocity="2.5"/>
  </joint>
  <link name="r_shoulder_link2">
    <inertial><origin xyz="0.01 0 -0.03"/><mass value="1.2"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="r_shoulder_roll" type="revolute">
    <parent link="r_shoulder_link1"/><child link="r_shoulder_link2"/>
    <origin xyz="0 -0.05 0" rpy="0.02 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-2.6" upper="0.3" effort="60" velocity="2.5"/>
  </joint>
  <link name="r_upper_arm">
    <inertial><origin xyz="0 0 -0.12"/><mass value="1.8"/><inertia ixx="0.02" iyy="0.02" izz="0.005" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="r_shoulder_yaw" type="revolute">
    <parent link="r_shoulder_link2"/><child link="r_upper_arm"/>
    <origin xyz="0 0 -0.06" rpy="0 0 0.1"/><axis xyz="0 0 -1"/>
    <limit lower="-2.0" upper="2.0" effort="40" velocity="3.0"/>
  </joint>
  <link name="r_elbow_link">
    <inertial><origin xyz="0 0 -0.05"/><mass value="0.3"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="r_upper_arm_fixed" type="fixed">
    <parent link="r_upper_arm"/><child link="r_elbow_link"/>
    <origin xyz="0 0.005 -0.2" rpy="0 0 0"/>
  </joint>
  <link name="r_forearm">
    <inertial><origin xyz="0 0 -0.11"/><mass value="1.2"/><inertia ixx="0.01" iyy="0.01" izz="0.003" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="r_elbow_pitch" type="revolute">
    <parent link="r_elbow_link"/><child link="r_forearm"/>
    <origin xyz="0.0 0 -0.06" rpy="0 -0.2 0"/><axis xyz="0 0.6 0.8"/>
    <limit lower="-2.4" upper="0.05" effort="40" velocity="3.0"/>
  </joint>
  <link name="r_wrist_link1">
    <inertial><origin xyz="0 0 -0.03"/><mass value="0.6"/><inertia ixx="0.002" iyy="0.002" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="r_wrist_yaw" type="revolute">
    <parent link="r_forearm"/><child link="r_wrist_link1"/>
    <origin xyz="0 0 -0.22"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="10" velocity="4.0"/>
  </joint>
  <link name="r_wrist_link2">
    <inertial><origin xyz="0 0 -0.02"/><mass value="0.4"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="r_wrist_roll" type="revolute">
    <parent link="r_wrist_link1"/><child link="r_wrist_link2"/>
    <origin xyz="0 0 -0.04" rpy="0.3 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-1.6" upper="1.6" effort="10" velocity="4.0"/>
  </joint>
  <link name="r_hand">
    <inertial><origin xyz="0.01 0 -0.05"/><mass value="0.5"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="r_wrist_pitch" type="revolute">
    <parent link="r_wrist_link2"/><child link="r_hand"/>
    <origin xyz="0 0 -0.03"/><axis xyz="0 1 0"/>
    <limit lower="-1.6" upper="1.6" effort="10" velocity="4.0"/>
  </joint>
  <link name="r_tool_flange">
    <inertial><origin xyz="0 0 0.01"/><mass value="0.05"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="r_tool_fixed" type="fixed">
    <parent link="r_hand"/><child link="r_tool_flange"/>
    <origin xyz="0.0 0 -0.09" rpy="0 1.5708 0.2"/>
  </joint>
</robot>
