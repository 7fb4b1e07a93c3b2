"""The hand-written CDR codecs (ei_msgs_py.codecs) against rclpy's own serialization
and mcap_ros2's decoder, and the observation codec's bit-exactness against
Observation.row (what lockstep equivalence rests on)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ei_coordination.config import TrialConfig
from ei_msgs_py import codecs
from ei_msgs_py.codecs.msgdefs import message_definition
from ei_msgs_py.records import NO_METHOD, Command, ConflictEvent, Method
from ei_sim.world.runner import build

rclpy_serialization = pytest.importorskip("rclpy.serialization")
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402


def _mcap_decode(type_name: str, data: bytes):
    from mcap.records import Schema
    from mcap_ros2.decoder import DecoderFactory

    schema = Schema(id=1, name=type_name, encoding="ros2msg",
                    data=message_definition(type_name).encode())
    return DecoderFactory().decoder_for("cdr", schema)(data)


def _observations(n=5, ticks=40, seed=4):
    cfg = TrialConfig(robots=n, selector="ei", duration_s=ticks * 0.1).validate()
    world, sensors, ctrl, batch = build(cfg, seed)
    for _ in range(ticks):
        obs = sensors.observe(world)
        yield obs
        cmd, _ = ctrl.step(obs, batch)
        world.step(cmd)


def _same(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


FIELDS = ("robot_id", "pose", "velocity", "fuel", "carrying", "home", "puck_offset",
          "puck_mask", "robot_offset", "robot_velocity", "robot_signal", "robot_ids",
          "robot_mask")


def test_observation_round_trip_is_bit_exact_row():
    seen_contacts = 0
    for obs in _observations():
        msgs = codecs.encode_observations(obs)
        assert len(msgs) == obs.size
        for i, data in enumerate(msgs):
            got, final = codecs.decode_observation(data)
            want = obs.row(i)
            assert not final and got.tick == want.tick == obs.tick
            for f in FIELDS:
                assert _same(getattr(got, f), getattr(want, f)), (f, i, obs.tick)
            seen_contacts += got.robot_mask.size + got.puck_mask.size
            assert codecs.observation_tick(data) == obs.tick
    assert seen_contacts > 0  # the trial had robots and pucks in view


def test_observation_is_a_standard_float64multiarray():
    from std_msgs.msg import Float64MultiArray

    obs = next(iter(_observations(n=3, ticks=1)))
    data = codecs.encode_observations(obs, final=True)[1]
    msg = deserialize_message(data, Float64MultiArray)
    assert msg.layout.dim[0].label == codecs.OBSERVATION_LABEL
    assert msg.layout.dim[0].size == len(msg.data)
    assert msg.data[2] == 1.0 and msg.data[1] == codecs.FINAL_FLAG
    # rclpy's bytes decode with our reader too (its padding bytes are not zeroed)
    dims, off, values = codecs.decode_float64_array(serialize_message(msg))
    assert dims[0][0] == codecs.OBSERVATION_LABEL and off == 0
    assert values.tobytes() == np.asarray(msg.data).tobytes()
    assert codecs.decode_observation(data)[1] is True
    # rclpy's bytes of the same message (garbage in its padding) take the generic path
    theirs, final = codecs.decode_observation(serialize_message(msg))
    ours, _ = codecs.decode_observation(data)
    assert final and all(_same(getattr(theirs, f), getattr(ours, f)) for f in FIELDS)
    decoded = _mcap_decode("std_msgs/msg/Float64MultiArray", data)
    assert list(decoded.data) == list(msg.data)


def test_an_observation_names_its_fields():
    """issue 32 item 10: ``layout.dim[1]`` names the values a reader meets (the fixed
    fields one by one, then the blocks), so a bag in Foxglove explains itself; and a
    message of the old one-dimension layout (bags recorded before) decodes the same."""
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    obs = next(iter(_observations(n=3, ticks=1)))
    data = codecs.encode_observations(obs, token=12345)[0]
    msg = deserialize_message(data, Float64MultiArray)
    assert len(msg.layout.dim) == 2
    fixed, blocks = msg.layout.dim[1].label.split(";", 1)
    names = fixed.split(",")
    assert len(names) == msg.layout.dim[1].size == msg.layout.dim[1].stride == 15
    values = dict(zip(names, msg.data[:15]))
    want = obs.row(0)
    assert values["robot_id"] == 0 and values["tick"] == obs.tick
    assert (values["x"], values["y"], values["theta"]) == tuple(want.pose[0])
    assert values["fuel"] == want.fuel[0] and int(values["flags"]) >> 1 == 12345
    assert values["K"] == want.puck_mask.sum() and values["L"] == want.robot_mask.sum()
    assert blocks.split(";")[0] == "K*(puck_dx,puck_dy)" and blocks.endswith("L*robot_id")
    # the layout before dim[1]: one dimension, the same values
    old = Float64MultiArray(data=list(msg.data))
    old.layout.dim = [MultiArrayDimension(label=codecs.OBSERVATION_LABEL, size=len(msg.data),
                                          stride=len(msg.data))]
    got, _ = codecs.decode_observation(serialize_message(old))
    ours, _ = codecs.decode_observation(data)
    assert all(_same(getattr(got, f), getattr(ours, f)) for f in FIELDS)
    assert codecs.observation_token(serialize_message(old)) == 12345


def test_command_round_trip_and_twist_semantics():
    from geometry_msgs.msg import TwistStamped

    cmd = Command(v=np.array([0.25, -0.1]), w=np.array([-0.5, 0.7]),
                  grasp=np.array([True, False]), drop=np.array([False, True]),
                  signal=np.array([0.0, 0.35]), method=np.array([NO_METHOD, 1]))
    for row, frame in ((0, "robot_0/base_link"), (1, "robot_12/base_link")):
        stamp = 123_400_000_000 + row
        data = codecs.encode_command(cmd, row, stamp, frame)
        msg = deserialize_message(data, TwistStamped)
        assert msg.header.frame_id == frame
        assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == stamp
        assert msg.twist.linear.x == cmd.v[row] and msg.twist.angular.z == cmd.w[row]
        assert msg.twist.linear.y == 0.0
        got = codecs.decode_command(data)
        assert (got.stamp_ns, got.v, got.w, got.grasp, got.drop, got.signal, got.method) == (
            stamp, cmd.v[row], cmd.w[row], bool(cmd.grasp[row]), bool(cmd.drop[row]),
            cmd.signal[row], int(cmd.method[row]))
        assert codecs.decode_command(serialize_message(msg)) == got
        assert codecs.header_stamp_ns(data) == stamp
        m = _mcap_decode("geometry_msgs/msg/TwistStamped", data)
        assert m.twist.angular.y == float(cmd.method[row])


def _event(robot, index, method, q):
    return ConflictEvent(robot=robot, index=index, method=method, other=3, start_tick=10 + index,
                         active_end_tick=14 + index, next_start_tick=30 + index, fuel=1.25,
                         c=0.125, dt=0.1, ei=0.3 + index, reward=-(0.3 + index), q=q,
                         selector="ei")


def test_telemetry_round_trip():
    from std_msgs.msg import Float64MultiArray

    evs = [_event(2, 0, Method.REPEL, {"noise": -0.1, "aggression": 0.0, "repel": -0.4}),
           _event(2, 1, Method.NOISE, {}),
           _event(2, 2, Method.AGGRESSION, {"ccc": 1.5})]
    data = codecs.encode_telemetry(2, 77, evs, total=9, selector="ei", final=True, dropped=4)
    t = codecs.decode_telemetry(data)
    assert (t.robot, t.tick, t.final, t.total, t.selector) == (2, 77, True, 9, "ei")
    assert t.dropped == 4  # the robot's dropped observations ride in its final telemetry
    assert [e.to_json() for e in t.events] == [e.to_json() for e in evs]
    assert codecs.telemetry_tick(data) == 77
    msg = deserialize_message(data, Float64MultiArray)
    assert msg.layout.data_offset == codecs.FINAL_TELEMETRY_PREAMBLE
    assert msg.layout.dim[1].label.split(",")[:3] == ["robot", "index", "method"]
    empty = codecs.decode_telemetry(codecs.encode_telemetry(4, 5, [], total=0, selector="rnd"))
    assert empty.events == [] and not empty.final and empty.selector == "rnd"
    assert empty.dropped == 0
    assert _mcap_decode("std_msgs/msg/Float64MultiArray", data).layout.data_offset == 6
    plain = codecs.encode_telemetry(2, 77, evs, total=9, selector="ei")
    assert deserialize_message(plain, Float64MultiArray).layout.data_offset == 5


def test_pose_array_clock_string():
    from geometry_msgs.msg import PoseArray
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String

    xy = np.array([[1.0, 2.0], [3.5, 4.25], [0.5, 0.5]])
    yaw = np.array([0.0, math.pi / 2, -1.0])
    data = codecs.encode_pose_array(5_100_000_000, "world", xy, yaw, z=np.array([0, 1, 2]))
    msg = deserialize_message(data, PoseArray)
    assert msg.header.frame_id == "world" and len(msg.poses) == 3
    assert msg.header.stamp.sec == 5 and msg.header.stamp.nanosec == 100_000_000
    p = msg.poses[1]
    assert (p.position.x, p.position.y, p.position.z) == (3.5, 4.25, 1.0)
    assert math.isclose(2 * math.atan2(p.orientation.z, p.orientation.w), math.pi / 2)
    stamp, frame, arr = codecs.decode_pose_array(serialize_message(msg))
    assert stamp == 5_100_000_000 and frame == "world" and arr[2, 2] == 2.0
    assert len(_mcap_decode("geometry_msgs/msg/PoseArray", data).poses) == 3

    c = deserialize_message(codecs.encode_clock(7_300_000_000), Clock)
    assert (c.clock.sec, c.clock.nanosec) == (7, 300_000_000)
    assert codecs.decode_clock(serialize_message(c)) == 7_300_000_000
    s = codecs.encode_string('{"a": "é"}')
    assert deserialize_message(s, String).data == '{"a": "é"}'
    assert codecs.decode_string(s) == '{"a": "é"}'


def test_marker_array_decodes_in_rclpy_and_mcap():
    from visualization_msgs.msg import MarkerArray

    pos = np.array([[1.0, 1.0], [2.0, 3.0], [4.0, 1.5]])
    markers = (codecs.arena_markers(5.0, np.array([2.5, 2.5]), 0.6)
               + codecs.robot_markers(pos, np.array([0.0, 1.0, 2.0]), np.array([-1, 1, 2]),
                                      np.array([True, True, False]), 0.247,
                                      np.array([[0.5, 0.5], [1.0, 4.0]]),
                                      np.array([True, False]), 0.04))
    data = codecs.encode_marker_array(markers, 2_000_000_000, "world")
    msg = deserialize_message(data, MarkerArray)
    assert [m.ns for m in msg.markers] == ["arena", "home", "robots", "headings", "pucks"]
    robots = msg.markers[2]
    assert robots.type == codecs.SPHERE_LIST and len(robots.points) == 3
    assert robots.header.stamp.sec == 2 and robots.header.frame_id == "world"
    red = Method.AGGRESSION.rgba
    assert math.isclose(robots.colors[1].r, red[0], rel_tol=1e-6)
    assert robots.colors[2].r == pytest.approx(codecs.DEAD_COLOR[0])
    assert len(msg.markers[4].points) == 1 and msg.markers[1].type == codecs.CYLINDER
    # round trip through rclpy's serializer decodes back identically
    again = deserialize_message(serialize_message(msg), MarkerArray)
    assert again == msg
    decoded = _mcap_decode("visualization_msgs/msg/MarkerArray", data)
    assert decoded.markers[3].points[1].x == pytest.approx(1.0 + 0.247)


def test_bad_bytes_raise_codec_error():
    with pytest.raises(codecs.CodecError):
        codecs.decode_observation(codecs.encode_telemetry(0, 1, [], total=0, selector="ei"))
    with pytest.raises(codecs.CodecError):
        codecs.decode_telemetry(codecs.encode_float64_array(np.zeros(3)))
    with pytest.raises(codecs.CodecError):
        codecs.decode_command(b"\x00\x01\x00\x00\x00")
    with pytest.raises(codecs.CodecError):
        codecs.CdrReader(b"\x00\x00\x00\x00")


def test_the_topic_table_in_docs_is_the_one_topics_py_prints():
    from pathlib import Path

    from ei_msgs_py import topics

    doc = (Path(__file__).resolve().parents[1] / "docs" / "ros.md").read_text()
    assert topics.table_markdown() in doc
    names = {t.name for t in topics.run_topics(3)}
    assert topics.observation(2) in names and topics.RECORDER_READY not in names


def _twist(**fields: float) -> bytes:
    import struct

    from ei_msgs_py.records import Command

    data = bytearray(codecs.encode_command(Command.zeros(1), 0, 10 ** 8, "r"))
    rel = 12 + 2
    rel += (-rel) % 8
    order = ("vx", "vy", "grip", "signal", "method", "wz")
    values = list(struct.unpack_from("<6d", data, 4 + rel))
    for k, v in fields.items():
        values[order.index(k)] = v
    struct.pack_into("<6d", data, 4 + rel, *values)
    return bytes(data)


@pytest.mark.parametrize("fields", [dict(vx=float("nan")), dict(wz=float("-inf")), dict(vx=2e6),
                                    dict(method=float("nan")), dict(method=3.0), dict(method=0.5),
                                    dict(grip=4.0), dict(grip=float("nan")), dict(signal=1.5)])
def test_a_command_with_an_impossible_field_is_a_codec_error(fields):
    assert codecs.decode_command(_twist()).method == -1  # the unchanged message decodes
    with pytest.raises(codecs.CodecError):
        codecs.decode_command(_twist(**fields))


@pytest.mark.parametrize("head", [[float("nan")] + [0.0] * 14, [-1.0] + [0.0] * 14,
                                  [1.5] + [0.0] * 14, [1.0, 0, 0, -2, 0] + [0.0] * 10,
                                  [1.0, 0, 0, 1e300, 0] + [0.0] * 10])
def test_an_observation_with_an_impossible_head_is_a_codec_error(head):
    import struct

    obs = next(_observations(n=2, ticks=1))
    good = bytearray(codecs.encode_observations(obs, final=False, rows=[0])[0])
    assert codecs.decode_observation(bytes(good))[0].tick == obs.tick  # well formed
    # the values are the message's last doubles; the head is the first 15 of them
    total = (len(good) - codecs.OBS_DATA_OFFSET) // 8
    at = len(good) - 8 * total
    struct.pack_into("<5d", good, at, *head[:5])
    with pytest.raises(codecs.CodecError):
        codecs.decode_observation(bytes(good))


@pytest.mark.parametrize("where, bad", [
    ("method", -4e152), ("method", float("nan")), ("method", 3.0), ("method", 1.5),
    ("tick", float("inf")), ("tick", float("nan")), ("count", float("nan"))])
def test_telemetry_with_numbers_that_are_not_ids_is_a_codec_error(where, bad):
    """A stranger's telemetry whose ids, ticks or method code are not whole numbers (or
    name no method) is refused as malformed, never a ValueError out of the decoder (the
    1000-case fuzz run found one: a huge method code)."""
    import struct

    from ei_msgs_py.records import ConflictEvent, Method

    e = ConflictEvent(robot=1, index=0, method=Method.REPEL, other=0, start_tick=0,
                      active_end_tick=1, next_start_tick=99, fuel=0.0, c=0.0, dt=0.1, ei=0.5,
                      reward=-0.5)
    data = bytearray(codecs.encode_telemetry(1, 5, [e], total=1, selector="ei", token=3))
    value = {"method": 2.0, "tick": 5.0}.get(where)
    if where == "count":  # the preamble's event count (1.0; robot and total are 1.0 too)
        at = bytes(data).index(struct.pack("<d", 5.0)) + 8 * 3
    else:
        assert bytes(data).count(struct.pack("<d", value)) == 1
        at = bytes(data).index(struct.pack("<d", value))
    assert codecs.decode_telemetry(bytes(data)).events[0].method == Method.REPEL
    data[at:at + 8] = struct.pack("<d", bad)
    with pytest.raises(codecs.CodecError):
        codecs.decode_telemetry(bytes(data))
