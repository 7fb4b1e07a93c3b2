"""Round trips, damaged input and the crash-loss bound of the bag library.

Messages are serialized with rclpy (imported here only: the library never imports it)
and every bag is read back twice, with our reader and with mcap's own reader plus the
``mcap_ros2`` decoder, so that a bug shared by our writer and reader cannot hide.
"""

from __future__ import annotations

import os
import signal
import struct
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from mcap.writer import Writer as McapWriter
from mcap_ros2.decoder import DecoderFactory

from ei_msgs_py.codecs import msgdefs
from ei_msgs_py.bag import (
    CUSTOM_DATA_RECORD,
    BagWriter,
    QosProfile,
    offered_qos_profiles_yaml,
    open_bag,
    qos_profiles_yaml,
)
from ei_msgs_py.bag.errors import (
    BagError,
    BagNotFoundError,
    EmptyBagError,
    MissingTopicsError,
    NotMcapError,
    TruncatedBagError,
    UnknownTopicError,
)
from ei_msgs_py.codecs.msgdefs import DEFINITION_SEPARATOR, message_definition, type_hash

SHARE = Path(sys.prefix) / "share"
MS = 1_000_000
S = 1_000_000_000


# ------------------------------------------------------------------------ helpers


def cdr_string(text: str) -> bytes:
    """std_msgs/String in CDR, by hand: lets subprocesses write real data without rclpy."""
    raw = text.encode() + b"\0"
    return b"\x00\x01\x00\x00" + struct.pack("<I", len(raw)) + raw


def write_string_bag(path: Path, n: int, step_ns: int, **writer_kwargs) -> list[int]:
    """n std_msgs/String messages on /chatter, one every step_ns; returns log times."""
    times = [i * step_ns for i in range(n)]
    with BagWriter(path, **writer_kwargs) as bag:
        bag.add_topic("/chatter", "std_msgs/msg/String", qos_profiles_yaml())
        for i, t in enumerate(times):
            bag.write("/chatter", cdr_string(f"msg {i}"), t)
    return times


def chunk_indexes(path: Path):
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    return sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)


def msg_text(type_name: str) -> str:
    pkg, _, name = type_name.split("/")
    return (SHARE / pkg / "msg" / f"{name}.msg").read_text()


# ------------------------------------------------------------------ message defs


def test_pose_array_definition_is_rosbag2_concatenation() -> None:
    text = message_definition("geometry_msgs/msg/PoseArray")
    for line in ("MSG: geometry_msgs/Pose", "MSG: std_msgs/Header",
                 "MSG: builtin_interfaces/Time", "=" * 80):
        assert line in text.splitlines()
    # rosbag2's order: root text, then dependencies depth first in sorted name order
    sep = f"\n{DEFINITION_SEPARATOR}\nMSG: "
    expected = (msg_text("geometry_msgs/msg/PoseArray")
                + sep + "geometry_msgs/Pose\n" + msg_text("geometry_msgs/msg/Pose")
                + sep + "geometry_msgs/Point\n" + msg_text("geometry_msgs/msg/Point")
                + sep + "geometry_msgs/Quaternion\n" + msg_text("geometry_msgs/msg/Quaternion")
                + sep + "std_msgs/Header\n" + msg_text("std_msgs/msg/Header")
                + sep + "builtin_interfaces/Time\n" + msg_text("builtin_interfaces/msg/Time"))
    assert text == expected
    assert message_definition("geometry_msgs/PoseArray") == text
    assert message_definition("geometry_msgs/msg/PoseArray") is text  # cached


