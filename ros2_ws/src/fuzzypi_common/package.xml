<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fuzzypi_common</name>
  <version>0.1.0</version>
  <description>What the driver side and the controller side of fuzzypi share: the topic contract's QoS, stamps, frames and path resolution.</description>
  <maintainer email="maintainers@fuzzypi.dev">fuzzypi maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
