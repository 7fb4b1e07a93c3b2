"""The project's own message layouts
-------------------------------------

**Observation** (``/robot_<i>/observation``, ``std_msgs/msg/Float64MultiArray``).
``layout.dim[0]``: label ``ei_observation.v1``, size = stride = number of values;
``layout.dim[1]``: label = the fields' names (:data:`OBS_FIELDS`, so that a reader who
meets the numbers in Foxglove or a bag meets their names too), size = stride = 15, the
fixed fields; ``layout.data_offset`` = 0.  ``data`` (all float64; integers are exact)::

    [0] tick       [1] flags (bit 0: final observation, the trial has ended;
                              the bits above: the run token, ``flags >> 1``)
    [2] robot id   [3] K = pucks seen   [4] L = robots seen
    [5:8]   pose x, y, theta          [8:11] velocity vx, vy, omega
    [11]    fuel gauge                [12]   carrying (0/1)
    [13:15] offset to the home centre dx, dy
    then K x (dx, dy)   offsets of the pucks seen, in puck index order
    then L x (dx, dy)   offsets of the robots seen, in robot index order
    then L x (vx, vy)   their velocities
    then L             their displayed signals
    then L             their robot ids

That is :meth:`Observation.row` of the simulator's batch, padding dropped, column
order kept; :func:`decode_observation` rebuilds exactly that batch of one.  Messages of one
dimension (the layout before ``dim[1]`` was added, in bags recorded before) decode the
same.

**Command** (``/robot_<i>/command``, ``geometry_msgs/msg/TwistStamped``).
``header.stamp`` = the sim time of the observation it answers (tick x dt: the
simulator matches replies by it); ``header.frame_id`` = ``robot_<i>/base_link``.
A unicycle uses ``twist.linear.x`` (forward speed, m/s) and ``twist.angular.z`` (turn
rate, rad/s), with the usual meaning, so any Twist consumer reads the motion
correctly.  The axes a planar unicycle cannot use carry the rest of the command:
``linear.y`` = the run token (0 when none), ``linear.z`` = gripper (bit 0: grasp, bit 1: drop), ``angular.x`` =
displayed signal (the aggression level, 0 = none), ``angular.y`` = coordination method
(-1 none, 0 noise, 1 aggression, 2 repel).  One message per robot per tick.

**Telemetry** (``/robot_<i>/telemetry``, ``std_msgs/msg/Float64MultiArray``): the
conflict events the robot closed at one tick.  ``layout.dim[0]``: label
``ei_telemetry.v1/<selector>``, size = number of events E, stride = E x C;
``layout.dim[1]``: label = the C column names joined by commas, size = stride = C;
``layout.data_offset`` = 5, the preamble ``[tick, flags (bit 0: final; above it the run token), robot id, E,
events published so far including these]``; then E rows of C values.  A robot's
**final** telemetry has ``data_offset`` = 6: its preamble adds the number of
observations the robot dropped during the trial (malformed, or not this run's), so that
the simulator counts them with its own (``/trial/diagnostics``); a decoder takes either.  The columns are
``robot, index, method, other, start_tick, active_end_tick, next_start_tick, fuel, c,
dt, ei, reward`` and one ``q.<name>`` per Q-value (NaN where an event has none).

**Poses** (``geometry_msgs/msg/PoseArray``, frame ``world``): robots in index order,
yaw as a quaternion about z.  Pucks in index order with ``position.z`` = puck state
(0 free, 1 carried, 2 delivered; a delivered puck lies where the world parks it).

**The run token.**  A launcher draws a random token below 2**51 for its run and gives it to
the simulator and every robot (parameter ``run_token``); each side puts it in what it
sends (observation and telemetry flags, a command's ``linear.y``) and drops, and counts,
what does not carry it.  So a stranger's well-formed message, or a message of another run
in the same domain, is never taken for this run's.  It is not security (anyone who reads
the topics learns the token; the Fast DDS build has no DDS-Security); it is what the
publisher GID would give, and the GID is not available here (rclpy's EventsExecutor, which
the graph spins on, fails on subscriptions that ask for message info).

"""


import math
import struct
from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

from ei_msgs_py.codecs.cdr import ENCAPSULATION, CodecError, _split_ns
from ei_msgs_py.codecs.standard import (
    _label_block,
    decode_float64_array,
    encode_float64_array,
)
from ei_msgs_py.records import Command, ConflictEvent, Method, Observation

