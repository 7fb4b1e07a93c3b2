"""ei_ros: the ROS 2 plumbing every process of the graph shares, whichever package its
nodes come from.

:mod:`.process` is one process's lifecycle (signals, init, nodes, spin, ordered
teardown); :mod:`.dds` a run's DDS isolation (its own domain, its discovery range, the
Fast DDS shared-memory files it leaves); :mod:`.tap` taps on a node (what it publishes
and receives, seen without touching its code).  The robot's package (``ei_coordination``)
and the simulator's (``ei_sim``) both import it; it imports neither of them, nor the
interface package: the standard library, and rclpy inside functions only, so importing
it never loads rclpy.
"""
