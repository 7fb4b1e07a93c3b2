"""The run's bag, opened the same way by every recorder: the recorder node, and the
writer process of the composed recorder (:mod:`ei_sim.ros.composed_recorder`).  No
rclpy here, so the writer process starts without it.

A recording never overwrites a finished bag: it is written to ``NAME.partial.mcap``
beside ``NAME.mcap`` (:func:`partial_path`) and renamed to ``NAME.mcap`` when it is
closed with the run's ``/trial/summary`` in it, i.e. when the trial ran to its end.  A
run cut short (Ctrl-C, a crash) leaves its bag under the partial name, a finished,
readable file whose report says where it stops, and the bag of the last finished run
untouched.  Chunks are compressed (:data:`COMPRESSION`, docs/replay.md says why).
"""

from __future__ import annotations

import os
from pathlib import Path

from ei_coordination.config import ConfigError
from ei_msgs_py import codecs, topics
from ei_msgs_py.bag import BagWriter
from ei_msgs_py.qos import to_bag_yaml

__all__ = ["COMPRESSION", "LogClock", "RunBagWriter", "open_run_bag", "partial_path"]

#: the chunk compression of a run's bag: one of rosbag2's MCAP storage presets (zstd)
COMPRESSION = "zstd"


def partial_path(path: str | os.PathLike[str]) -> Path:
    """Where a recording of ``path`` is written until the run ends: ``x.mcap`` ->
    ``x.partial.mcap`` (``x`` -> ``x.partial.mcap`` for a name without the suffix)."""
    p = Path(path)
    stem = p.name[:-len(".mcap")] if p.name.endswith(".mcap") else p.name
    return p.with_name(stem + ".partial.mcap")


class RunBagWriter(BagWriter):
    """A run's bag: written under :func:`partial_path`, renamed to ``final_path`` on
    close once the trial's summary was written (the run finished)."""

    def __init__(self, path: str | os.PathLike[str], **kwargs):
        self.final_path = Path(path)
        self.finished = False
        # a name that is not a regular file (a device such as /dev/full, a FIFO) is written
        # in place: a rename onto it would replace the device with a file, and the partial
        # name would be a new file beside it (in /dev)
        self.in_place = os.path.lexists(self.final_path) and not self.final_path.is_file()
        super().__init__(self.final_path if self.in_place else partial_path(path), **kwargs)

    def write(self, topic: str, data: bytes, log_time_ns: int, *args, **kwargs) -> None:
        super().write(topic, data, log_time_ns, *args, **kwargs)
        if topic == topics.SUMMARY:
            self.finished = True

    def close(self) -> None:
        if self.closed or not self.finished or self.in_place:
            super().close()  # a run cut short: the bag keeps its partial name
            return
        written = self.path
        self.path = self.final_path  # the file name the rosbag2 metadata record gives
        super().close()
        os.replace(written, self.final_path)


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
        bag = RunBagWriter(path, compression=COMPRESSION,
                           custom_data={"ei.config": config_text, "ei.seed": str(seed),
                                        **codecs.BAG_FIELDS})
    except OSError as e:
        # the name the user gave, not the partial one it is written under; a write has
        # none (a full disk)
        where = f": {path}" if e.filename else ""
        raise ConfigError(f"cannot write bag: {e.strerror or e}{where}") from None
    stamps = {}
    for spec in topics.run_topics(robots, marker_every):
        bag.add_topic(spec.name, spec.type_name, to_bag_yaml(spec.qos))
        stamps[spec.name] = topics.log_time_function(spec, period_ns)
    return bag, stamps
