"""The robot's ROS 2 shell: :mod:`.robot_node` wires one robot's core (the controller)
to its observation, command and telemetry topics, in a process whose lifecycle is
:mod:`ei_ros.process`'s; :mod:`.parameters` is a trial as ROS parameters.  Nothing outside
``ros/`` subpackages and the ROS plumbing (:mod:`ei_ros`) imports rclpy."""
