"""ei_msgs_py package."""
