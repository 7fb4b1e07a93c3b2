"""ei_msgs_py, the interface every other package depends on: :mod:`.records` (the pure
dataclasses and batches robots and the simulator exchange), :mod:`.topics` (the names),
:mod:`.qos` (the profiles), :mod:`.codecs` (the CDR message layouts) and :mod:`.bag`
(rosbag2-compatible MCAP writer and reader).  Importing it loads neither rclpy nor any
message package; only :func:`ei_msgs_py.qos.to_rclpy` needs rclpy, when called."""
