"""rosbag2-compatible MCAP bags: a writer and a reader that survive a killed recorder.

Why not rosbag2 itself: the recorder and the analysis tools of this project must run in a
plain venv and without a ROS runtime (report, replay and tests read bags with no rclpy).
So bags are written with the ``mcap`` package and laid out exactly as rosbag2's MCAP
storage plugin lays them out, so that they open in Foxglove and in ``ros2 bag info``:

* header profile ``ros2``; one schema per type, encoding ``ros2msg``, named
  ``pkg/msg/Type``, holding the full concatenated definition (:mod:`.msgdefs`);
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
:class:`~ei_msgs_py.errors.TruncatedBagError` when ``strict``).

This module imports neither rclpy nor any message package.
"""

from __future__ import annotations

import heapq
import json
import logging
import os
import re
import struct
import time
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, Callable, NamedTuple

from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import CRCValidationError, StreamReader, breakup_chunk
from mcap.summary import Summary
from mcap.well_known import MessageEncoding, Profile, SchemaEncoding
from mcap.writer import LIBRARY_IDENTIFIER as _MCAP_LIBRARY
from mcap.writer import CompressionType
from mcap.writer import Writer as _McapWriter

from .errors import (
    BagError,
    BagNotFoundError,
    DamagedBagError,
    EmptyBagError,
    MissingTopicsError,
    NotMcapError,
    TruncatedBagError,
    UnknownTopicError,
)
from .msgdefs import message_definition, type_hash

__all__ = [
    "BagReader",
    "BagWriter",
    "DEFAULT_CHUNK_SIZE",
    "DEFAULT_FLUSH_EVERY_S",
    "DecodedMessage",
    "MCAP_MAGIC",
    "QosProfile",
    "RawMessage",
    "ROS_DISTRO",
    "TopicInfo",
    "offered_qos_profiles_yaml",
    "open_bag",
    "qos_profiles_yaml",
]

log = logging.getLogger(__name__)

MCAP_MAGIC = b"\x89MCAP0\r\n"
ROS_DISTRO = "kilted"
METADATA_VERSION = 9  # rosbag2's BagMetadata version in Jazzy and Kilted
STORAGE_IDENTIFIER = "mcap"
DEFAULT_CHUNK_SIZE = 768 * 1024  # rosbag2's MCAP default chunk size
DEFAULT_FLUSH_EVERY_S = 1.0

# What mcap raises when a record is cut short: EndOfFile / RecordLengthLimitExceeded /
# InvalidMagic (all McapError), struct.error when a fixed-size field is cut, and
# UnicodeDecodeError when a length-prefixed string is.
_FOOTER_RECORD_SIZE = 1 + 8 + 8 + 8 + 4  # opcode, length, summary start, offset, crc
#: what reading a cut or damaged record can raise (lengths, CRC, decompression, text)
_DAMAGE_ERRORS: tuple[type[BaseException], ...] = (
    McapError, struct.error, UnicodeDecodeError, CRCValidationError, ValueError, KeyError,
    IndexError, EOFError, OverflowError, MemoryError, RuntimeError)


# --------------------------------------------------------------------------- QoS YAML

_RELIABILITY = ("reliable", "best_effort", "system_default")
_DURABILITY = ("volatile", "transient_local", "system_default")
_HISTORY = ("keep_last", "keep_all", "system_default")
_LIVELINESS = ("automatic", "manual_by_topic", "system_default")
# RMW_DURATION_INFINITE, as rosbag2 records the deadline/lifespan/lease of a default offer.
_INFINITE = (9223372036, 854775807)


