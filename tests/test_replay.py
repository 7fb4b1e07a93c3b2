"""``ei-forage replay``: every recorded message republished on its topic, in order.

A subscriber in this process (its own rclpy context, in a free domain of the test
range, localhost discovery) listens to every topic of the bag while ``ei-forage replay``
runs as a child process in the same domain; per topic, the bytes received must be the
bytes recorded, in the recorded order.  The bag comes from the project's own recorder
(:func:`support.bagmaker.recorded_bag`).  A node with ``use_sim_time`` checks that the replayed
``/clock`` drives ROS time.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from support import bagmaker  # noqa: E402

from ei_msgs_py import codecs, topics  # noqa: E402
from ei_msgs_py.bag import open_bag  # noqa: E402
from ei_sim.cli.main import main  # noqa: E402

rclpy = pytest.importorskip("rclpy")


@pytest.fixture(scope="module")
def recorded() -> Path:
    return bagmaker.recorded_bag()[0]


@pytest.fixture(scope="module")
def domain() -> int:
    return bagmaker.free_domain()


def recorded_messages(bag: Path, wanted: list[str] | None = None) -> dict[str, list[bytes]]:
    out: dict[str, list[bytes]] = defaultdict(list)
    for m in open_bag(bag).iter_messages(wanted):
        out[m.topic].append(bytes(m.data))
    return dict(out)


class Listener:
    """One node subscribed (raw, reliable, keep_all) to the given topics, plus a
    ``use_sim_time`` node whose clock should follow the replayed /clock."""

    def __init__(self, domain: int, bag: Path, names: list[str]):
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.parameter import Parameter
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = Node("replay_listener", context=self.context,
                         start_parameter_services=False, enable_rosout=False)
        self.follower = Node("sim_time_follower", context=self.context,
                             parameter_overrides=[Parameter("use_sim_time", value=True)],
                             start_parameter_services=False, enable_rosout=False)
        self.received: dict[str, list[bytes]] = defaultdict(list)
        types = open_bag(bag).topics()
        qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
        self.subs = [self.node.create_subscription(
            topics.message_class(types[t][0]), t,
            lambda data, t=t: self.received[t].append(bytes(data)), qos, raw=True)
            for t in names]
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.executor.add_node(self.follower)

    def spin_while(self, proc: subprocess.Popen, timeout: float) -> None:
        end = time.monotonic() + timeout
        while proc.poll() is None and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)
        assert proc.poll() is not None, "replay did not finish in time"

    def spin_until_counts(self, expected: dict[str, list[bytes]], timeout: float = 3.0) -> None:
        end = time.monotonic() + timeout
        while time.monotonic() < end and any(
                len(self.received[t]) < len(v) for t, v in expected.items()):
            self.executor.spin_once(timeout_sec=0.02)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.follower.destroy_node()
        rclpy.try_shutdown(context=self.context)


def start_replay(bag: Path, domain: int, *args: str) -> subprocess.Popen:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    return subprocess.Popen([sys.executable, "-m", "ei_sim.cli.main", "replay", str(bag), *args],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_fast_dds_own_errors_go_to_the_ros_log_dir_not_to_replays_stderr(recorded, domain,
                                                                          tmp_path):
    """Fast DDS logs an error (a transports setting it does not know) in the replay's
    process: it goes to fastdds.log in ROS 2's log directory, as in a launched run's
    processes, and the replay's stderr holds its own lines only.  (A loaded fresh-clone
    run of 2026-12-25 failed the truncated-bag test below on Fast DDS's shared-memory
    port error, printed on the replay's stderr.)"""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_LOG_DIR=str(tmp_path), FASTDDS_BUILTIN_TRANSPORTS="BOGUS")
    env.pop("FASTDDS_DEFAULT_PROFILES_FILE", None)
    r = subprocess.run([sys.executable, "-m", "ei_sim.cli.main", "replay", str(recorded),
                        "--rate", "50", "--topics", topics.CLOCK], env=env, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "Error]" not in r.stderr and "BOGUS" not in r.stderr + r.stdout, r.stderr
    assert all(line.startswith(("ei-forage: ", "replay: ")) for line in r.stderr.splitlines())
    # Fast DDS's file consumer, which our profile names, made the file (its writing thread
    # may not have flushed the line before so short a process ended; test_launch.py's
    # test_fast_dds_logs_to_ros_log_dir_not_to_stderr reads it back)
    assert (tmp_path / "fastdds.log").is_file()


@pytest.mark.parametrize("value", ["240", "seven", "-1"])
def test_a_domain_id_fast_dds_cannot_use_is_one_line_and_exit_2(recorded, value, monkeypatch,
                                                                capsys):
    """ROS_DOMAIN_ID over 232 made Fast DDS print to stdout and exit 1; not a number, rcl
    refused it with a traceback of ours.  Now one line, exit 2, before any participant."""
    monkeypatch.setenv("ROS_DOMAIN_ID", value)
    assert main(["replay", str(recorded)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1
    assert err.startswith("ei-forage: error: ROS_DOMAIN_ID must be a domain id in 0-232")


def test_replay_republishes_every_message_in_order(recorded, domain):
    expected = recorded_messages(recorded)
    listener = Listener(domain, recorded, list(expected))
    try:
        proc = start_replay(recorded, domain, "--rate", "5", "--wait-for-subscribers", "20",
                            "--delay", "0.3")
        listener.spin_while(proc, timeout=60)
        listener.spin_until_counts(expected)
        _, err = proc.communicate()
        assert proc.returncode == 0, err
        assert "Traceback" not in err
        # the bag's channels with no message (no robot died: /trial/dead_telemetry) have no
        # subscriber here, and --wait-for-subscribers does not wait for them (it waited 20 s)
        assert set(open_bag(recorded).topics()) - set(expected)
        assert "no subscriber after" not in err, err
        for topic, msgs in expected.items():
            got = listener.received[topic]
            assert len(got) == len(msgs), (topic, len(got), len(msgs))
            assert got == msgs, f"{topic}: messages differ or out of order"
        # the replayed /clock drove ROS time of a use_sim_time node to the recording's end
        last_clock = codecs.decode_clock(expected[topics.CLOCK][-1])
        assert listener.follower.get_clock().now().nanoseconds == last_clock
    finally:
        listener.close()


def test_replay_of_truncated_bag_publishes_everything_before_the_cut(recorded, domain,
                                                                     tmp_path):
    cut = tmp_path / "cut.mcap"
    bagmaker.cut_bag(recorded, cut, 0.5)
    full = recorded_messages(recorded)
    expected = recorded_messages(cut)
    assert sum(map(len, expected.values())) < sum(map(len, full.values()))
    for topic, msgs in expected.items():
        assert full[topic][:len(msgs)] == msgs  # the cut bag holds a prefix of every topic
    names = [topics.PUCK_POSES, topics.CLOCK, topics.telemetry(1), topics.observation(2)]
    listener = Listener(domain, recorded, names)
    try:
        proc = start_replay(cut, domain, "--rate", "20", "--wait-for-subscribers", "20",
                            "--delay", "0.3", "--topics", topics.PUCK_POSES,
                            topics.telemetry(1), topics.observation(2))
        listener.spin_while(proc, timeout=60)
        want = {t: expected.get(t, []) for t in names}
        listener.spin_until_counts(want)
        _, err = proc.communicate()
        assert proc.returncode == 0, err
        warnings = [line for line in err.splitlines() if "warning" in line]
        assert len(warnings) == 1 and warnings[0].startswith("ei-forage: warning: bag truncated")
        assert all(line.startswith(("ei-forage: ", "replay: ")) for line in err.splitlines()), err
        for t in names:  # --topics filter, plus /clock (replayed unless --no-clock)
            assert listener.received[t] == want[t], t
    finally:
        listener.close()
    code = main(["replay", str(cut), "--strict"])
    assert code == 2


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_replay_stops_cleanly_on_signal(recorded, domain, sig):
    proc = start_replay(recorded, domain, "--rate", "1", "--loop", "--delay", "0")
    try:
        first = proc.stderr.readline()  # printed once the signal handlers are in place
        assert first.startswith("replay: "), first
        time.sleep(1.0)
        assert proc.poll() is None
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    assert "stopped (signal)" in err and "Traceback" not in err


@pytest.mark.parametrize("content, argv, expected", [
    (b"not a bag", [], "not an MCAP file"),
    (b"", [], "bag file is empty"),
    (None, ["--topics", "/nope"], "topics not in bag"),
    (None, ["--rate", "0"], "expected a positive number"),
])
def test_replay_bad_input_is_one_line_and_exit_2(recorded, tmp_path, capsys, content, argv,
                                                 expected):
    path = recorded
    if content is not None:
        path = tmp_path / "bad.mcap"
        path.write_bytes(content)
    code = main(["replay", str(path), *argv])
    _, err = capsys.readouterr()
    assert code == 2 and err.count("\n") == 1 and expected in err


def test_a_channel_whose_name_is_not_a_ros_topic_is_one_line(tmp_path, capsys):
    """A bag whose channel name no ROS 2 topic can have (a damaged byte, as the 1000-case
    fuzz run found: a flipped byte in '/robot_1/command'): replay refuses it with one line, exit 2,
    before any node starts."""
    from ei_msgs_py import codecs
    from ei_msgs_py.bag import BagWriter
    from ei_msgs_py.records import Command

    path = tmp_path / "odd.mcap"
    with BagWriter(path) as bag:
        bag.add_topic("/robot_1/com$nd", "geometry_msgs/msg/TwistStamped")
        bag.write("/robot_1/com$nd", codecs.encode_command(Command.zeros(1), 0, 0, "robot_1"), 0)
    code = main(["replay", str(path)])
    _, err = capsys.readouterr()
    assert code == 2 and err.count("\n") == 1 and "not a valid ROS 2 topic name" in err, err
