<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fuzzypi_viz</name>
  <version>0.1.0</version>
  <description>See the robot: frame transforms, robot description and markers of a run for bags and Foxglove, and a live Foxglove WebSocket bridge.</description>
  <maintainer email="maintainers@fuzzypi.dev">fuzzypi maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>fuzzypi_common</exec_depend>
  <exec_depend>fuzzypi_control</exec_depend>
  <exec_depend>fuzzypi_bag</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>yourdfpy</exec_depend>
  <!-- PyPI: rosbags 0.11.9 (the Jazzy type store: definitions and CDR of tf2_msgs, which has no
       wheel), foxglove-sdk 0.30.3 (the WebSocket server); websockets and mcap-ros2-support (tests) -->
  <exec_depend>python3-rosbags</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>foxglove-sdk</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-websockets</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
