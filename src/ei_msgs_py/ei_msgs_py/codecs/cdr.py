"""CDR primitives: the XCDR1 little-endian writer and reader, sim-time stamps, and the
header stamp of any stamped message read without decoding the rest."""


import struct

import numpy as np

ENCAPSULATION = b"\x00\x01\x00\x00"  # XCDR1 (PLAIN_CDR), little endian


class CodecError(ValueError):
    """Bytes that are not the message layout they claim to be."""


# --------------------------------------------------------------------- time


def dt_ns(dt: float) -> int:
    """The control period in integer nanoseconds (stamps are exact multiples of it)."""
    return int(round(dt * 1e9))


def tick_to_ns(tick: int, period_ns: int) -> int:
    return int(tick) * period_ns


def stamp_to_tick(stamp_ns: int, period_ns: int) -> int:
    return int(round(stamp_ns / period_ns))


def _split_ns(ns: int) -> tuple[int, int]:
    return ns // 1_000_000_000, ns % 1_000_000_000


# ---------------------------------------------------------------- CDR basics


class Cdr:
    """A minimal XCDR1 little-endian writer (what the encoders below are made of)."""

    __slots__ = ("buf",)

    def __init__(self) -> None:
        self.buf = bytearray(ENCAPSULATION)

    def align(self, n: int) -> None:
        pad = (-(len(self.buf) - 4)) % n
        if pad:
            self.buf += b"\x00" * pad

    def u8(self, v: int) -> None:
        self.buf.append(v & 0xFF)

    def boolean(self, v: bool) -> None:
        self.buf.append(1 if v else 0)

    def i32(self, v: int) -> None:
        self.align(4)
        self.buf += struct.pack("<i", v)

    def u32(self, v: int) -> None:
        self.align(4)
        self.buf += struct.pack("<I", v)

    def f32(self, *vs: float) -> None:
        self.align(4)
        self.buf += struct.pack(f"<{len(vs)}f", *vs)

    def f64(self, *vs: float) -> None:
        self.align(8)
        self.buf += struct.pack(f"<{len(vs)}d", *vs)

    def f64_array(self, a: np.ndarray) -> None:
        """Contiguous float64 values (the caller wrote any sequence length first)."""
        self.align(8)
        self.buf += np.ascontiguousarray(a, dtype="<f8").tobytes()

    def string(self, s: str) -> None:
        b = s.encode("utf-8")
        self.u32(len(b) + 1)
        self.buf += b + b"\x00"

    def time(self, ns: int) -> None:
        sec, nsec = _split_ns(ns)
        self.i32(sec)
        self.u32(nsec)

    def header(self, stamp_ns: int, frame_id: str) -> None:
        self.time(stamp_ns)
        self.string(frame_id)

    def bytes(self) -> bytes:
        return bytes(self.buf)


class CdrReader:
    """The matching reader (offsets relative to the encapsulation header)."""

    __slots__ = ("data", "pos")

    def __init__(self, data: bytes):
        if len(data) < 4 or data[1] != 0x01:
            raise CodecError("not little-endian XCDR1 data (encapsulation header "
                             f"{bytes(data[:4])!r})")
        self.data = data
        self.pos = 4

    def align(self, n: int) -> None:
        self.pos += (-(self.pos - 4)) % n

    def _unpack(self, fmt: str, size: int, align: int):
        self.align(align)
        if self.pos + size > len(self.data):
            raise CodecError("message ends early")
        v = struct.unpack_from(fmt, self.data, self.pos)
        self.pos += size
        return v

    def u8(self) -> int:
        return self._unpack("<B", 1, 1)[0]

    def i32(self) -> int:
        return self._unpack("<i", 4, 4)[0]

    def u32(self) -> int:
        return self._unpack("<I", 4, 4)[0]

    def f32(self, n: int = 1):
        v = self._unpack(f"<{n}f", 4 * n, 4)
        return v[0] if n == 1 else v

    def f64(self, n: int = 1):
        v = self._unpack(f"<{n}d", 8 * n, 8)
        return v[0] if n == 1 else v

    def f64_array(self, n: int) -> np.ndarray:
        self.align(8)
        end = self.pos + 8 * n
        if end > len(self.data):
            raise CodecError("float64 sequence ends early")
        a = np.frombuffer(self.data, dtype="<f8", count=n, offset=self.pos)
        self.pos = end
        return a

    def string(self) -> str:
        n = self.u32()
        if n == 0 or self.pos + n > len(self.data):
            raise CodecError("bad string length")
        try:
            s = bytes(self.data[self.pos:self.pos + n - 1]).decode("utf-8")
        except UnicodeDecodeError:
            raise CodecError("a string is not UTF-8") from None
        self.pos += n
        return s

    def time_ns(self) -> int:
        sec = self.i32()
        nsec = self.u32()
        return sec * 1_000_000_000 + nsec


def header_stamp_ns(data: bytes) -> int:
    """The stamp of a message whose first field is a Header or a Time (Clock too)."""
    if len(data) < 12:
        raise CodecError("message too short for a stamp")
    sec, nsec = struct.unpack_from("<iI", data, 4)
    return sec * 1_000_000_000 + nsec


def marker_array_stamp_ns(data: bytes) -> int | None:
    """The stamp of a MarkerArray's first marker (None for an empty array)."""
    if len(data) < 16 or struct.unpack_from("<I", data, 4)[0] == 0:
        return None
    sec, nsec = struct.unpack_from("<iI", data, 8)
    return sec * 1_000_000_000 + nsec