def _check_choice(name: str, value: str, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise ValueError(f"QoS {name} must be one of {', '.join(choices)}; got {value!r}")


@dataclass(frozen=True)
class QosProfile:
    """One publisher's offered QoS, in the policy names rosbag2 writes (metadata v9)."""

    reliability: str = "reliable"
    durability: str = "volatile"
    history: str = "keep_last"
    depth: int = 10
    liveliness: str = "automatic"
    deadline: tuple[int, int] = _INFINITE
    lifespan: tuple[int, int] = _INFINITE
    liveliness_lease_duration: tuple[int, int] = _INFINITE

    def __post_init__(self) -> None:
        _check_choice("reliability", self.reliability, _RELIABILITY)
        _check_choice("durability", self.durability, _DURABILITY)
        _check_choice("history", self.history, _HISTORY)
        _check_choice("liveliness", self.liveliness, _LIVELINESS)
        if isinstance(self.depth, bool) or not isinstance(self.depth, int) or self.depth < 0:
            raise ValueError(f"QoS depth must be a non-negative int; got {self.depth!r}")

    def yaml_lines(self) -> list[str]:
        """This profile as one item of a YAML block sequence, in yaml-cpp's layout."""
        def duration(key: str, value: tuple[int, int]) -> list[str]:
            return [f"  {key}:", f"    sec: {value[0]}", f"    nsec: {value[1]}"]
        return [
            f"- history: {self.history}",
            f"  depth: {self.depth}",
            f"  reliability: {self.reliability}",
            f"  durability: {self.durability}",
            *duration("deadline", self.deadline),
            *duration("lifespan", self.lifespan),
            f"  liveliness: {self.liveliness}",
            *duration("liveliness_lease_duration", self.liveliness_lease_duration),
            "  avoid_ros_namespace_conventions: false",
        ]


def offered_qos_profiles_yaml(*profiles: QosProfile) -> str:
    """The ``offered_qos_profiles`` channel metadata for the given publishers' offers.

    Same text as rosbag2's ``serialize_rclcpp_qos_vector`` (``YAML::Dump`` of a sequence:
    block style, no trailing newline); an empty list is ``[]``.
    """
    if not profiles:
        return "[]"
    return "\n".join(line for p in profiles for line in p.yaml_lines())


def qos_profiles_yaml(reliability: str = "reliable", durability: str = "volatile",
                      history: str = "keep_last", depth: int = 10) -> str:
    """``offered_qos_profiles`` for a topic with one publisher, from the simple fields."""
    return offered_qos_profiles_yaml(QosProfile(reliability=reliability,
                                                durability=durability,
                                                history=history, depth=depth))


_DEFAULT_QOS_YAML = qos_profiles_yaml()
"""The offer assumed for a topic added without QoS: reliable, volatile, keep_last 10."""


def _validate_qos_yaml(text: str) -> None:
    """Reject QoS metadata that rosbag2 could not parse back as a list of profiles."""
    import yaml  # lazy: only writers need it

    try:
        value = yaml.safe_load(text) if text else []
    except yaml.YAMLError as exc:
        raise ValueError(f"offered_qos_profiles is not valid YAML: {exc}") from None
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        raise ValueError("offered_qos_profiles must be a YAML sequence of profile mappings, "
                         f"e.g. qos_profiles_yaml(); got {text[:60]!r}")


# ------------------------------------------------------------- rosbag2 metadata YAML

_PLAIN_SCALAR = re.compile(r"^[A-Za-z_/][A-Za-z0-9_./-]*$")
_YAML_WORDS = {"true", "false", "yes", "no", "on", "off", "null", "y", "n", "~"}


def _yaml_str(value: str) -> str:
    """A YAML scalar for ``value``: plain when unambiguous (as yaml-cpp), else quoted."""
    if value and _PLAIN_SCALAR.match(value) and value.lower() not in _YAML_WORDS:
        return value
    return json.dumps(value)  # a JSON string is a valid double-quoted YAML scalar


def _yaml_block(lines: Iterable[str], indent: int) -> list[str]:
    pad = " " * indent
    return [pad + line for line in lines]


@dataclass
class _TopicRecord:
    """What the writer knows of a topic, for the channel and the rosbag2 metadata."""

    topic: str
    type_name: str
    channel_id: int
    qos_yaml: str
    type_hash: str
    message_count: int = 0
    next_sequence: int = 1


def _topic_yaml(t: _TopicRecord) -> list[str]:
    qos = t.qos_yaml.strip() or "[]"
    return [
        "- topic_metadata:",
        f"    name: {_yaml_str(t.topic)}",
        f"    type: {_yaml_str(t.type_name)}",
        f"    serialization_format: {MessageEncoding.CDR}",
        "    offered_qos_profiles:",
        *_yaml_block(qos.splitlines(), 6),
        f"    type_description_hash: {_yaml_str(t.type_hash)}",
        f"  message_count: {t.message_count}",
    ]


def _rosbag2_metadata_yaml(*, file_name: str, topics: list[_TopicRecord],
                           start_ns: int, duration_ns: int, message_count: int,
                           custom_data: Mapping[str, str], ros_distro: str) -> str:
    """rosbag2's ``serialized_metadata``: ``YAML::Dump`` of its BagMetadata (v9)."""
    lines = [
        f"version: {METADATA_VERSION}",
        f"storage_identifier: {STORAGE_IDENTIFIER}",
        "duration:",
        f"  nanoseconds: {duration_ns}",
        "starting_time:",
        f"  nanoseconds_since_epoch: {start_ns}",
        f"message_count: {message_count}",
        "topics_with_message_count:",
    ]
    topic_lines = [line for t in topics for line in _topic_yaml(t)]
    lines += _yaml_block(topic_lines or ["[]"], 2)
    lines += [
        'compression_format: ""',
        'compression_mode: ""',
        "relative_file_paths:",
        f"  - {_yaml_str(file_name)}",
        "files:",
        f"  - path: {_yaml_str(file_name)}",
        "    starting_time:",
        f"      nanoseconds_since_epoch: {start_ns}",
        "    duration:",
        f"      nanoseconds: {duration_ns}",
        f"    message_count: {message_count}",
    ]
    if custom_data:
        lines.append("custom_data:")
        lines += [f"  {_yaml_str(k)}: {_yaml_str(v)}" for k, v in custom_data.items()]
    else:
        lines.append("custom_data: ~")
    lines.append(f"ros_distro: {_yaml_str(ros_distro)}")
    return "\n".join(lines)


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


class BagWriter:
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

    # -- context manager: always finish the file, even when the body raised, so that
    #    whatever was recorded stays a complete, indexed bag.
    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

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


# -------------------------------------------------------------------------- reader


class RawMessage(NamedTuple):
    """One message as stored: CDR bytes, not decoded."""

    topic: str
    type_name: str
    log_time_ns: int
    data: bytes


class DecodedMessage(NamedTuple):
    """One message decoded by ``mcap_ros2`` (attribute access like a ROS message)."""

    topic: str
    type_name: str
    log_time_ns: int
    message: Any


@dataclass(frozen=True)
class TopicInfo:
    """A topic as the bag describes it."""

    topic: str
    type_name: str
    message_count: int
    message_encoding: str
    schema_encoding: str
    offered_qos_profiles: str
    type_hash: str


_Triple = tuple[Schema | None, Channel, Message]


@dataclass
class _Scan:
    """What a sequential pass over a damaged or unindexed file found.

    ``unit_starts`` lists, in file order, the earliest log time of each message-bearing
    top-level record (a chunk, or a message outside chunks); the iteration pass uses it to
    merge those records into log-time order while holding only what it must.
    """

    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    counts: dict[int, int] = field(default_factory=dict)
    metadata: list[Metadata] = field(default_factory=list)
    unit_starts: list[int] = field(default_factory=list)
    message_count: int = 0
    start_ns: int | None = None
    end_ns: int | None = None
    good_end: int = 0
    damaged: bool = False  # the pass stopped at a damaged record, not at the file's end
    truncated: bool = False
    cause: str = ""

    def add_message(self, message: Message) -> None:
        self.counts[message.channel_id] = self.counts.get(message.channel_id, 0) + 1
        self.message_count += 1
        t = message.log_time
        if self.start_ns is None or t < self.start_ns:
            self.start_ns = t
        if self.end_ns is None or t > self.end_ns:
            self.end_ns = t

    def add_definition(self, record: Schema | Channel) -> None:
        if isinstance(record, Schema):
            self.schemas[record.id] = record
        else:
            self.channels[record.id] = record


def _not_mcap_hint(head: bytes) -> str:
    if head.startswith(b"SQLite f"):
        return "it looks like a SQLite database, e.g. a rosbag2 .db3 bag"
    if head.startswith(b"#ROSBAG"):
        return "it looks like a ROS 1 bag"
    return ""


class BagReader:
    """Reads a rosbag2 MCAP bag, intact or cut short; prefer :func:`open_bag`.

    ``strict=False`` (default): a truncated bag yields every message of its complete
    chunks and stops cleanly at the cut; :attr:`truncated` says so, and a warning is
    logged.  ``strict=True``: iterations raise :class:`TruncatedBagError` after the last
    recoverable message.  ``notes`` collects oddities that do not stop reading (a profile
    other than ``ros2``, a missing summary).
    """

    def __init__(self, path: str | os.PathLike[str], *, strict: bool = False):
        self.path = _resolve_bag_path(Path(path))
        self.strict = strict
        self.notes: list[str] = []
        self.file_size = self.path.stat().st_size
        if self.file_size == 0:
            raise EmptyBagError(self.path)
        # Each query opens its own handle (iterations may interleave); this one only
        # serves validation, the header and the summary.
        with open(self.path, "rb") as f:
            self._header = self._read_header(f)
            self._summary = self._read_summary(f)
        self._scan_result: _Scan | None = None
        self.damage: DamagedBagError | None = None  # a damaged record met while reading
        if self._header.profile != Profile.ROS2:
            self.notes.append(f"header profile is {self._header.profile!r}, not 'ros2'; "
                              "read as a generic MCAP file")
        self._warned = False

    # -- opening

    def _read_header(self, f: IO[bytes]) -> Header:
        head = f.read(len(MCAP_MAGIC))
        if head != MCAP_MAGIC:
            if MCAP_MAGIC.startswith(head):
                raise TruncatedBagError(self.path, bytes_read=0, file_size=self.file_size,
                                        messages_read=0)
            raise NotMcapError(self.path, head, _not_mcap_hint(head))
        f.seek(0)
        try:
            record = next(StreamReader(f, record_size_limit=self.file_size).records)
        except (*_DAMAGE_ERRORS, StopIteration):
            raise TruncatedBagError(self.path, bytes_read=len(MCAP_MAGIC),
                                    file_size=self.file_size, messages_read=0) from None
        if not isinstance(record, Header):
            raise BagError(f"malformed MCAP file: {self.path}: first record is a "
                           f"{type(record).__name__}, expected a Header")
        return record

    def _read_summary(self, f: IO[bytes]) -> Summary | None:
        """The summary of a cleanly closed, indexed file; None sends reading to the scan."""
        if self.file_size < 2 * len(MCAP_MAGIC) + _FOOTER_RECORD_SIZE:
            return None
        f.seek(-len(MCAP_MAGIC), os.SEEK_END)
        if f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            return None  # not closed: no footer, a kill or a copy of a live file
        f.seek(0)
        try:
            summary = SeekingReader(f, validate_crcs=True,
                                    record_size_limit=self.file_size).get_summary()
        except (*_DAMAGE_ERRORS, OSError) as exc:
            self.notes.append(f"summary unreadable ({exc}); scanned the file instead")
            return None
        if (summary is None or summary.statistics is None
                or (summary.statistics.message_count > 0 and not summary.chunk_indexes)):
            self.notes.append("file has no chunk index or statistics; scanned it instead")
            return None
        return summary

    def close(self) -> None:
        """Drop cached scan results; no file stays open between queries."""
        self._scan_result = None

    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    # -- what the file says about itself

    @property
    def profile(self) -> str:
        return self._header.profile

    @property
    def library(self) -> str:
        return self._header.library

    @property
    def indexed(self) -> bool:
        """True when reading uses the file's summary and chunk index (the fast path)."""
        return self._summary is not None

    @property
    def truncated(self) -> bool:
        """True when the file ends before its footer, or a record of it is damaged (found
        so far; scans the file once if needed)."""
        return self.damage is not None or (self._summary is None and self._scan().truncated)

    def truncation(self) -> TruncatedBagError | None:
        """The truncation or damage, as an error object to report or raise; None if intact."""
        if self.damage is not None:
            return self.damage
        if not self.truncated:
            return None
        scan = self._scan()
        if scan.damaged:
            return DamagedBagError(self.path, bytes_read=scan.good_end, file_size=self.file_size,
                                   messages_read=scan.message_count, cause=scan.cause)
        return TruncatedBagError(self.path, bytes_read=scan.good_end,
                                 file_size=self.file_size, messages_read=scan.message_count)

    def raise_if_truncated(self) -> None:
        error = self.truncation()
        if error is not None:
            raise error

    def _definitions(self) -> tuple[dict[int, Schema], dict[int, Channel]]:
        if self._summary is not None:
            return self._summary.schemas, self._summary.channels
        scan = self._scan()
        return scan.schemas, scan.channels

    def _counts(self) -> dict[int, int]:
        if self._summary is not None:
            assert self._summary.statistics is not None
            return dict(self._summary.statistics.channel_message_counts)
        return self._scan().counts

    def topic_info(self) -> dict[str, TopicInfo]:
        """Every topic with its type, count, encodings and recorded QoS."""
        schemas, channels = self._definitions()
        counts = self._counts()
        out: dict[str, TopicInfo] = {}
        for channel in channels.values():
            schema = schemas.get(channel.schema_id)
            count = counts.get(channel.id, 0)
            previous = out.get(channel.topic)
            if previous is not None:  # several channels on one topic: add them up
                count += previous.message_count
            out[channel.topic] = TopicInfo(
                topic=channel.topic, type_name=schema.name if schema else "",
                message_count=count, message_encoding=channel.message_encoding,
                schema_encoding=schema.encoding if schema else "",
                offered_qos_profiles=channel.metadata.get("offered_qos_profiles", ""),
                type_hash=channel.metadata.get("topic_type_hash", ""))
        return out

    def topics(self) -> dict[str, tuple[str, int]]:
        """topic -> (type name, message count)."""
        return {t: (i.type_name, i.message_count) for t, i in self.topic_info().items()}

    @property
    def message_count(self) -> int:
        if self._summary is not None:
            assert self._summary.statistics is not None
            return self._summary.statistics.message_count
        return self._scan().message_count

    @property
    def time_range_ns(self) -> tuple[int, int] | None:
        """(first, last) log time, or None for a bag without messages."""
        if self._summary is not None:
            stats = self._summary.statistics
            assert stats is not None
            return None if stats.message_count == 0 else (stats.message_start_time,
                                                           stats.message_end_time)
        scan = self._scan()
        if scan.start_ns is None or scan.end_ns is None:
            return None
        return scan.start_ns, scan.end_ns

    def metadata(self) -> dict[str, dict[str, str]]:
        """MCAP metadata records, name -> key/value map (a later record of a name wins)."""
        if self._summary is not None:
            with open(self.path, "rb") as f:
                records = list(SeekingReader(f).iter_metadata())
        else:
            records = self._scan().metadata
        return {r.name: dict(r.metadata) for r in records}

    def rosbag2_metadata(self) -> dict[str, Any] | None:
        """The parsed ``serialized_metadata`` of the ``rosbag2`` record, if present."""
        import yaml

        record = self.metadata().get("rosbag2")
        if record is None or not record.get("serialized_metadata"):
            return None
        value = yaml.safe_load(record["serialized_metadata"])
        return value if isinstance(value, dict) else None

    # -- messages

    def iter_messages(self, topics: Iterable[str] | str | None = None) -> Iterator[RawMessage]:
        """Messages in log-time order (file order among equal times), not decoded.

        Raises :class:`MissingTopicsError` at once for topics the bag lacks.
        """
        types = self._channel_types()
        new = tuple.__new__  # RawMessage(...) without its Python-level __new__: ~10% faster
        return (new(RawMessage, (c.topic, types[c.id], m.log_time, m.data))
                for _, c, m in self._iter_triples(topics))

    def iter_decoded(self, topics: Iterable[str] | str | None = None
                     ) -> Iterator[DecodedMessage]:
        """Messages decoded with ``mcap_ros2`` from the schemas in the bag (no ROS needed)."""
        triples = self._iter_triples(topics)
        return self._decode(triples)

    def _decode(self, triples: Iterator[_Triple]) -> Iterator[DecodedMessage]:
        from mcap_ros2.decoder import DecoderFactory

        factory = DecoderFactory()
        decoders: dict[int, Callable[[bytes], Any]] = {}
        for schema, channel, message in triples:
            decoder = decoders.get(channel.id)
            if decoder is None:
                found = factory.decoder_for(channel.message_encoding, schema)
                if found is None:
                    raise BagError(
                        f"cannot decode topic {channel.topic} of {self.path}: message "
                        f"encoding {channel.message_encoding!r}, schema encoding "
                        f"{schema.encoding if schema else None!r} (need cdr + ros2msg)")
                decoder = decoders[channel.id] = found
            yield DecodedMessage(channel.topic, schema.name if schema else "",
                                 message.log_time, decoder(message.data))

    def _channel_types(self) -> dict[int, str]:
        schemas, channels = self._definitions()
        return {c.id: (schemas[c.schema_id].name if c.schema_id in schemas else "")
                for c in channels.values()}

    def _iter_triples(self, topics: Iterable[str] | str | None) -> Iterator[_Triple]:
        """Validate the topic filter now, then hand back the (lazy) message stream."""
        wanted: list[str] | None = None
        if topics is not None:
            wanted = [topics] if isinstance(topics, str) else list(topics)
            available = {c.topic for c in self._definitions()[1].values()}
            missing = set(wanted) - available
            if missing:
                raise MissingTopicsError(self.path, missing, available)
        if self._summary is not None:
            return self._iter_indexed(wanted)
        return self._iter_scanned(wanted)

    def _iter_indexed(self, topics: list[str] | None) -> Iterator[_Triple]:
        """The fast path: mcap's own indexed, log-time-ordered reader, on its own handle,
        every chunk's CRC checked.  A damaged chunk ends the stream there (everything
        before it was yielded), recorded as :attr:`damage`."""
        count = 0
        with open(self.path, "rb") as f:
            try:
                for triple in SeekingReader(f, validate_crcs=True, record_size_limit=self.file_size
                                            ).iter_messages(topics=topics, log_time_order=True):
                    count += 1
                    yield triple
            except _DAMAGE_ERRORS as exc:
                self.damage = DamagedBagError(self.path, bytes_read=0, file_size=self.file_size,
                                              messages_read=count, cause=_cause(exc))
                self.notes.append(str(self.damage))
                self._report_truncation()

    def _iter_scanned(self, topics: list[str] | None) -> Iterator[_Triple]:
        """Sequential read of the records the scan found complete, merged by log time.

        Before taking in record i, every buffered message no later than the earliest start
        of records i.. is final and goes out; so a file written in time order holds only
        one chunk in memory, and any file comes out in exact (log time, file order) order.
        """
        scan = self._scan()
        if not scan.unit_starts:
            self._report_truncation()
            return
        wanted = None if topics is None else set(topics)
        channel_ok = None if wanted is None else {
            c.id for c in scan.channels.values() if c.topic in wanted}
        min_ahead = list(scan.unit_starts)
        for i in range(len(min_ahead) - 2, -1, -1):
            min_ahead[i] = min(min_ahead[i], min_ahead[i + 1])
        heap: list[tuple[int, int, int, Message]] = []
        unit = 0
        with open(self.path, "rb") as f:
            for record in StreamReader(f, emit_chunks=True,
                                       record_size_limit=self.file_size).records:
                if isinstance(record, Chunk):
                    messages = [r for r in breakup_chunk(record, validate_crc=True)
                                if isinstance(r, Message)]
                elif isinstance(record, Message):
                    messages = [record]
                else:
                    continue
                if not messages:
                    continue
                bound = min_ahead[unit]
                while heap and heap[0][0] <= bound:
                    yield self._triple(scan, heapq.heappop(heap)[3])
                for index, message in enumerate(messages):
                    if channel_ok is None or message.channel_id in channel_ok:
                        heapq.heappush(heap, (message.log_time, unit, index, message))
                unit += 1
                if unit == len(scan.unit_starts):
                    break  # the scan's snapshot ends here; never read into the cut again
        while heap:
            yield self._triple(scan, heapq.heappop(heap)[3])
        self._report_truncation()

    @staticmethod
    def _triple(scan: _Scan, message: Message) -> _Triple:
        channel = scan.channels[message.channel_id]
        return scan.schemas.get(channel.schema_id), channel, message

    def _report_truncation(self) -> None:
        error = self.truncation()
        if error is None:
            return
        if self.strict:
            raise error
        if not self._warned:
            self._warned = True
            log.warning("%s", error)

    def _scan(self) -> _Scan:
        """One sequential pass over the file (cached): definitions, counts, the cut."""
        if self._scan_result is not None:
            return self._scan_result
        scan = _Scan()
        with open(self.path, "rb") as f:
            records = StreamReader(f, emit_chunks=True, validate_crcs=True,
                                   record_size_limit=self.file_size).records
            try:
                for record in records:
                    self._scan_record(scan, record)
                    scan.good_end = f.tell()
            except _DAMAGE_ERRORS as exc:
                scan.truncated = True
                scan.damaged = isinstance(exc, CRCValidationError) or f.tell() < self.file_size
                scan.cause = _cause(exc)
        if scan.truncated and self._summary is None:
            self.notes.append(f"file ends before its footer at byte {scan.good_end} of "
                              f"{self.file_size} ({scan.cause}); read up to there")
        self._scan_result = scan
        return scan

    @staticmethod
    def _scan_record(scan: _Scan, record: object) -> None:
        if isinstance(record, (Schema, Channel)):
            scan.add_definition(record)
        elif isinstance(record, Chunk):
            start: int | None = None
            for inner in breakup_chunk(record, validate_crc=True):
                if isinstance(inner, Message):
                    scan.add_message(inner)
                    start = inner.log_time if start is None else min(start, inner.log_time)
                elif isinstance(inner, (Schema, Channel)):
                    scan.add_definition(inner)
            if start is not None:
                scan.unit_starts.append(start)
        elif isinstance(record, Message):
            scan.add_message(record)
            scan.unit_starts.append(record.log_time)
        elif isinstance(record, Metadata):
            scan.metadata.append(record)
        elif isinstance(record, Footer):
            pass  # the trailing magic is read next; a cut there is still a cut


def _cause(exc: BaseException) -> str:
    """One short line naming what a damaged or cut record raised."""
    text = str(exc).splitlines()[0] if str(exc) else ""
    return type(exc).__name__ + (f": {text[:100]}" if text else "")


def _resolve_bag_path(path: Path) -> Path:
    """A bag is a ``.mcap`` file or a rosbag2 directory holding exactly one."""
    if path.is_dir():
        found = sorted(path.glob("*.mcap"))
        if len(found) != 1:
            raise BagNotFoundError(path, f"directory holds {len(found)} .mcap files; "
                                         "pass the file itself")
        return found[0]
    if not path.exists():
        raise BagNotFoundError(path)
    return path


def open_bag(path: str | os.PathLike[str], *, strict: bool = False) -> BagReader:
    """Open and validate a bag; see :class:`BagReader` for ``strict``.

    Raises :class:`BagNotFoundError`, :class:`EmptyBagError`, :class:`NotMcapError`, or
    :class:`TruncatedBagError` when not even the header survived.
    """
    return BagReader(path, strict=strict)