OBSERVATION_LABEL = "ei_observation.v1"
TELEMETRY_LABEL = "ei_telemetry.v1"
OBS_HEAD = 15  # fixed fields before the variable blocks
#: ``layout.dim[1]``'s label: the fixed fields' names, then the variable blocks' (a count
#: times a group); the flags are bit 0 final, the bits above the run token
OBS_FIELDS = ("tick,flags,robot_id,K,L,x,y,theta,vx,vy,omega,fuel,carrying,home_dx,home_dy;"
              "K*(puck_dx,puck_dy);L*(robot_dx,robot_dy);L*(robot_vx,robot_vy);"
              "L*robot_signal;L*robot_id")
#: indices of the fixed fields of an observation's values (the layout above)
OBS_TICK, OBS_FLAGS, OBS_ROBOT_ID, OBS_K, OBS_L = 0, 1, 2, 3, 4
OBS_POSE, OBS_VELOCITY, OBS_FUEL, OBS_CARRYING, OBS_HOME = 5, 8, 11, 12, 13
TELEMETRY_PREAMBLE = 5
TIMEOUTS_COLUMN = "timeouts"  # the last column of the event table
#: the aligned EI's E_k (``aei``), before the timeouts, only in tables that have one
OTHER_EI_COLUMN = "other_ei"
#: a robot's final telemetry has one more preamble value: the observations it dropped
FINAL_TELEMETRY_PREAMBLE = 6
EVENT_COLUMNS = ("robot", "index", "method", "other", "start_tick", "active_end_tick",
                 "next_start_tick", "fuel", "c", "dt", "ei", "reward")
GRASP_BIT, DROP_BIT = 1, 2
#: what a bag's custom data says of the numbers a reader meets in it (``ei.fields.*``):
#: the command's axes, which a Twist cannot label, and the pucks' z
BAG_FIELDS = {
    "ei.fields.command": (
        "geometry_msgs/TwistStamped: twist.linear.x = forward speed asked for (m/s); "
        "twist.angular.z = turn rate asked for (rad/s), before the simulator clamps it to "
        "world.max_turn_rate (the motion made is the next observation's omega); "
        "twist.linear.y = the run token; twist.linear.z = gripper (bit 0 grasp, bit 1 drop); "
        "twist.angular.x = displayed signal (aggression level, 0 none); twist.angular.y = "
        "coordination method (-1 none, 0 noise, 1 aggression, 2 repel)"),
    "ei.fields.observation": "std_msgs/Float64MultiArray data: " + OBS_FIELDS,
    "ei.fields.pucks": "/world/pucks position.z = puck state (0 free, 1 carried, 2 delivered)",
}
FINAL_FLAG = 1
#: a run's token (``run_token``) is below this: it rides in the flags above bit 0 (an
#: integer-valued float64 stays exact below 2**53) and in a command's ``linear.y``
MAX_RUN_TOKEN = 2 ** 51


def _flags(final: bool, token: int) -> int:
    return (FINAL_FLAG if final else 0) | (int(token) << 1)


#: an observation's ``layout.dim[1]`` as bytes (label block, size, stride): the same in every message
_OBS_DIM1 = _label_block(OBS_FIELDS) + struct.pack("<II", OBS_HEAD, OBS_HEAD)


class _ObsPrefix:
    """Cached byte prefix of an observation message of n values (everything before data)."""

    def __init__(self) -> None:
        self._label = _label_block(OBSERVATION_LABEL)
        # after the encapsulation: dim count (4) + dim[0] (label block, size, stride)
        # + dim[1] (fixed) + data_offset (4) + data length (4), then padding to 8.
        head = 4 + len(self._label) + 8 + len(_OBS_DIM1) + 4 + 4
        self._pad = b"\x00" * ((-head) % 8)
        self._cache: dict[int, bytes] = {}

    def __call__(self, n: int) -> bytes:
        p = self._cache.get(n)
        if p is None:
            p = (ENCAPSULATION + struct.pack("<I", 2) + self._label + struct.pack("<II", n, n)
                 + _OBS_DIM1 + struct.pack("<II", 0, n) + self._pad)
            self._cache[n] = p
        return p


_obs_prefix = _ObsPrefix()


