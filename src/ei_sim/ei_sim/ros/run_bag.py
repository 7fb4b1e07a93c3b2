"""The run's bag, opened the same way by every recorder: the recorder node, and the
writer process of the composed recorder (:mod:`ei_sim.ros.composed_recorder`).  No
rclpy here, so the writer process starts without it."""

from __future__ import annotations

from ei_coordination.config import ConfigError
from ei_msgs_py import codecs, topics
from ei_msgs_py.bag import BagWriter
from ei_msgs_py.qos import to_bag_yaml

__all__ = ["LogClock", "open_run_bag"]


class LogClock:
    """A message's log time (sim time, ns): its own (``stamp(data)``, see
    :func:`ei_msgs_py.topics.log_time_function`), else the latest sim time seen."""

    def __init__(self):
        self.last_ns = 0

    def time_of(self, stamp, data: bytes) -> int:
        t = None
        if stamp is not None:
            try:
                t = stamp(data)
            except (codecs.CodecError, ValueError):
                t = None
        if t is None:
            return self.last_ns
        self.last_ns = max(self.last_ns, t)
        return t


def open_run_bag(path: str, config_text: str, seed: int, robots: int, marker_every: int,
                 period_ns: int):
    """The run's bag (its config, ``config_text``, and seed in the custom data), with
    every topic of a run of ``robots`` added; (writer, topic -> log-time function).
    ConfigError (one line) when it cannot be written."""
    try:
        bag = BagWriter(path, custom_data={"ei.config": config_text, "ei.seed": str(seed)})
    except OSError as e:
        where = f": {e.filename}" if e.filename else ""  # a write has none (a full disk)
        raise ConfigError(f"cannot write bag: {e.strerror or e}{where}") from None
    stamps = {}
    for spec in topics.run_topics(robots, marker_every):
        bag.add_topic(spec.name, spec.type_name, to_bag_yaml(spec.qos))
        stamps[spec.name] = topics.log_time_function(spec, period_ns)
    return bag, stamps
