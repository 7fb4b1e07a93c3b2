"""The standard messages of a run: Clock, String, Float64MultiArray, PoseArray and
MarkerArray (the arena and the robots coloured by method).

Hand-written CDR except :func:`encode_string` (the generated ``std_msgs/msg/String`` and
``rclpy.serialization``, imported when it is called): docs/codecs.md has the measurement
(``scripts/bench_codecs.py``) and the reasons, message by message.  The decoders stay
hand-written whatever the encoder: the report reads clock, poses, telemetry and the
summary string with no ROS runtime (rclpy, the message packages and mcap_ros2 blocked in
``tests/test_report.py``).
"""


import struct
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ei_msgs_py.codecs.cdr import (
    ENCAPSULATION,
    Cdr,
    CdrReader,
    _split_ns,
    header_stamp_ns,
)
from ei_msgs_py import palette
from ei_msgs_py.records import Method

# ------------------------------------------------------- std_msgs & friends


def encode_clock(stamp_ns: int) -> bytes:
    """``rosgraph_msgs/msg/Clock``."""
    sec, nsec = _split_ns(stamp_ns)
    return ENCAPSULATION + struct.pack("<iI", sec, nsec)


def decode_clock(data: bytes) -> int:
    return header_stamp_ns(data)


def encode_string(text: str) -> bytes:
    """``std_msgs/msg/String``, by the generated class and rclpy's serializer.

    The one encoder here that is not hand-written (docs/codecs.md): a String is sent
    once or twice per run (the summary, the recorder's "ready"), so the 3.5x of the
    hand-written CDR (0.8 vs 2.9 us) buys nothing, and a String has no padding, so
    rclpy's bytes are exactly the hand-written ones.  Imported lazily: only the nodes
    (and test bags) encode one, and this module must import without rclpy.
    """
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    return serialize_message(String(data=text))


def decode_string(data: bytes) -> str:
    """The text of a ``std_msgs/msg/String`` (hand-written: the report reads the summary
    message with no ROS runtime)."""
    return CdrReader(data).string()


def _label_block(label: str) -> bytes:
    """The CDR of one MultiArrayDimension's label (alignment-neutral from offset 4k)."""
    c = Cdr()
    c.string(label)
    c.align(4)
    return bytes(c.buf[4:])


def encode_float64_array(values: np.ndarray, dims: Sequence[tuple[str, int, int]] = (),
                         data_offset: int = 0) -> bytes:
    """``std_msgs/msg/Float64MultiArray`` with the given (label, size, stride) dims."""
    c = Cdr()
    c.u32(len(dims))
    for label, size, stride in dims:
        c.string(label)
        c.u32(size)
        c.u32(stride)
    c.u32(data_offset)
    values = np.asarray(values, dtype=np.float64)
    c.u32(values.size)
    c.f64_array(values)
    return c.bytes()


def decode_float64_array(data: bytes) -> tuple[list[tuple[str, int, int]], int, np.ndarray]:
    """(dims, data_offset, data) of a ``Float64MultiArray``; data is a read-only view."""
    r = CdrReader(data)
    dims = []
    for _ in range(r.u32()):
        label = r.string()
        dims.append((label, r.u32(), r.u32()))
    offset = r.u32()
    n = r.u32()
    return dims, offset, r.f64_array(n)


# ----------------------------------------------------------- poses, markers


def encode_pose_array(stamp_ns: int, frame_id: str, xy: np.ndarray, yaw: np.ndarray | None = None,
                      z: np.ndarray | None = None) -> bytes:
    """``geometry_msgs/msg/PoseArray``: positions (x, y, z), yaw about z."""
    n = xy.shape[0]
    poses = np.zeros((n, 7))
    poses[:, 0:2] = xy
    if z is not None:
        poses[:, 2] = z
    if yaw is None:
        poses[:, 6] = 1.0
    else:
        poses[:, 5] = np.sin(yaw / 2)
        poses[:, 6] = np.cos(yaw / 2)
    c = Cdr()
    c.header(stamp_ns, frame_id)
    c.u32(n)
    c.f64_array(poses)
    return c.bytes()


def decode_pose_array(data: bytes) -> tuple[int, str, np.ndarray]:
    """(stamp ns, frame id, (n, 7) array of x, y, z, qx, qy, qz, qw)."""
    r = CdrReader(data)
    stamp = r.time_ns()
    frame = r.string()
    n = r.u32()
    return stamp, frame, r.f64_array(7 * n).reshape(n, 7)


# Marker type / action constants (visualization_msgs/msg/Marker)
LINE_STRIP, LINE_LIST, SPHERE_LIST, CYLINDER = 4, 5, 7, 3
ADD = 0

# method -> RGBA, used for robots in the MarkerArray (documented in docs/ros.md); a
# method's colour is its ``Method.rgba``, so a plugin's method has its own
FORAGING_RGBA = palette.FORAGING_RGBA  # foraging (no method): blue (ei_msgs_py.palette)