def encode_observations(obs: Observation, final: bool = False,
                        rows: Iterable[int] | None = None, token: int = 0) -> list[bytes]:
    """One observation message per robot of the batch (or of ``rows``), in batch order.

    Row i carries exactly :meth:`Observation.row(i) <Observation.row>`: the masked
    columns, in column (= simulator index) order.
    """
    n = obs.size
    idx = range(n) if rows is None else rows
    pk_n = obs.puck_mask.sum(axis=1)
    rk_n = obs.robot_mask.sum(axis=1)
    head = np.empty((n, OBS_HEAD))
    head[:, 0] = obs.tick
    head[:, 1] = _flags(final, token)
    head[:, 2] = obs.robot_id
    head[:, 3] = pk_n
    head[:, 4] = rk_n
    head[:, 5:8] = obs.pose
    head[:, 8:11] = obs.velocity
    head[:, 11] = obs.fuel
    head[:, 12] = obs.carrying
    head[:, 13:15] = obs.home
    # every robot's values in one flat array, robot after robot, each in the layout above:
    # the visible columns (row-major: per robot, in column order) scattered to their
    # places at once, then one bytes object cut into the messages
    size = OBS_HEAD + 2 * pk_n + 6 * rk_n
    start = np.cumsum(size) - size
    flat = np.empty(int(size.sum()))
    flat[start[:, None] + np.arange(OBS_HEAD)] = head
    pr, pc = np.nonzero(obs.puck_mask)
    if pr.size:
        q = np.arange(pr.size) - (np.cumsum(pk_n) - pk_n)[pr]  # rank among the robot's pucks
        at = start[pr] + OBS_HEAD + 2 * q
        flat[at], flat[at + 1] = obs.puck_offset[pr, pc, 0], obs.puck_offset[pr, pc, 1]
    rr, rc = np.nonzero(obs.robot_mask)
    if rr.size:
        q = np.arange(rr.size) - (np.cumsum(rk_n) - rk_n)[rr]
        l = rk_n[rr]
        at = start[rr] + OBS_HEAD + 2 * pk_n[rr] + 2 * q  # the robots' offsets
        flat[at], flat[at + 1] = obs.robot_offset[rr, rc, 0], obs.robot_offset[rr, rc, 1]
        at = at + 2 * l  # their velocities
        flat[at], flat[at + 1] = obs.robot_velocity[rr, rc, 0], obs.robot_velocity[rr, rc, 1]
        at = at - q + 2 * l  # their signals, then their ids
        flat[at] = obs.robot_signal[rr, rc]
        flat[at + l] = obs.robot_ids[rr, rc]
    data = flat.tobytes()
    start8, size_ = (8 * start).tolist(), size.tolist()
    return [_obs_prefix(size_[i]) + data[start8[i]:start8[i] + 8 * size_[i]] for i in idx]


_OBS_MAGIC = ENCAPSULATION + struct.pack("<I", 2) + _label_block(OBSERVATION_LABEL)
_OBS_TAIL = len(_OBS_MAGIC) + 8 + len(_OBS_DIM1)  # where data_offset is, in our encoder's layout
#: byte offset of data[0] in an observation from our encoder (magic, size, stride, dim[1],
#: data_offset, length)
OBS_DATA_OFFSET = _OBS_TAIL + 8
OBS_DATA_OFFSET += (-(OBS_DATA_OFFSET - 4)) % 8
_TRUE_ROWS: dict[int, np.ndarray] = {}


def _ones(k: int) -> np.ndarray:
    """A (1, k) all-true mask (a fresh copy of a cached one: callers may write to it)."""
    m = _TRUE_ROWS.get(k)
    if m is None:
        m = _TRUE_ROWS[k] = np.ones((1, k), dtype=bool)
    return m.copy()


def _obs_values(data: bytes) -> np.ndarray:
    if (data.startswith(_OBS_MAGIC) and len(data) >= OBS_DATA_OFFSET  # our own encoder's layout
            and data[_OBS_TAIL - len(_OBS_DIM1):_OBS_TAIL] == _OBS_DIM1):
        size, _ = struct.unpack_from("<II", data, len(_OBS_MAGIC))
        offset, n = struct.unpack_from("<II", data, _OBS_TAIL)
        if offset == 0 and size == n and len(data) == OBS_DATA_OFFSET + 8 * n:
            return np.frombuffer(data, dtype="<f8", count=n, offset=OBS_DATA_OFFSET)
    dims, _, values = decode_float64_array(data)  # any other valid encoding of it
    if not dims or dims[0][0] != OBSERVATION_LABEL:
        raise CodecError(f"not an {OBSERVATION_LABEL} message (dims {dims!r})")
    return values


