"""rosbag2-compatible MCAP bags: a writer and a reader that survive a killed recorder.

Why not rosbag2 itself: the recorder and the analysis tools of this project must run in a
plain venv and without a ROS runtime (report, replay and tests read bags with no rclpy).
So bags are written with the ``mcap`` package and laid out exactly as rosbag2's MCAP
storage plugin lays them out, so that they open in Foxglove and in ``ros2 bag info``:

* header profile ``ros2``; one schema per type, encoding ``ros2msg``, named
  ``pkg/msg/Type``, holding the full concatenated definition (:mod:`ei_msgs_py.codecs.msgdefs`);
* one channel per topic, message encoding ``cdr``, metadata ``offered_qos_profiles``
  (rosbag2's YAML) and ``topic_type_hash``;
* at close, a metadata record named ``rosbag2`` whose ``serialized_metadata`` is
  rosbag2's YAML metadata block (version 9, as Jazzy and Kilted write it);
* right after the header, the writer's ``custom_data`` also as a metadata record named
  ``custom_data`` (:data:`CUSTOM_DATA_RECORD`), so that a bag cut short, which never got
  its ``rosbag2`` record, still says what it holds (rosbag2 and Foxglove ignore or just
  list metadata records they do not know).

Crash safety (why chunks end often): a recorder killed with SIGKILL leaves no summary and
no footer, and the chunk it was filling never reaches the file.  :class:`BagWriter` ends
a chunk when its log time span reaches ``flush_every_s`` (default 1 s), when it has been
open ``flush_every_wall_s`` of wall time (default 1 s), or when it exceeds
``chunk_size`` bytes, and writes through an unbuffered file, so every finished chunk is
in the operating system at once: a kill loses at most the chunk in progress, i.e. under
a second of data.  (The OS keeps those bytes across a process kill; only a power loss
would need ``fsync``, which we do not pay for.)

Reading: :func:`open_bag` validates the file and picks one of two paths.  An intact bag
is read through mcap's indexed :class:`~mcap.reader.SeekingReader` (raw messages cost
about what mcap itself costs; nothing is decoded unless asked).  A bag without a
readable footer or summary is scanned sequentially with mcap's ``StreamReader``: every
complete record before the cut is used, the partial last one is dropped, and the reader
reports the truncation (:attr:`BagReader.truncated`, :meth:`BagReader.truncation`, or
:class:`~ei_msgs_py.bag.errors.TruncatedBagError` when ``strict``).

This module imports neither rclpy nor any message package.

The modules: :mod:`.writer`, :mod:`.reader`, :mod:`.metadata` (rosbag2's metadata block and
constants), :mod:`.qos_yaml` (a channel's QoS YAML), :mod:`.errors` (what readers raise).
"""

from ei_msgs_py.bag.metadata import DEFAULT_CHUNK_SIZE, DEFAULT_FLUSH_EVERY_S, MCAP_MAGIC, ROS_DISTRO
from ei_msgs_py.bag.qos_yaml import QosProfile, offered_qos_profiles_yaml, qos_profiles_yaml
from ei_msgs_py.bag.reader import BagReader, DecodedMessage, RawMessage, TopicInfo, open_bag
from ei_msgs_py.bag.writer import BagWriter, CUSTOM_DATA_RECORD

__all__ = [
    "BagReader",
    "BagWriter",
    "CUSTOM_DATA_RECORD",
    "DEFAULT_CHUNK_SIZE",
    "DEFAULT_FLUSH_EVERY_S",
    "DecodedMessage",
    "MCAP_MAGIC",
    "QosProfile",
    "ROS_DISTRO",
    "RawMessage",
    "TopicInfo",
    "offered_qos_profiles_yaml",
    "open_bag",
    "qos_profiles_yaml",
]
