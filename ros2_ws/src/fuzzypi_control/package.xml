<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fuzzypi_control</name>
  <version>0.1.0</version>
  <description>PoE inverse kinematics and adaptive Fuzzy-PI end-effector control (the controller side).</description>
  <maintainer email="maintainers@fuzzypi.dev">fuzzypi maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>fuzzypi_common</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>fuzzypi_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>yourdfpy</exec_depend>
  <exec_depend>pinocchio</exec_depend>  <!-- estimator_node -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-pybullet</test_depend>
  <test_depend>modern_robotics</test_depend>
  <test_depend>fuzzypi_sim</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
