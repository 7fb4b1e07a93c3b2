"""The simulator's ROS 2 shells: :mod:`.sim_node` (the world over topics, lockstep or
real time), :mod:`.recorder_node` (the bag), :mod:`.container` (several robot nodes in one
process), :mod:`.launch` (one trial as a graph of processes), :mod:`.replay` (a bag back
on its topics) and :mod:`.graph` (DDS isolation, executors, shared-memory hygiene, the
in-process graph the tests use)."""