def test_definition_resolves_arrays_bounds_header_and_builtins(tmp_path, monkeypatch) -> None:
    prefix = tmp_path / "prefix"
    pkg = prefix / "share" / "ei_fake_msgs"
    (pkg / "msg").mkdir(parents=True)
    index = prefix / "share" / "ament_index" / "resource_index" / "packages"
    index.mkdir(parents=True)
    (index / "ei_fake_msgs").write_text("")
    outer = textwrap.dedent("""\
        # An outer type using every field form
        Header header
        Inner[] inners
        Inner[3] fixed
        ei_fake_msgs/Other[<=2] bounded
        string<=5 short_name
        string<=5[<=3] short_names
        time stamp
        duration span
        wstring wide
        builtin_interfaces/Time t
        int32 LIMIT=5
        """)
    (pkg / "msg" / "Outer.msg").write_text(outer)
    (pkg / "msg" / "Inner.msg").write_text("Other o\nfloat64 x\n")
    (pkg / "msg" / "Other.msg").write_text("uint8 v\n")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(prefix))
    msgdefs.clear_cache()
    try:
        assert msgdefs.dependencies("ei_fake_msgs/msg/Outer") == (
            "builtin_interfaces/Time", "ei_fake_msgs/Inner", "ei_fake_msgs/Other",
            "std_msgs/Header")
        sep = f"\n{DEFINITION_SEPARATOR}\nMSG: "
        assert message_definition("ei_fake_msgs/msg/Outer") == (
            outer
            + sep + "builtin_interfaces/Time\n" + msg_text("builtin_interfaces/msg/Time")
            + sep + "ei_fake_msgs/Inner\n" + "Other o\nfloat64 x\n"
            + sep + "ei_fake_msgs/Other\n" + "uint8 v\n"
            + sep + "std_msgs/Header\n" + msg_text("std_msgs/msg/Header"))
        with pytest.raises(msgdefs.MessageDefinitionNotFound, match="ei_fake_msgs/msg/Nope"):
            message_definition("ei_fake_msgs/msg/Nope")
        with pytest.raises(ValueError, match="not a ROS 2 message type name"):
            message_definition("no_slash")
    finally:
        msgdefs.clear_cache()


def test_type_hash_comes_from_installed_type_description() -> None:
    assert type_hash("geometry_msgs/msg/PoseArray").startswith("RIHS01_")
    assert type_hash("geometry_msgs/PoseArray") == type_hash("geometry_msgs/msg/PoseArray")


# ----------------------------------------------------------------------------- QoS


def test_qos_yaml_matches_rosbag2_layout() -> None:
    text = qos_profiles_yaml(reliability="best_effort", durability="transient_local", depth=1)
    assert text == textwrap.dedent("""\
        - history: keep_last
          depth: 1
          reliability: best_effort
          durability: transient_local
          deadline:
            sec: 9223372036
            nsec: 854775807
          lifespan:
            sec: 9223372036
            nsec: 854775807
          liveliness: automatic
          liveliness_lease_duration:
            sec: 9223372036
            nsec: 854775807
          avoid_ros_namespace_conventions: false""")
    two = yaml.safe_load(offered_qos_profiles_yaml(QosProfile(), QosProfile(depth=5)))
    assert [p["depth"] for p in two] == [10, 5]
    assert offered_qos_profiles_yaml() == "[]"
    with pytest.raises(ValueError, match="reliability must be one of"):
        qos_profiles_yaml(reliability="sometimes")
    with pytest.raises(ValueError, match="depth"):
        qos_profiles_yaml(depth=-1)


# ---------------------------------------------------------------------- round trip


@pytest.fixture
def ros_messages():
    """Real messages of three types, with their rclpy serializations."""
    from geometry_msgs.msg import Pose, PoseArray
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String

    out = []  # (topic, type, log_time, message, cdr)
    for k in range(30):
        t = k * 100 * MS
        clock = Clock()
        clock.clock.sec, clock.clock.nanosec = divmod(t, S)
        out.append(("/clock", "rosgraph_msgs/msg/Clock", t, clock))
        if k % 3 == 0:
            poses = PoseArray()
            poses.header.frame_id = "map"
            poses.header.stamp = clock.clock
            for r in range(4):
                pose = Pose()
                pose.position.x, pose.position.y = float(r), float(k)
                pose.orientation.w = 1.0
                poses.poses.append(pose)
            out.append(("/robots/poses", "geometry_msgs/msg/PoseArray", t + MS, poses))
        if k % 10 == 0:
            out.append(("/events", "std_msgs/msg/String", t + 2 * MS, String(data=f"event {k}")))
    return [(tp, ty, t, m, serialize_message(m)) for tp, ty, t, m in out]


def write_ros_bag(path: Path, messages, **kwargs) -> None:
    qos = {"/clock": qos_profiles_yaml(reliability="best_effort", depth=1),
           "/robots/poses": qos_profiles_yaml(depth=10),
           "/events": qos_profiles_yaml(durability="transient_local", depth=100)}
    with BagWriter(path, custom_data={"seed": "7"}, **kwargs) as bag:
        for topic, type_name, *_ in messages:
            bag.add_topic(topic, type_name, qos[topic])
        for topic, _, t, _, cdr in messages:
            bag.write(topic, cdr, t)