def observation_token(data: bytes) -> int:
    """The run token an observation message carries (0 from a sender that sets none)."""
    flags = float(_obs_values(data)[OBS_FLAGS])
    return int(flags) >> 1 if 0.0 <= flags < 2.0 * MAX_RUN_TOKEN else -1


def observation_tick(data: bytes) -> int:
    """The tick of an observation message (cheap: reads one value)."""
    return int(_obs_values(data)[0])


def observation_values(data: bytes) -> tuple[np.ndarray, int, int]:
    """A robot's observation message -> (its values, a writable copy independent of the
    message buffer, in the layout above; K; L), every check of
    :func:`decode_observation` made, no array built: what a robot node hands to
    :meth:`ei_coordination.controller.Controller.step_values`."""
    d = _obs_values(data).copy()
    if d.size < OBS_HEAD:
        raise CodecError("observation too short")
    # the same checks as np.isfinite(d).all() and five array comparisons, at a third of
    # their cost on a robot's message (finite * 0 is 0; inf * 0 and nan * 0 are nan)
    with np.errstate(invalid="ignore"):
        spoiled = not math.isfinite(float(np.dot(d, np.zeros(d.size))))
    if spoiled:
        raise CodecError("observation holds a value that is not finite")
    if not all(0.0 <= v <= 2 ** 53 and v == math.floor(v) for v in d[:5].tolist()):
        raise CodecError("observation tick, flags, id or counts are not non-negative integers")
    k, l = int(d[3]), int(d[4])
    if d.size != OBS_HEAD + 2 * k + 6 * l:
        raise CodecError(f"observation of {d.size} values does not match K={k}, L={l}")
    return d, k, l


def values_flags(d: np.ndarray) -> tuple[int, bool]:
    """(the run token, the final flag) of checked observation values."""
    flags = int(d[OBS_FLAGS])
    return flags >> 1, bool(flags & FINAL_FLAG)


def decode_observation(data: bytes) -> tuple[Observation, bool]:
    """A robot's observation message -> (its batch of one, final flag).

    The arrays have the dtypes :meth:`Observation.row` gives (int64 ids, bool masks
    and carrying, float64 values), so the controller sees the identical batch.
    """
    d, k, l = observation_values(data)
    a = OBS_HEAD
    puck = d[a:a + 2 * k].reshape(1, k, 2)
    a += 2 * k
    roff = d[a:a + 2 * l].reshape(1, l, 2)
    a += 2 * l
    rvel = d[a:a + 2 * l].reshape(1, l, 2)
    a += 2 * l
    rsig = d[a:a + l].reshape(1, l)
    a += l
    rids = d[a:a + l].astype(np.int64).reshape(1, l)
    obs = Observation(
        tick=int(d[0]),
        robot_id=np.array([int(d[2])], dtype=np.int64),
        pose=d[5:8].reshape(1, 3),
        velocity=d[8:11].reshape(1, 3),
        fuel=d[11:12],
        carrying=np.array([d[12] != 0.0]),
        home=d[13:15].reshape(1, 2),
        puck_offset=puck,
        puck_mask=_ones(k),
        robot_offset=roff,
        robot_velocity=rvel,
        robot_signal=rsig,
        robot_ids=rids,
        robot_mask=_ones(l),
    )
    return obs, bool(int(d[1]) & FINAL_FLAG)


# ------------------------------------------------------------------ command

_TWIST = struct.Struct("<6d")


@dataclass(frozen=True)
class TwistCommand:
    """One robot's decoded command message."""

    stamp_ns: int
    v: float
    w: float
    grasp: bool
    drop: bool
    signal: float
    method: int
    token: int = 0  # the run token (linear.y)


def encode_command(cmd: Command, row: int, stamp_ns: int, frame_id: str, token: int = 0) -> bytes:
    """Row ``row`` of a Command batch as a ``geometry_msgs/msg/TwistStamped`` (``linear.y``
    carries the run's token)."""
    grip = (GRASP_BIT if cmd.grasp[row] else 0) | (DROP_BIT if cmd.drop[row] else 0)
    sec, nsec = _split_ns(stamp_ns)
    fid = frame_id.encode("utf-8") + b"\x00"
    rel = 12 + len(fid)  # stamp (8) + length (4) + chars, relative to the payload
    pad = b"\x00" * ((-rel) % 8)
    return (ENCAPSULATION + struct.pack("<iII", sec, nsec, len(fid)) + fid + pad
            + _TWIST.pack(float(cmd.v[row]), float(token), float(grip), float(cmd.signal[row]),
                          float(cmd.method[row]), float(cmd.w[row])))


