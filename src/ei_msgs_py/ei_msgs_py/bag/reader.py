"""The bag reader: an intact bag through mcap's indexed reader, a cut one scanned record by
record up to the cut, CRCs verified either way (see :mod:`ei_msgs_py.bag`)."""

from __future__ import annotations

import heapq
import logging
import os
import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, Callable, NamedTuple

from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, Footer, Header, Message, Metadata, Schema
from mcap import stream_reader as _mcap_stream
from mcap.stream_reader import CRCValidationError, StreamReader, breakup_chunk
from mcap.summary import Summary
from mcap.well_known import Profile

from ei_msgs_py.bag.errors import (
    BagError,
    BagNotFoundError,
    Closes,
    DamagedBagError,
    EmptyBagError,
    MissingTopicsError,
    NotMcapError,
    TruncatedBagError,
)
from ei_msgs_py.bag.metadata import MCAP_MAGIC

log = logging.getLogger(__name__)

# What mcap raises when a record is cut short: EndOfFile / RecordLengthLimitExceeded /
# InvalidMagic (all McapError), struct.error when a fixed-size field is cut, and
# UnicodeDecodeError when a length-prefixed string is.
_FOOTER_RECORD_SIZE = 1 + 8 + 8 + 8 + 4  # opcode, length, summary start, offset, crc
#: what reading a cut or damaged record can raise (lengths, CRC, decompression, text)
_DAMAGE_ERRORS: tuple[type[BaseException], ...] = (
    McapError, struct.error, UnicodeDecodeError, CRCValidationError, ValueError, KeyError,
    IndexError, EOFError, OverflowError, MemoryError, RuntimeError)
# a zstd chunk whose bytes were damaged: the error of the decompressor mcap uses
# (zstandard's ZstdError, no subclass of the above), taken from mcap, which imports it
_ZSTD_ERROR = getattr(getattr(_mcap_stream, "zstandard", None), "ZstdError", None)
if isinstance(_ZSTD_ERROR, type) and issubclass(_ZSTD_ERROR, BaseException):
    _DAMAGE_ERRORS += (_ZSTD_ERROR,)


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


class BagReader(Closes):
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
    if not path.is_file():  # a FIFO, a device, a socket: refused before it is opened
        raise BagNotFoundError(path, "not a regular file")
    return path


def open_bag(path: str | os.PathLike[str], *, strict: bool = False) -> BagReader:
    """Open and validate a bag; see :class:`BagReader` for ``strict``.

    Raises :class:`BagNotFoundError`, :class:`EmptyBagError`, :class:`NotMcapError`, or
    :class:`TruncatedBagError` when not even the header survived.
    """
    return BagReader(path, strict=strict)
