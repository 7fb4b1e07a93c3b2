"""The composed recorder (``launch --record FILE --recorder composed``): the run's bag
written inside the simulator's process, as a rosbag2 recorder composed into a
component container would write it.

The simulator node publishes every world topic and subscribes to every robot's command
and telemetry, so its process already holds every byte of the run: this recorder taps
the node (:func:`ei_sim.ros.tap.tap_node`) and writes each message as it is published
or received, with no DDS reader of its own.  The bag is the one the recorder process
writes: the same topics, schemas, QoS metadata, custom data and log times
(:func:`ei_sim.ros.recorder_node.open_run_bag`, ``LogClock``), published bytes padded as
rmw_fastrtps pads them (``tap.pad4``), so a reader cannot tell them apart (a test holds
the two bags of one lockstep run equal message by message).

What it gives up: the recorder process overlaps its writing with the simulator's work
and survives the simulator's crash; this one costs the simulator's process the MCAP
writing (chunked, compressed as the writer does it) and closes the bag when the run
ends or the launcher is stopped (a killed launcher leaves the chunks written so far,
readable up to the damage).  No back-pressure is needed: nothing can fall behind.
"""

from __future__ import annotations

from ei_msgs_py import codecs

from ei_sim.ros.recorder_node import LogClock, open_run_bag
from ei_sim.ros.tap import pad4, tap_node

__all__ = ["ComposedRecorder"]


class ComposedRecorder:
    def __init__(self, cfg, seed: int, path: str, marker_every: int):
        self.bag, self._stamps = open_run_bag(path, cfg, seed, marker_every,
                                              codecs.dt_ns(cfg.world.dt))
        self._clock = LogClock()
        self.written = 0

    def tap_node(self, node):
        """Record what ``node`` publishes and receives on the run's topics."""
        return tap_node(node, self._stamps, self._tee)

    def _tee(self, then, topic: str, published: bool):
        stamp, write, clock = self._stamps[topic], self.bag.write, self._clock

        def tee(data):
            if isinstance(data, (bytes, bytearray, memoryview)) and not self.bag.closed:
                data_ = pad4(data) if published else bytes(data)
                write(topic, data_, clock.time_of(stamp, data_))
                self.written += 1
            return then(data)
        return tee

    def close(self) -> None:
        self.bag.close()