def test_round_trip_with_our_reader(tmp_path, ros_messages) -> None:
    path = tmp_path / "trial.mcap"
    write_ros_bag(path, ros_messages)
    with open_bag(path) as bag:
        assert bag.indexed and not bag.truncated and bag.truncation() is None
        assert bag.profile == "ros2" and "ei-foraging" in bag.library
        assert bag.topics() == {"/clock": ("rosgraph_msgs/msg/Clock", 30),
                                "/robots/poses": ("geometry_msgs/msg/PoseArray", 10),
                                "/events": ("std_msgs/msg/String", 3)}
        raw = list(bag.iter_messages())
        assert [(m.topic, m.type_name, m.log_time_ns, m.data) for m in raw] == [
            (tp, ty, t, cdr) for tp, ty, t, _, cdr in ros_messages]
        decoded = list(bag.iter_decoded("/robots/poses"))
        originals = [m for tp, _, _, m, _ in ros_messages if tp == "/robots/poses"]
        assert len(decoded) == len(originals) == 10
        for got, want in zip(decoded, originals):
            assert got.message.header.frame_id == want.header.frame_id
            assert [p.position.y for p in got.message.poses] == [p.position.y for p in want.poses]
        info = bag.topic_info()["/events"]
        assert yaml.safe_load(info.offered_qos_profiles)[0]["durability"] == "transient_local"
        assert info.type_hash == type_hash("std_msgs/msg/String")
        assert bag.time_range_ns == (0, 29 * 100 * MS)
        meta = bag.rosbag2_metadata()
        assert meta is not None and meta["custom_data"] == {"seed": "7"}
        assert bag.metadata()[CUSTOM_DATA_RECORD] == {"seed": "7"}


def test_custom_data_survives_a_cut(tmp_path, ros_messages) -> None:
    """custom_data is written at the start as well: a bag that never got its rosbag2
    record (the recorder was killed) still carries it."""
    path = tmp_path / "trial.mcap"
    write_ros_bag(path, ros_messages, flush_every_wall_s=None)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with open_bag(cut) as bag:
        assert bag.truncated and bag.rosbag2_metadata() is None
        assert bag.metadata()[CUSTOM_DATA_RECORD] == {"seed": "7"}


def test_round_trip_with_independent_mcap_reader(tmp_path, ros_messages) -> None:
    path = tmp_path / "trial.mcap"
    write_ros_bag(path, ros_messages, compression="zstd")
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None
        for schema in summary.schemas.values():
            assert schema.encoding == "ros2msg"
            assert schema.data.decode() == message_definition(schema.name)
        for channel in summary.channels.values():
            assert channel.message_encoding == "cdr"
            qos = yaml.safe_load(channel.metadata["offered_qos_profiles"])
            assert isinstance(qos, list) and qos[0]["history"] == "keep_last"
            assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
        decoded = [(c.topic, m.log_time, d) for _, c, m, d in reader.iter_decoded_messages()]
        assert [(tp, t) for tp, t, _ in decoded] == [(tp, t) for tp, _, t, _, _ in ros_messages]
        clocks = [d.clock.sec * S + d.clock.nanosec for tp, _, d in decoded if tp == "/clock"]
        assert clocks == [k * 100 * MS for k in range(30)]
        records = {r.name: r.metadata for r in reader.iter_metadata()}
    assert records["rosbag2"]["ros_distro"] == "kilted"
    meta = yaml.safe_load(records["rosbag2"]["serialized_metadata"])
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["message_count"] == len(ros_messages) and meta["ros_distro"] == "kilted"
    assert meta["duration"]["nanoseconds"] == 29 * 100 * MS
    assert meta["starting_time"]["nanoseconds_since_epoch"] == 0
    assert meta["compression_format"] == "" and meta["relative_file_paths"] == ["trial.mcap"]
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in meta["topics_with_message_count"]}
    assert counts == {"/clock": 30, "/robots/poses": 10, "/events": 3}
    poses = next(t["topic_metadata"] for t in meta["topics_with_message_count"]
                 if t["topic_metadata"]["name"] == "/robots/poses")
    assert poses["type"] == "geometry_msgs/msg/PoseArray"
    assert poses["offered_qos_profiles"][0]["reliability"] == "reliable"


