<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fuzzypi_bag</name>
  <version>0.1.0</version>
  <description>Record ROS 2 topics to rosbag2 MCAP bags and replay them, without rosbag2.</description>
  <maintainer email="maintainers@fuzzypi.dev">fuzzypi maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>fuzzypi_common</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <!-- the types of config/bag.yaml's topic_types, subscribed before their publishers exist -->
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>fuzzypi_msgs</exec_depend>
  <!-- PyPI: rosbags 0.11.9, mcap 1.6.0 (+ zstandard), mcap-ros2-support (tests) -->
  <exec_depend>python3-rosbags</exec_depend>
  <exec_depend>python3-mcap</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
