"""Errors of the bag I/O library (:mod:`ei_msgs_py.bag`).

Why a hierarchy: callers (the report CLI, replay, tests) catch :class:`BagError` to turn
any bag problem into one clear line for the user, and catch the specific classes to act
on them (e.g. accept a :class:`TruncatedBagError` from a recorder that was killed).
Each message names the file and says what was expected, in one line.  Where a standard
exception fits as well, the class derives from it too (a missing bag is also a
``FileNotFoundError``, an unknown topic also a ``KeyError``).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

__all__ = [
    "BagError",
    "BagNotFoundError",
    "EmptyBagError",
    "MissingTopicsError",
    "NotMcapError",
    "TruncatedBagError",
    "UnknownTopicError",
]


class BagError(Exception):
    """Base class: something is wrong with a bag file or with how it is used."""


class BagNotFoundError(BagError, FileNotFoundError):
    """The bag path does not exist (or is a directory without exactly one .mcap)."""

    def __init__(self, path: str | Path, detail: str = "no such file or directory"):
        self.path = Path(path)
        super().__init__(f"bag not found: {self.path}: {detail}")

    def __str__(self) -> str:  # FileNotFoundError's own __str__ expects errno args
        return str(self.args[0])


class EmptyBagError(BagError):
    """The file has zero bytes: the writer died before writing even the MCAP header."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        super().__init__(f"bag file is empty (0 bytes): {self.path}; the recorder "
                         "probably stopped before writing anything")


class NotMcapError(BagError):
    """The file does not start with the MCAP magic bytes."""

    def __init__(self, path: str | Path, first_bytes: bytes, hint: str = ""):
        self.path = Path(path)
        self.first_bytes = first_bytes
        extra = f" ({hint})" if hint else ""
        super().__init__(f"not an MCAP file: {self.path}: starts with "
                         f"{first_bytes[:8]!r}, expected b'\\x89MCAP0\\r\\n'{extra}")


class TruncatedBagError(BagError):
    """The bag ends before its footer: cut mid-record, as a killed recorder leaves it.

    Carries how far reading got: ``bytes_read`` is the offset just past the last complete
    record, ``file_size`` the size on disk, ``messages_read`` the messages recovered.
    """

    def __init__(self, path: str | Path, *, bytes_read: int, file_size: int,
                 messages_read: int):
        self.path = Path(path)
        self.bytes_read = bytes_read
        self.file_size = file_size
        self.messages_read = messages_read
        super().__init__(
            f"bag is truncated: {self.path}: no footer; {messages_read} messages in "
            f"complete records up to byte {bytes_read} of {file_size} "
            f"({file_size - bytes_read} trailing bytes unreadable)")


class DamagedBagError(TruncatedBagError):
    """A record of the bag fails its CRC or cannot be decoded (flipped bytes, a bad copy):
    reading stops there, as at a cut, and everything before it is still read."""

    def __init__(self, path: str | Path, *, bytes_read: int, file_size: int,
                 messages_read: int, cause: str):
        super().__init__(path, bytes_read=bytes_read, file_size=file_size,
                         messages_read=messages_read)
        self.cause = cause
        self.args = (f"bag is damaged: {self.path}: {cause[:120]}; {messages_read} messages "
                     f"read before the damage",)

    def __str__(self) -> str:
        return self.args[0]


class MissingTopicsError(BagError):
    """Topics were asked for that the bag does not contain."""

    def __init__(self, path: str | Path, missing: Iterable[str], available: Iterable[str]):
        self.path = Path(path)
        self.missing = sorted(missing)
        self.available = sorted(available)
        super().__init__(f"topics not in bag {self.path}: {', '.join(self.missing)}; "
                         f"available: {', '.join(self.available) or '(none)'}")


class UnknownTopicError(BagError, KeyError):
    """A message was written to a topic that was never added to the writer."""

    def __init__(self, topic: str, known: Iterable[str]):
        self.topic = topic
        super().__init__(f"topic {topic!r} was not added to this bag writer "
                         f"(call add_topic first); known: {', '.join(sorted(known)) or '(none)'}")

    def __str__(self) -> str:  # KeyError would repr() the message
        return str(self.args[0])


class Closes:
    """A ``with`` block over the object ends with its ``close()`` (the reader and the
    writer: a writer always finishes its file, even when the body raised)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()
