<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ei_sim</name>
  <version>0.1.0</version>
  <description>pymunk foraging world, sensing, headless runner, simulator and recorder nodes, launcher, the offline experiments (sweeps, analysis, the Section V game) and the ei-forage CLI.</description>
  <maintainer email="dev@ei-foraging.invalid">EI foraging developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ei_msgs_py</exec_depend>
  <exec_depend>ei_ros</exec_depend>
  <exec_depend>ei_coordination</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pil</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-pymunk-pip</exec_depend>
  <exec_depend>python3-nashpy-pip</exec_depend>
  <exec_depend>python3-dask-distributed-pip</exec_depend>
  <exec_depend>python3-foxglove-sdk-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
