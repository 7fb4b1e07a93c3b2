<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ei_msgs_py</name>
  <version>0.1.0</version>
  <description>Interface package of the EI foraging project: the records exchanged between robots and the simulator (pure dataclasses), topic names, QoS profiles, codecs to ROS 2 messages, and rosbag2-compatible MCAP I/O.</description>
  <maintainer email="dev@ei-foraging.invalid">EI foraging developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>mcap-ros2-support</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
