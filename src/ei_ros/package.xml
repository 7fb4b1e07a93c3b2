<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ei_ros</name>
  <version>0.1.0</version>
  <description>The ROS 2 plumbing every process of the EI foraging graph shares: one process's lifecycle (signals, init, spin, ordered teardown), a run's DDS isolation and shared-memory hygiene, and taps on a node's messages.</description>
  <maintainer email="dev@ei-foraging.invalid">EI foraging developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
