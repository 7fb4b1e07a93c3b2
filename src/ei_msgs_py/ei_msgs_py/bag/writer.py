"""The bag writer: rosbag2's MCAP layout, chunks ended often so that a killed recorder loses
under a second of data (see :mod:`ei_msgs_py.bag`)."""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Mapping
from pathlib import Path

from mcap.well_known import MessageEncoding, Profile, SchemaEncoding
from mcap.writer import LIBRARY_IDENTIFIER as _MCAP_LIBRARY
from mcap.writer import CompressionType
from mcap.writer import Writer as _McapWriter

from ei_msgs_py.bag.errors import (
    BagError,
    Closes,
    UnknownTopicError,
)
from ei_msgs_py.bag.metadata import (
    DEFAULT_CHUNK_SIZE,
    DEFAULT_FLUSH_EVERY_S,
    ROS_DISTRO,
    _rosbag2_metadata_yaml,
    _TopicRecord,
)
from ei_msgs_py.bag.qos_yaml import _DEFAULT_QOS_YAML, _validate_qos_yaml
from ei_msgs_py.codecs.msgdefs import message_definition, type_hash

log = logging.getLogger(__name__)

# -------------------------------------------------------------------------- writer


class _UnbufferedFile:
    """Write-only file for mcap's Writer whose every ``write`` goes straight to the OS.

    mcap's Writer batches records itself (a whole chunk is one ``write``), so a Python
    buffer on top would only delay finished chunks, which then die with a killed process.
    """

    def __init__(self, path: Path):
        flags = os.O_WRONLY | os.O_CREAT | os.O_TRUNC | getattr(os, "O_CLOEXEC", 0)
        self._fd = -1  # so that __del__ of a file that never opened has nothing to close
        self._fd = os.open(path, flags, 0o644)
        self._pos = 0

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        while view:
            written = os.write(self._fd, view)
            view = view[written:]
        self._pos += len(data)
        return len(data)

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        """Nothing is buffered here."""

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1

    def __del__(self) -> None:  # an abandoned writer must not leak its descriptor
        self.close()


def _library_string() -> str:
    try:
        from importlib.metadata import PackageNotFoundError, version
        try:
            ours = version("ei-foraging")
        except PackageNotFoundError:
            ours = "dev"
    except ImportError:  # pragma: no cover - stdlib always has it on 3.11
        ours = "dev"
    return f"ei-foraging ei_msgs_py.bag/{ours}; {_MCAP_LIBRARY}"