def decode_command(data: bytes) -> TwistCommand:
    if len(data) < 16:
        raise CodecError("TwistStamped ends early")
    sec, nsec, n = struct.unpack_from("<iII", data, 4)
    rel = 12 + n
    rel += (-rel) % 8
    if 4 + rel + 48 > len(data):
        raise CodecError("TwistStamped ends early")
    vx, vy, grip, signal, method, wz = _TWIST.unpack_from(data, 4 + rel)
    # every field checked: a stranger's NaN or out-of-range value is a CodecError (the
    # receiver drops and counts it), never a crash or a poisoned world
    if not (math.isfinite(vx) and math.isfinite(wz) and abs(vx) <= MAX_COMMAND
            and abs(wz) <= MAX_COMMAND):
        raise CodecError("TwistStamped: linear.x / angular.z not finite or out of range")
    if grip not in (0.0, 1.0, 2.0, 3.0):
        raise CodecError("TwistStamped: linear.z (gripper) is not 0-3")
    if not 0.0 <= signal <= 1.0:
        raise CodecError("TwistStamped: angular.x (signal) is not in [0, 1]")
    if not (-1.0 <= method < len(Method) and method == math.floor(method)):  # NO_METHOD or one
        raise CodecError("TwistStamped: angular.y (method) is not a method")
    if sec < 0:
        raise CodecError("TwistStamped: negative stamp")
    if not (0.0 <= vy < MAX_RUN_TOKEN and vy == math.floor(vy)):
        raise CodecError("TwistStamped: linear.y (the run token) is not a token")
    g = int(grip)
    return TwistCommand(sec * 1_000_000_000 + nsec, vx, wz, bool(g & GRASP_BIT),
                        bool(g & DROP_BIT), signal, int(method), int(vy))


#: commands beyond this are refused (m/s, rad/s): far past any robot, short of overflow
MAX_COMMAND = 1e6


# ---------------------------------------------------------------- telemetry


@dataclass
class Telemetry:
    """One decoded telemetry message."""

    robot: int
    tick: int
    final: bool
    total: int  # events this robot has published so far, these included
    selector: str
    events: list[ConflictEvent]
    token: int = 0  # the run token (the flags above bit 0)
    dropped: int = 0  # final telemetry: the observations the robot dropped


def encode_telemetry(robot: int, tick: int, events: Sequence[ConflictEvent], *, total: int,
                     selector: str, final: bool = False, token: int = 0,
                     dropped: int = 0) -> bytes:
    """One telemetry message; a ``final`` one also carries ``dropped`` (the robot's
    count of observations it dropped)."""
    qkeys: list[str] = []
    for e in events:
        for k in e.q:
            if k not in qkeys:
                qkeys.append(k)
    aligned = any(e.other_ei is not None for e in events)
    columns = (list(EVENT_COLUMNS) + [f"q.{k}" for k in qkeys]
               + ([OTHER_EI_COLUMN] if aligned else []) + [TIMEOUTS_COLUMN])
    c = len(columns)
    rows = np.full((len(events), c), np.nan)
    for j, e in enumerate(events):
        rows[j, :12] = (e.robot, e.index, int(e.method), e.other, e.start_tick,
                        e.active_end_tick, e.next_start_tick, e.fuel, e.c, e.dt, e.ei,
                        e.reward)
        for m, k in enumerate(qkeys):
            if k in e.q:
                rows[j, 12 + m] = e.q[k]
        if aligned and e.other_ei is not None:
            rows[j, c - 2] = e.other_ei
        rows[j, c - 1] = e.timeouts
    pre = [tick, _flags(final, token), robot, len(events), total] + ([dropped] if final else [])
    dims = [(f"{TELEMETRY_LABEL}/{selector}", len(events), len(events) * c),
            (",".join(columns), c, c)]
    return encode_float64_array(np.concatenate([np.array(pre, dtype=float), rows.ravel()]), dims,
                                data_offset=len(pre))