def method_rgba(code: int) -> tuple[float, float, float, float]:
    """The marker colour of a robot whose ``Command.method`` is ``code``."""
    try:
        return Method(code).rgba
    except ValueError:
        return FORAGING_RGBA


DEAD_COLOR = palette.DEAD_RGBA


@dataclass
class Marker:
    """The subset of ``visualization_msgs/msg/Marker`` the arena display uses."""

    ns: str
    id: int
    type: int
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    color: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    points: np.ndarray | None = None  # (n, 3)
    colors: np.ndarray | None = None  # (n, 4)
    text: str = ""


def _encode_marker(c: Cdr, m: Marker, stamp_ns: int, frame_id: str) -> None:
    c.header(stamp_ns, frame_id)
    c.string(m.ns)
    c.i32(m.id)
    c.i32(m.type)
    c.i32(ADD)
    c.f64(*m.position, 0.0, 0.0, 0.0, 1.0)  # pose: position, identity orientation
    c.f64(*m.scale)
    c.f32(*m.color)
    c.i32(0)  # lifetime: 0 = forever (replaced by the next array with the same ns/id)
    c.u32(0)
    c.boolean(False)  # frame_locked
    pts = np.zeros((0, 3)) if m.points is None else m.points
    c.u32(len(pts))
    if len(pts):
        c.f64_array(pts)
    cols = np.zeros((0, 4)) if m.colors is None else m.colors
    c.u32(len(cols))
    if len(cols):
        c.align(4)
        c.buf += np.ascontiguousarray(cols, dtype="<f4").tobytes()
    c.string("")  # texture_resource
    c.header(0, "")  # texture: sensor_msgs/CompressedImage header, format, data
    c.string("")
    c.u32(0)
    c.u32(0)  # uv_coordinates
    c.string(m.text)
    c.string("")  # mesh_resource
    c.string("")  # mesh_file.filename
    c.u32(0)  # mesh_file.data
    c.boolean(False)  # mesh_use_embedded_materials


def encode_marker_array(markers: Sequence[Marker], stamp_ns: int, frame_id: str) -> bytes:
    """``visualization_msgs/msg/MarkerArray``."""
    c = Cdr()
    c.u32(len(markers))
    for m in markers:
        _encode_marker(c, m, stamp_ns, frame_id)
    return c.bytes()


def arena_markers(arena_size: float, home: np.ndarray, home_radius: float) -> list[Marker]:
    """The static part of the display: the walls and the home regions (``home``: one
    point (2,) or several (H, 2); marker ids 0 .. H-1 of namespace ``home``)."""
    s = arena_size
    walls = np.array([[0, 0, 0], [s, 0, 0], [s, s, 0], [0, s, 0], [0, 0, 0]], dtype=float)
    homes = np.asarray(home, dtype=float).reshape(-1, 2)
    return [Marker("arena", 0, LINE_STRIP, scale=(0.05, 0.0, 0.0), color=(0.5, 0.5, 0.5, 1.0),
                   points=walls)] + [
        Marker("home", k, CYLINDER, position=(float(h[0]), float(h[1]), 0.0),
               scale=(2 * home_radius, 2 * home_radius, 0.01), color=palette.HOME_RGBA)
        for k, h in enumerate(homes)]


def robot_markers(pos: np.ndarray, theta: np.ndarray, method: np.ndarray, alive: np.ndarray,
                  radius: float, puck_pos: np.ndarray, puck_visible: np.ndarray,
                  puck_radius: float) -> list[Marker]:
    """Robots (spheres coloured by their current method, dead ones dark grey), their
    headings (a line from the centre to the front), and the pucks not yet delivered."""
    n = pos.shape[0]
    pts = np.zeros((n, 3))
    pts[:, :2] = pos
    cols = np.array([method_rgba(int(m)) for m in method]).reshape(n, 4)
    if n:
        cols[~alive] = DEAD_COLOR
    nose = np.zeros((2 * n, 3))
    nose[0::2, :2] = pos
    nose[1::2, 0] = pos[:, 0] + radius * np.cos(theta)
    nose[1::2, 1] = pos[:, 1] + radius * np.sin(theta)
    pp = np.zeros((int(puck_visible.sum()), 3))
    pp[:, :2] = puck_pos[puck_visible]
    return [
        Marker("robots", 0, SPHERE_LIST, scale=(2 * radius,) * 3, points=pts,
               colors=cols.reshape(n, 4)),
        Marker("headings", 0, LINE_LIST, scale=(0.03, 0.0, 0.0), color=(0.0, 0.0, 0.0, 1.0),
               points=nose),
        Marker("pucks", 0, SPHERE_LIST, scale=(2 * puck_radius,) * 3,
               color=palette.PUCK_RGBA, points=pp),
    ]