_COMPRESSION = {"none": CompressionType.NONE, "": CompressionType.NONE,
                "zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4}


def _normalize_type_name(type_name: str) -> str:
    """rosbag2 names types ``pkg/msg/Type``; accept ``pkg/Type`` too."""
    parts = type_name.split("/")
    if len(parts) == 2 and all(parts):
        return f"{parts[0]}/msg/{parts[1]}"
    if len(parts) == 3 and parts[1] == "msg" and parts[0] and parts[2]:
        return type_name
    raise ValueError(f"not a ROS 2 message type name: {type_name!r}; "
                     "expected 'package/msg/Type'")


#: Name of the metadata record holding the writer's ``custom_data``, written at the start.
CUSTOM_DATA_RECORD = "custom_data"


class BagWriter(Closes):  # a with block always finishes the file, a complete, indexed bag
    """Writes a rosbag2-compatible MCAP file; use as a context manager.

    >>> with BagWriter(path) as bag:                      # doctest: +SKIP
    ...     bag.add_topic("/clock", "rosgraph_msgs/msg/Clock", qos_profiles_yaml())
    ...     bag.write("/clock", cdr_bytes, log_time_ns=t)

    Chunk policy (see the module docstring): a chunk ends before a message whose log
    time is ``flush_every_s`` or more past the chunk's first message, or when the chunk
    has been open ``flush_every_wall_s`` seconds of wall time (checked on each write),
    or when it exceeds ``chunk_size`` bytes.  Either time bound may be None.  Set
    ``flush_every_wall_s=None`` for byte-reproducible files (the wall bound depends on
    timing); keep it for a recorder whose log time may stall or jump back.  A recorder
    that can go quiet should call :meth:`flush` from a timer.
    """

    def __init__(self, path: str | os.PathLike[str], *, chunk_size: int = DEFAULT_CHUNK_SIZE,
                 compression: str = "none",
                 flush_every_s: float | None = DEFAULT_FLUSH_EVERY_S,
                 flush_every_wall_s: float | None = DEFAULT_FLUSH_EVERY_S,
                 custom_data: Mapping[str, str] | None = None,
                 ros_distro: str = ROS_DISTRO):
        if compression not in _COMPRESSION:
            raise ValueError(f"compression must be one of none, zstd, lz4; got {compression!r}")
        if chunk_size <= 0:
            raise ValueError(f"chunk_size must be positive; got {chunk_size}")
        for name, value in (("flush_every_s", flush_every_s),
                            ("flush_every_wall_s", flush_every_wall_s)):
            if value is not None and value <= 0:
                raise ValueError(f"{name} must be positive or None; got {value}")
        if custom_data and not all(isinstance(k, str) and isinstance(v, str)
                                   for k, v in custom_data.items()):
            raise ValueError("custom_data must map str to str (rosbag2 stores strings)")
        self.path = Path(path)
        self._flush_ns = None if flush_every_s is None else int(flush_every_s * 1e9)
        self._flush_wall_s = flush_every_wall_s
        self._custom_data = dict(custom_data or {})
        self._ros_distro = ros_distro
        self._topics: dict[str, _TopicRecord] = {}
        self._schemas: dict[str, int] = {}
        self._chunk_start_ns: int | None = None
        self._chunk_start_wall = 0.0
        self._first_ns: int | None = None
        self._last_ns: int | None = None
        self._message_count = 0
        self._closed = False
        self._file = _UnbufferedFile(self.path)
        self._mcap = _McapWriter(self._file, chunk_size=chunk_size,
                                 compression=_COMPRESSION[compression])
        self._mcap.start(profile=Profile.ROS2, library=_library_string())
        if self._custom_data:
            self._mcap.add_metadata(CUSTOM_DATA_RECORD, dict(self._custom_data))

    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def message_count(self) -> int:
        return self._message_count

    def add_topic(self, topic: str, type_name: str, qos_profiles_yaml: str | None = None, *,
                  topic_type_hash: str | None = None) -> int:
        """Register ``topic`` with its type; returns the MCAP channel id.

        ``qos_profiles_yaml`` is the ``offered_qos_profiles`` text (build it with
        :func:`qos_profiles_yaml`); None means one default offer (reliable, volatile,
        keep_last 10).  ``topic_type_hash`` defaults to the RIHS01 hash rosidl installed
        for the type ("" when unknown, as rosbag2 writes).  Adding the same topic again
        with the same type returns the existing channel.
        """
        self._check_open()
        type_name = _normalize_type_name(type_name)
        existing = self._topics.get(topic)
        if existing is not None:
            if existing.type_name != type_name:
                raise BagError(f"topic {topic!r} already added with type "
                               f"{existing.type_name}, not {type_name}")
            return existing.channel_id
        qos = qos_profiles_yaml if qos_profiles_yaml is not None else _DEFAULT_QOS_YAML
        _validate_qos_yaml(qos)
        if topic_type_hash is None:
            topic_type_hash = type_hash(type_name) or ""
        schema_id = self._schemas.get(type_name)
        if schema_id is None:
            schema_id = self._mcap.register_schema(
                name=type_name, encoding=SchemaEncoding.ROS2,
                data=message_definition(type_name).encode("utf-8"))
            self._schemas[type_name] = schema_id
        channel_id = self._mcap.register_channel(
            topic=topic, message_encoding=MessageEncoding.CDR, schema_id=schema_id,
            metadata={"offered_qos_profiles": qos, "topic_type_hash": topic_type_hash})
        self._topics[topic] = _TopicRecord(topic, type_name, channel_id, qos, topic_type_hash)
        return channel_id

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None, sequence: int | None = None) -> None:
        """Append one CDR-serialized message; ``log_time_ns`` is the receive time.

        ``publish_time_ns`` defaults to the log time, ``sequence`` to a per-topic count
        from 1 (so gaps show where messages were dropped).
        """
        self._check_open()
        record = self._topics.get(topic)
        if record is None:
            raise UnknownTopicError(topic, self._topics)
        self._maybe_end_chunk(log_time_ns)
        if sequence is None:
            sequence = record.next_sequence
        record.next_sequence = sequence + 1
        self._mcap.add_message(record.channel_id, log_time_ns, data,
                               log_time_ns if publish_time_ns is None else publish_time_ns,
                               sequence)
        record.message_count += 1
        self._message_count += 1
        if self._first_ns is None or log_time_ns < self._first_ns:
            self._first_ns = log_time_ns
        if self._last_ns is None or log_time_ns > self._last_ns:
            self._last_ns = log_time_ns

    def flush(self) -> None:
        """End the chunk in progress and hand every byte to the OS (no fsync)."""
        self._check_open()
        self._mcap.flush()
        self._chunk_start_ns = None

    def close(self) -> None:
        """Write the rosbag2 metadata record, the summary and the footer; idempotent."""
        if self._closed:
            return
        try:
            self._mcap.flush()
            self._mcap.add_metadata("rosbag2", self._rosbag2_record())
            self._mcap.finish()
        finally:
            self._closed = True
            self._file.close()

    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f"bag writer for {self.path} is closed")

    def _maybe_end_chunk(self, log_time_ns: int) -> None:
        """Apply the time bounds of the chunk policy before adding a message."""
        if self._chunk_start_ns is None:
            self._chunk_start_ns = log_time_ns
            if self._flush_wall_s is not None:
                self._chunk_start_wall = time.monotonic()
            return
        due = (self._flush_ns is not None
               and log_time_ns - self._chunk_start_ns >= self._flush_ns)
        if not due and self._flush_wall_s is not None:
            due = time.monotonic() - self._chunk_start_wall >= self._flush_wall_s
        if due:
            self._mcap.flush()
            self._chunk_start_ns = log_time_ns
            if self._flush_wall_s is not None:
                self._chunk_start_wall = time.monotonic()

    def _rosbag2_record(self) -> dict[str, str]:
        """The ``rosbag2`` metadata record rosbag2 writes at close.

        ``ROS_DISTRO`` is the key rosbag2's reader still looks up besides the YAML's own
        ``ros_distro``; ``ros_distro`` is the project's key for the same value.
        """
        start = self._first_ns or 0
        duration = 0 if self._first_ns is None else (self._last_ns or start) - start
        serialized = _rosbag2_metadata_yaml(
            file_name=self.path.name, topics=list(self._topics.values()), start_ns=start,
            duration_ns=duration, message_count=self._message_count,
            custom_data=self._custom_data, ros_distro=self._ros_distro)
        return {"serialized_metadata": serialized, "ros_distro": self._ros_distro,
                "ROS_DISTRO": self._ros_distro}


