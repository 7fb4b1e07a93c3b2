"""The robot's ROS 2 shell: :mod:`.robot_node` wires one robot's core (the controller)
to its observation, command and telemetry topics.  Nothing outside ``ros/`` subpackages
imports rclpy."""