def test_out_of_order_log_times_come_back_sorted(tmp_path) -> None:
    path = tmp_path / "shuffled.mcap"
    times = [(i * 37) % 200 * 10 * MS for i in range(200)]  # a permutation of 0..199 steps
    with BagWriter(path, chunk_size=512, flush_every_wall_s=None) as bag:
        bag.add_topic("/chatter", "std_msgs/msg/String")
        for i, t in enumerate(times):
            bag.write("/chatter", cdr_string(str(i)), t)
    assert [m.log_time_ns for m in open_bag(path).iter_messages()] == sorted(times)
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: chunk_indexes(path)[-1].chunk_start_offset + 20])
    got = [m.log_time_ns for m in open_bag(cut).iter_messages()]
    assert got == sorted(got) and 0 < len(got) < 200


def test_writer_finishes_the_file_when_the_body_raises(tmp_path) -> None:
    path = tmp_path / "aborted.mcap"
    with pytest.raises(RuntimeError, match="boom"):
        with BagWriter(path) as bag:
            bag.add_topic("/chatter", "std_msgs/msg/String")
            bag.write("/chatter", cdr_string("before"), 5)
            raise RuntimeError("boom")
    with open_bag(path) as reader:
        assert reader.indexed and reader.topics() == {"/chatter": ("std_msgs/msg/String", 1)}


def test_bag_without_messages(tmp_path) -> None:
    path = tmp_path / "quiet.mcap"
    with BagWriter(path) as bag:
        bag.add_topic("/chatter", "std_msgs/msg/String")
    reader = open_bag(path)
    assert reader.indexed and not reader.truncated and reader.notes == []
    assert reader.topics() == {"/chatter": ("std_msgs/msg/String", 0)}
    assert list(reader.iter_messages()) == [] and reader.time_range_ns is None
    meta = reader.rosbag2_metadata()
    assert meta is not None and meta["message_count"] == 0


def test_writer_usage_errors(tmp_path) -> None:
    bag = BagWriter(tmp_path / "w.mcap")
    bag.add_topic("/a", "std_msgs/msg/String")
    assert bag.add_topic("/a", "std_msgs/String") == bag.add_topic("/a", "std_msgs/msg/String")
    with pytest.raises(BagError, match="already added with type std_msgs/msg/String"):
        bag.add_topic("/a", "rosgraph_msgs/msg/Clock")
    with pytest.raises(UnknownTopicError, match="'/b' was not added"):
        bag.write("/b", b"", 0)
    with pytest.raises(ValueError, match="offered_qos_profiles must be a YAML sequence"):
        bag.add_topic("/c", "std_msgs/msg/String", "reliability: reliable")
    bag.close()
    bag.close()  # idempotent
    with pytest.raises(BagError, match="is closed"):
        bag.write("/a", b"", 0)
    with pytest.raises(ValueError, match="compression"):
        BagWriter(tmp_path / "x.mcap", compression="gzip")


# ------------------------------------------------------------------- damaged input


def test_bag_cut_mid_chunk_yields_complete_chunks_then_reports(tmp_path) -> None:
    path = tmp_path / "full.mcap"
    times = write_string_bag(path, 2000, 10 * MS, chunk_size=2048, flush_every_wall_s=None)
    data = path.read_bytes()
    chunks = chunk_indexes(path)
    assert len(chunks) > 20
    # a chunk that starts in the last quarter of the file; cut through its middle
    victim = next(c for c in chunks if c.chunk_start_offset > 0.75 * len(data))
    cut_at = victim.chunk_start_offset + victim.chunk_length // 2
    complete = [c for c in chunks if c.chunk_start_offset + c.chunk_length <= cut_at]
    expected = [t for t in times if t <= complete[-1].message_end_time]
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:cut_at])

    bag = open_bag(cut)
    assert not bag.indexed and bag.truncated
    assert [m.log_time_ns for m in bag.iter_messages()] == expected
    assert bag.topics() == {"/chatter": ("std_msgs/msg/String", len(expected))}
    assert [m.message.data for m in bag.iter_decoded()][-1] == f"msg {len(expected) - 1}"
    error = bag.truncation()
    assert isinstance(error, TruncatedBagError)
    assert error.messages_read == len(expected) and error.file_size == cut_at
    assert victim.chunk_start_offset <= error.bytes_read <= cut_at
    assert "truncated" in str(error) and "\n" not in str(error)
    with pytest.raises(TruncatedBagError):
        bag.raise_if_truncated()

    strict = open_bag(cut, strict=True)
    seen = []
    with pytest.raises(TruncatedBagError, match="no footer"):
        for message in strict.iter_messages():
            seen.append(message.log_time_ns)
    assert seen == expected  # everything recoverable came out before the error