def _telemetry_parts(data: bytes):
    dims, offset, values = decode_float64_array(data)
    if len(dims) != 2 or not dims[0][0].startswith(TELEMETRY_LABEL + "/"):
        raise CodecError(f"not an {TELEMETRY_LABEL} message (dims {dims!r})")
    if offset not in (TELEMETRY_PREAMBLE, FINAL_TELEMETRY_PREAMBLE) or values.size < offset:
        raise CodecError("telemetry preamble missing")
    whole = [0, 2, 3, 4] + ([5] if offset == FINAL_TELEMETRY_PREAMBLE else [])
    if not _whole_numbers(values[whole]) or (offset == FINAL_TELEMETRY_PREAMBLE and values[5] < 0):
        raise CodecError("telemetry preamble: tick, robot, count, total or dropped is not a "
                         "whole number")
    return dims, offset, values


_MAX_WHOLE = float(2 ** 53)  # whole numbers a float64 holds exactly


def _whole_numbers(x: np.ndarray) -> bool:
    """Every value finite, whole and within +-2^53 (so ``int()`` of it is exact)."""
    return bool(np.all(np.isfinite(x)) and np.all(np.abs(x) <= _MAX_WHOLE)
                and np.all(x == np.floor(x)))


def telemetry_tick(data: bytes) -> int:
    return int(_telemetry_parts(data)[2][0])


def decode_telemetry(data: bytes) -> Telemetry:
    dims, offset, values = _telemetry_parts(data)
    selector = dims[0][0][len(TELEMETRY_LABEL) + 1:]
    columns = dims[1][0].split(",")
    c = len(columns)
    n = int(values[3])
    if values.size != offset + n * c or columns[:12] != list(EVENT_COLUMNS):
        raise CodecError("telemetry table does not match its layout")
    rows = values[offset:].reshape(n, c)
    if not _whole_numbers(rows[:, :7]) or np.any((rows[:, 2] < 0) | (rows[:, 2] >= len(Method))):
        raise CodecError("telemetry event: an id, tick or method is not one")
    qcols = [(j, name[2:]) for j, name in enumerate(columns) if name.startswith("q.")]
    # the count of timeouts: a column bags from before 2026-12-20 do not have (0 there)
    tcol = columns.index(TIMEOUTS_COLUMN) if TIMEOUTS_COLUMN in columns else -1
    if tcol >= 0 and (not _whole_numbers(rows[:, tcol]) or np.any(rows[:, tcol] < 0)):
        raise CodecError("telemetry event: a count of timeouts is not one")
    ocol = columns.index(OTHER_EI_COLUMN) if OTHER_EI_COLUMN in columns else -1
    if ocol >= 0:
        given = rows[:, ocol][~np.isnan(rows[:, ocol])]
        if not (np.all(np.isfinite(given)) and np.all(given >= 0.0)):
            raise CodecError("telemetry event: an other_ei is not a finite EI >= 0")
    events = []
    for r in rows:
        q = {k: float(r[j]) for j, k in qcols if not math.isnan(r[j])}
        other_ei = float(r[ocol]) if ocol >= 0 and not math.isnan(r[ocol]) else None
        events.append(ConflictEvent(
            robot=int(r[0]), index=int(r[1]), method=Method(int(r[2])), other=int(r[3]),
            start_tick=int(r[4]), active_end_tick=int(r[5]), next_start_tick=int(r[6]),
            fuel=float(r[7]), c=float(r[8]), dt=float(r[9]), ei=float(r[10]),
            reward=float(r[11]), q=q, selector=selector,
            timeouts=int(r[tcol]) if tcol >= 0 else 0, other_ei=other_ei))
    flags = float(values[1])
    if not (0.0 <= flags < 2.0 * MAX_RUN_TOKEN and flags == math.floor(flags)):
        raise CodecError("telemetry flags are not flags")
    final = bool(int(flags) & FINAL_FLAG)
    if offset == FINAL_TELEMETRY_PREAMBLE and not final:
        raise CodecError("telemetry: a drop count in a message that is not final")
    return Telemetry(robot=int(values[2]), tick=int(values[0]), final=final,
                     total=int(values[4]), selector=selector, events=events,
                     token=int(flags) >> 1,
                     dropped=int(values[5]) if offset == FINAL_TELEMETRY_PREAMBLE else 0)


