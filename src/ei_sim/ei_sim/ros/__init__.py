"""The simulator's ROS 2 shells: :mod:`.sim_node` (the world over topics, lockstep or
real time), :mod:`.recorder_node` (the bag), :mod:`.container` (several robot nodes in one
process), :mod:`.launch` (one trial as a graph of processes), :mod:`.replay` (a bag back
on its topics), :mod:`.hosts` (robots on other hosts), :mod:`.composed_recorder` and
:mod:`.graph` (the in-process graph the tests use).  The plumbing every process shares
(its lifecycle, DDS isolation, shared-memory hygiene, node taps) is :mod:`ei_ros`."""