@pytest.mark.parametrize("where", ["chunk_boundary", "footer", "trailing_magic"])
def test_other_cuts_lose_nothing_written(tmp_path, where) -> None:
    path = tmp_path / "full.mcap"
    times = write_string_bag(path, 300, 10 * MS, chunk_size=1024, flush_every_wall_s=None)
    data = path.read_bytes()
    last = chunk_indexes(path)[-1]
    cut_at = {"chunk_boundary": last.chunk_start_offset,
              "footer": len(data) - 8 - 10,
              "trailing_magic": len(data) - 3}[where]
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:cut_at])
    bag = open_bag(cut)
    assert bag.truncated
    got = [m.log_time_ns for m in bag.iter_messages()]
    if where == "chunk_boundary":
        assert got == [t for t in times if t < last.message_start_time]
    else:
        assert got == times


def test_unchunked_bag_cut_mid_message(tmp_path) -> None:
    """A writer without chunks (rosbag2's 'fastwrite' preset) is recovered message by message."""
    path = tmp_path / "flat.mcap"
    with open(path, "wb") as f:
        writer = McapWriter(f, use_chunking=False)
        writer.start(profile="ros2", library="test")
        schema = writer.register_schema("std_msgs/msg/String", "ros2msg",
                                        message_definition("std_msgs/msg/String").encode())
        channel = writer.register_channel("/chatter", "cdr", schema, {"offered_qos_profiles": ""})
        for i in range(50):
            writer.add_message(channel, i * MS, cdr_string(f"m{i}"), i * MS)
        size_after_49 = f.tell()
        writer.finish()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[: size_after_49 - 5])  # inside the 50th message
    bag = open_bag(cut)
    assert bag.truncated
    assert [m.log_time_ns for m in bag.iter_messages()] == [i * MS for i in range(49)]


def test_cut_inside_the_header_raises_truncated(tmp_path) -> None:
    path = tmp_path / "full.mcap"
    write_string_bag(path, 3, MS)
    for size in (4, 8, 20):
        cut = tmp_path / f"cut{size}.mcap"
        cut.write_bytes(path.read_bytes()[:size])
        with pytest.raises(TruncatedBagError, match="0 messages"):
            open_bag(cut)


def test_invalid_files_raise_clear_errors(tmp_path) -> None:
    missing = tmp_path / "nope.mcap"
    with pytest.raises(BagNotFoundError, match="bag not found: .*nope.mcap") as err:
        open_bag(missing)
    assert isinstance(err.value, FileNotFoundError)

    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(EmptyBagError, match=r"empty \(0 bytes\)"):
        open_bag(empty)

    text = tmp_path / "notes.mcap"
    text.write_text("hello, this is not a bag\n")
    with pytest.raises(NotMcapError,
                       match="not an MCAP file: .*notes.mcap: starts with b'hello, t'"):
        open_bag(text)
    sqlite = tmp_path / "old.db3"
    sqlite.write_bytes(b"SQLite format 3\x00" + bytes(100))
    with pytest.raises(NotMcapError, match="rosbag2 .db3 bag"):
        open_bag(sqlite)
    for error in (EmptyBagError(empty), NotMcapError(text, b"x"), BagNotFoundError(missing)):
        assert isinstance(error, BagError) and "\n" not in str(error)


def test_rosbag2_directory_and_missing_topics(tmp_path) -> None:
    folder = tmp_path / "run_0"
    folder.mkdir()
    write_string_bag(folder / "run_0_0.mcap", 5, MS)
    bag = open_bag(folder)
    assert bag.path == folder / "run_0_0.mcap"
    with pytest.raises(MissingTopicsError,
                       match="topics not in bag .*: /nope; available: /chatter"):
        bag.iter_messages(["/chatter", "/nope"])
    assert len(list(bag.iter_messages("/chatter"))) == 5
    with pytest.raises(BagNotFoundError, match="holds 0 .mcap files"):
        open_bag(tmp_path)


def test_profile_other_than_ros2_is_read_and_noted(tmp_path) -> None:
    path = tmp_path / "generic.mcap"
    with open(path, "wb") as f:
        writer = McapWriter(f)
        writer.start(profile="", library="someone else")
        schema = writer.register_schema("std_msgs/msg/String", "ros2msg",
                                        message_definition("std_msgs/msg/String").encode())
        channel = writer.register_channel("/chatter", "cdr", schema)
        writer.add_message(channel, 1, cdr_string("hi"), 1)
        writer.finish()
    bag = open_bag(path)
    assert any("profile is '', not 'ros2'" in note for note in bag.notes)
    assert [m.message.data for m in bag.iter_decoded()] == ["hi"]
    assert bag.rosbag2_metadata() is None


