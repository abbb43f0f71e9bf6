<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fuzzypi_experiments</name>
  <version>0.1.0</version>
  <description>The paper's experiment: in-process batch runner, analysis of recorded bags into Table 2 and Figs. 6-10.</description>
  <maintainer email="maintainers@fuzzypi.dev">fuzzypi maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>fuzzypi_common</exec_depend>
  <exec_depend>fuzzypi_sim</exec_depend>
  <exec_depend>fuzzypi_control</exec_depend>
  <exec_depend>fuzzypi_bag</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
