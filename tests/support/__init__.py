"""What the tests share and are not tests themselves: ``helpers`` (small worlds and
observations), ``bagmaker`` (test bags without ROS), ``foxglove_client`` (a Foxglove
WebSocket client), ``netns`` (hosts in network namespaces), and the processes some
tests start by path, ``netns_probe.py`` and ``stranger.py``.  Tests import them as
``from support.bagmaker import make_bag`` (``tests/`` is on ``sys.path``)."""