# --------------------------------------------------------------- loss on a kill


def test_chunk_policy_bounds_loss_to_the_last_second(tmp_path) -> None:
    """10 s of log time at 100 Hz; the file as a SIGKILL before close would leave it."""
    path = tmp_path / "live.mcap"
    bag = BagWriter(path, chunk_size=64 * 1024 * 1024, flush_every_wall_s=None)
    bag.add_topic("/chatter", "std_msgs/msg/String")
    times = [i * 10 * MS for i in range(1000)]
    for i, t in enumerate(times):
        bag.write("/chatter", cdr_string(f"msg {i}"), t)
    on_disk = path.read_bytes()  # no close: no footer, last chunk still in memory
    bag.close()

    snapshot = tmp_path / "killed.mcap"
    snapshot.write_bytes(on_disk)
    recovered = [m.log_time_ns for m in open_bag(snapshot).iter_messages()]
    assert recovered == times[: len(recovered)]  # a prefix, nothing reordered or invented
    lost = times[len(recovered):]
    assert len(lost) <= 100
    assert all(t > times[-1] - S for t in lost)


def test_wall_clock_bound_ends_chunks_when_log_time_stalls(tmp_path) -> None:
    path = tmp_path / "stalled.mcap"
    with BagWriter(path, flush_every_s=None, flush_every_wall_s=0.02) as bag:
        bag.add_topic("/chatter", "std_msgs/msg/String")
        for i in range(4):
            bag.write("/chatter", cdr_string(str(i)), 0)  # log time does not advance
            time.sleep(0.05)
    assert len(chunk_indexes(path)) == 4


CHILD = """
import sys, struct
from ei_msgs_py.bag import BagWriter
def cdr(text):
    raw = text.encode() + b"\\0"
    return b"\\x00\\x01\\x00\\x00" + struct.pack("<I", len(raw)) + raw
bag = BagWriter(sys.argv[1], chunk_size=64 * 1024 * 1024, flush_every_wall_s=None)
bag.add_topic("/chatter", "std_msgs/msg/String")
for i in range(1000):
    bag.write("/chatter", cdr(f"msg {i}"), i * 10_000_000)
print("written", flush=True)
import time
time.sleep(60)
"""


def test_sigkilled_writer_loses_at_most_the_last_second(tmp_path) -> None:
    path = tmp_path / "killed.mcap"
    with subprocess.Popen([sys.executable, "-c", CHILD, str(path)],
                          stdout=subprocess.PIPE, text=True) as child:
        try:
            assert child.stdout is not None
            line = child.stdout.readline()
        finally:
            child.send_signal(signal.SIGKILL)
            child.wait(timeout=30)
    assert line.strip() == "written"
    assert child.returncode == -signal.SIGKILL
    bag = open_bag(path)
    assert bag.truncated
    recovered = [m.log_time_ns for m in bag.iter_messages()]
    times = [i * 10 * MS for i in range(1000)]
    assert recovered == times[: len(recovered)]
    assert len(times) - len(recovered) <= 100
    assert [m.message.data for m in bag.iter_decoded()][-1] == f"msg {len(recovered) - 1}"


# ------------------------------------------------------------------ no ROS runtime


def test_library_imports_and_reads_without_rclpy(tmp_path) -> None:
    path = tmp_path / "plain.mcap"
    write_string_bag(path, 3, MS)
    script = f"""
import sys
sys.modules["rclpy"] = None
import ei_msgs_py.bag, ei_msgs_py.bag.errors, ei_msgs_py.codecs.msgdefs
bag = ei_msgs_py.bag.open_bag({str(path)!r})
print([m.message.data for m in bag.iter_decoded()])
text = ei_msgs_py.codecs.msgdefs.message_definition("geometry_msgs/msg/PoseArray")
assert "MSG: std_msgs/Header" in text
ros = sorted(m for m in sys.modules if m.endswith("_msgs") or m.startswith("rclpy."))
print(ros)
"""
    env = dict(os.environ)
    env.pop("AMENT_PREFIX_PATH", None)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         env=env, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines() == ["['msg 0', 'msg 1', 'msg 2']", "[]"]
