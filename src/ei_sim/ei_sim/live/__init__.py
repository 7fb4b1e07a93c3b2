"""Watching a run live: the Foxglove WebSocket server of the simulator's process
(``--foxglove``) and the built-in web view (``--view``, ``ei-forage view``).

:mod:`.address` parses ``[HOST:]PORT``; :mod:`.server` serves every topic of a run over
the Foxglove WebSocket protocol with the same names, ``ros2msg`` schemas, ``cdr`` bytes
and log times as the bag; :mod:`.view` serves the page in ``web/``.  Nothing here imports
rclpy: the simulator's node is tapped by duck typing (its publishers and subscriptions).
"""
