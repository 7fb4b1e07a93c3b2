"""The recorder node: every topic of the run into a rosbag2-compatible MCAP file.

It subscribes to every topic of :func:`ei_msgs_py.topics.run_topics` with ``raw=True``
and writes the CDR bytes it receives, untouched, with :class:`ei_msgs_py.bag.BagWriter`
(profile ``ros2``, ``ros2msg`` schemas with the full concatenated definitions, ``cdr``
encoding, ``offered_qos_profiles`` channel metadata from :mod:`ei_msgs_py.qos`, and
the ``rosbag2`` metadata record at close).  Nothing is deserialized except the few
bytes that give each message's sim time.

Log times are **sim time**, taken from each message (header stamps; the tick of an
observation or telemetry message; the latest sim time seen for the summary), as
``ros2 bag record --use-sim-time`` would log them.  That makes a bag's timeline the
trial's and independent of how fast the run went.

Crash safety: the writer ends a chunk every second of log time and every second of
wall time, and this node's timer flushes a chunk that has sat idle for ``flush_s``
(0.5 s), so a recorder killed mid-run loses at most about one second of data.

The run's config and seed go into the bag's ``custom_data`` (``ei.config``,
``ei.seed``), so a bag says which trial it holds.

Handshake: once each of its subscriptions has matched a publisher, the node publishes
a latched ``/recorder/ready`` (the simulator waits for it before tick 0).  Every 10
ticks of ``/clock`` it has written it publishes that sim time on
``/recorder/progress``: in lockstep the simulator does not run more than
``record_window`` ticks ahead of it (back-pressure; without it a recorder starved of CPU
would fall more than the QoS depth behind and lose messages, which a 39-robot run on a
busy 2-core machine did).  With
``exit_when_done`` it closes the bag by itself after the trial summary arrived and the
topics have been quiet for ``quiet_s``, or at the latest ``linger_s`` after the summary
(a stranger that keeps publishing on a run's topics cannot hold the bag open); on shutdown (SIGINT/SIGTERM) it closes the bag
too (:meth:`close` is idempotent).
"""

from __future__ import annotations

import time
from functools import partial

from rclpy.node import Node

from ei_coordination.config import ConfigError
from ei_coordination.ros.parameters import NODE_OPTIONS, config_json, trial_node_parameters
from ei_msgs_py import codecs, topics
from ei_msgs_py.qos import LATCHED, to_rclpy

from ei_sim.ros.run_bag import LogClock, open_run_bag

from ei_ros.process import steady_clock

__all__ = ["LogClock", "RecorderNode", "main", "open_run_bag"]

_REC_PARAMETERS = (("path", ""), ("marker_every", 5), ("exit_when_done", True),
                   ("quiet_s", 0.3), ("flush_s", 0.5), ("linger_s", 3.0))


class RecorderNode(Node):
    def __init__(self, *, parameter_overrides=None, context=None):
        super().__init__(topics.RECORDER_NODE, context=context,
                         parameter_overrides=list(parameter_overrides or []), **NODE_OPTIONS)
        self.cfg, self.seed = trial_node_parameters(self, _REC_PARAMETERS)
        get = lambda name: self.get_parameter(name).value  # noqa: E731
        path = str(get("path"))
        if not path:
            raise ConfigError("recorder: parameter path (the .mcap file to write) is required")
        self.exit_when_done = bool(get("exit_when_done"))
        self.quiet_s = float(get("quiet_s"))
        self.linger_s = float(get("linger_s"))
        self._summary_wall: float | None = None  # when the summary arrived
        self.flush_s = float(get("flush_s"))
        self.period_ns = codecs.dt_ns(self.cfg.world.dt)
        self.bag, stamps = open_run_bag(path, config_json(self.cfg), self.seed, self.cfg.robots,
                                        int(get("marker_every")), self.period_ns)
        self.path = self.bag.path
        self.counts: dict[str, int] = {}
        self.log_clock = LogClock()
        self.summary_seen = False
        self.done = False
        self.ready = False
        self._unflushed = 0
        self._last_wall = time.monotonic()
        self.subs = []
        for spec in topics.run_topics(self.cfg.robots, int(get("marker_every"))):
            self.counts[spec.name] = 0
            self.subs.append(self.create_subscription(
                topics.message_class(spec.type_name), spec.name,
                partial(self._on_message, spec.name, stamps[spec.name]),
                to_rclpy(spec.qos), raw=True))
        self.ready_pub = self.create_publisher(topics.message_class(topics.STRING_TYPE),
                                               topics.RECORDER_READY, to_rclpy(LATCHED))
        self.progress_pub = self.create_publisher(topics.message_class(topics.CLOCK_TYPE),
                                                  topics.RECORDER_PROGRESS, to_rclpy(LATCHED))
        self._progress_tick = -topics.PROGRESS_EVERY
        self._timer = self.create_timer(0.1, self._on_timer, clock=steady_clock())

    def _on_message(self, topic: str, stamp, data: bytes) -> None:
        if self.bag.closed:
            return
        t = self.log_clock.time_of(stamp, data)
        self.bag.write(topic, data, t)
        self.counts[topic] += 1
        self._unflushed += 1
        self._last_wall = time.monotonic()
        if topic == topics.SUMMARY:
            self.summary_seen = True
            if self._summary_wall is None:
                self._summary_wall = time.monotonic()
        elif topic == topics.CLOCK:
            tick = t // self.period_ns
            if tick - self._progress_tick >= topics.PROGRESS_EVERY:
                self._progress_tick = tick
                self.progress_pub.publish(codecs.encode_clock(t))

    def _on_timer(self) -> None:
        if self.bag.closed:
            return
        if not self.ready and all(s.get_publisher_count() >= 1 for s in self.subs):
            self.ready = True
            self.ready_pub.publish(codecs.encode_string("ready"))
        idle = time.monotonic() - self._last_wall
        if self._unflushed and idle >= self.flush_s:
            self.bag.flush()
            self._unflushed = 0
        if self.exit_when_done and self.summary_seen and (
                idle >= self.quiet_s or time.monotonic() - self._summary_wall >= self.linger_s):
            self.close()
            self.done = True

    @property
    def message_count(self) -> int:
        return sum(self.counts.values())

    def close(self) -> None:
        """Finish the bag (summary, footer, rosbag2 metadata); idempotent."""
        self.bag.close()


def main(args: list[str] | None = None) -> int:
    """``recorder_node``: the recorder alone in its process (``ros2 run`` entry point).

    Exits by itself once the trial summary was recorded (``exit_when_done``), or on
    SIGINT/SIGTERM; the bag is closed either way.
    """
    from ei_ros.process import serve, set_parent_death_signal

    set_parent_death_signal()
    node, _ = serve("recorder_node", lambda context: RecorderNode(context=context),
                    lambda node: node.done, args=args, executor="events", step=0.2,
                    finish=RecorderNode.close, refuse=(ConfigError,))
    return 2 if node is None else 0


if __name__ == "__main__":
    raise SystemExit(main())
