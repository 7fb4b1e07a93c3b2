<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ei_coordination</name>
  <version>0.1.0</version>
  <description>Pure core of an EI robot: foraging FSM, conflict detector, coordination methods (Noise, Aggression, Repel), Effectiveness Index, stateless Q-learning and method selectors, plus the robot node that wraps them.</description>
  <maintainer email="dev@ei-foraging.invalid">EI foraging developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ei_msgs_py</exec_depend>
  <exec_depend>ei_ros</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
