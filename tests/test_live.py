"""Watching a run live (``--foxglove``, ``--view``, ``ei-forage view``): the Foxglove
WebSocket protocol as a client sees it (advertise, subscribe, message data), the bytes
against the bag's, a lockstep result unchanged with viewers connected (a slow one and one
that vanishes too), and bad addresses (one line, exit 2).  The real-browser test of the
page is ``test_view_browser.py``."""

from __future__ import annotations

import json
import os
import re
import secrets
import signal
import socket
import subprocess
import sys
import threading
import time
from collections import defaultdict
from pathlib import Path

import pytest

pytest.importorskip("foxglove")
pytest.importorskip("websocket")
pytest.importorskip("rclpy")

sys.path.insert(0, str(Path(__file__).parent))
from support.foxglove_client import FoxgloveClient  # noqa: E402
from support.helpers import headless_json  # noqa: E402

from ei_coordination.config import ConfigError  # noqa: E402
from ei_msgs_py import codecs, topics  # noqa: E402
from ei_msgs_py.bag import open_bag  # noqa: E402
from ei_sim.live.address import parse_address, parse_ws_url  # noqa: E402

CLI = [sys.executable, "-m", "ei_sim.cli.main"]
TRIAL = ["--robots", "3", "--selector", "ei", "--duration", "30", "--seed", "5"]
URL_LINE = re.compile(r"Foxglove WebSocket on (ws://\S+)")
VIEW_LINE = re.compile(r"watch the run at (http://\S+)")


def _env(token: str) -> dict[str, str]:
    env = dict(os.environ, EI_LAUNCH_ID=token, PYTHONUNBUFFERED="1")
    env.pop("ROS_DOMAIN_ID", None)
    return env


class LiveRun:
    """``ei-forage launch|replay ...`` in the background; its stderr read by a thread, the
    servers' URLs taken from it."""

    def __init__(self, args: list[str], token: str):
        self.p = subprocess.Popen(CLI + args, env=_env(token), stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True)
        self.err: list[str] = []
        self._t = threading.Thread(target=lambda: self.err.extend(self.p.stderr), daemon=True)
        self._t.start()

    def url(self, pattern=URL_LINE, timeout: float = 30) -> str:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            for line in list(self.err):
                m = pattern.search(line)
                if m:
                    return m.group(1)
            if self.p.poll() is not None:
                break
            time.sleep(0.05)
        raise AssertionError(f"no server URL on stderr: {''.join(self.err)}")

    def finish(self, timeout: float = 120) -> tuple[str, str]:
        out = self.p.stdout.read()
        self.p.wait(timeout)
        self._t.join(5)
        return out, "".join(self.err)

    def kill(self) -> None:
        if self.p.poll() is None:
            self.p.send_signal(signal.SIGINT)
            try:
                self.p.wait(20)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.wait(10)


@pytest.fixture
def token(ros_domain):
    return secrets.token_hex(6)


# ------------------------------------------------------------------ addresses


def test_addresses():
    assert parse_address("8765", "--foxglove", 1) == ("127.0.0.1", 8765)
    assert parse_address("0.0.0.0:9000", "--foxglove", 1) == ("0.0.0.0", 9000)
    assert parse_address("localhost:0", "--foxglove", 1) == ("localhost", 0)
    assert parse_address("[::1]:8765", "--foxglove", 1) == ("::1", 8765)
    assert parse_address("myhost", "--foxglove", 8765) == ("myhost", 8765)
    for bad in ("", "70000", "host:port", "1.2.3:80", "::1:80", "[zz]:80", "a b:80", "-1",
                "host:", ":80x", "x" * 300 + ":80"):
        with pytest.raises(ConfigError):
            parse_address(bad, "--foxglove", 8765)
    assert parse_ws_url("ws://127.0.0.1:8765") == "ws://127.0.0.1:8765"
    assert parse_ws_url("ws://localhost") == "ws://localhost:8765"
    for bad in ("http://x:1", "ws://", "ws://h:99999", "ws://h:1/path", "8765", "ws://a b:1"):
        with pytest.raises(ConfigError):
            parse_ws_url(bad)


def _one_line_exit_2(args: list[str]) -> str:
    r = subprocess.run(CLI + args, capture_output=True, text=True, timeout=60,
                       env=dict(os.environ, PYTHONUNBUFFERED="1"))
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and "Traceback" not in r.stderr, (args, r.stderr)
    return lines[0]


def test_bad_address_and_port_in_use_one_line_exit_2(tmp_path):
    taken = socket.socket()
    taken.bind(("127.0.0.1", 0))
    taken.listen()
    port = taken.getsockname()[1]
    try:
        for args, expect in [
            (["launch", "--foxglove", "1.2.3:80"], "--foxglove"),
            (["launch", "--foxglove", "localhost:http"], "--foxglove"),
            (["launch", "--view", "127.0.0.1:99999"], "--view"),
            (["launch", "--foxglove-backlog", "0", "--foxglove"], "--foxglove-backlog"),
            (["launch", "--foxglove", str(port)], "in use"),
            (["launch", "--foxglove", "0", "--view", str(port)], "in use"),
            (["demo", "--foxglove", f"127.0.0.1:{port}"], "in use"),
            (["view", "--connect", "http://127.0.0.1:8765"], "--connect"),
            (["view", "--connect", "ws://127.0.0.1:8765", "--listen", str(port)], "in use"),
            (["view", "--connect", "ws://127.0.0.1:8765", "--listen", "x:y"], "--listen"),
        ]:
            line = _one_line_exit_2(args)
            assert expect in line, (args, line)
        bag = tmp_path / "nothing.mcap"
        bag.write_bytes(b"not a bag")
        assert "--foxglove" in _one_line_exit_2(["replay", str(bag), "--foxglove", "a:b:c"])
    finally:
        taken.close()


# ------------------------------------------------------------------ the protocol


def test_websocket_carries_the_bags_bytes_and_the_run_is_unchanged(token, tmp_path):
    """A client subscribed before tick 0 gets, on every topic of the run, exactly the
    messages the bag holds (same bytes, same log times), under the bag's ros2msg
    schemas, and mcap_ros2 decodes them to the bag's values; the lockstep result is the
    headless one."""
    from mcap.reader import make_reader
    from mcap.records import Schema
    from mcap_ros2.decoder import DecoderFactory

    bag_path = tmp_path / "run.mcap"
    run = LiveRun(["launch", *TRIAL, "--json", "--foxglove", "0", "--record", str(bag_path)], token)
    client = None
    try:
        client = FoxgloveClient(run.url())
        out, err = run.finish()
        assert run.p.returncode == 0, err
        assert client.wait_closed(10), "the server did not close at the end of the run"
    finally:
        run.kill()
        if client is not None:
            client.close()
    assert client.error is None
    assert client.subprotocol == "foxglove.sdk.v1"
    assert json.loads(out) == json.loads(headless_json(TRIAL))  # a viewer changes nothing
    assert "1 client(s)" in err and "no client fell behind" in err

    reader = open_bag(bag_path)
    bag: dict[str, list] = defaultdict(list)
    for topic, _type, log_ns, data in reader.iter_messages():
        bag[topic].append((log_ns, bytes(data)))
    specs = topics.run_topics(3)
    with open(bag_path, "rb") as f:
        bag_schemas = {sc.name: sc.data.decode() for sc in
                       make_reader(f).get_summary().schemas.values()}
    advertised = {ch["topic"]: ch for ch in client.channels.values()}
    factory = DecoderFactory()
    for spec in specs:
        ch = advertised[spec.name]
        assert (ch["encoding"], ch["schemaEncoding"], ch["schemaName"]) == \
            ("cdr", "ros2msg", spec.type_name)
        assert ch["schema"] == bag_schemas[spec.type_name], spec.name  # the bag's schema text
        got = client.topic(spec.name)
        assert sorted(got) == sorted(bag[spec.name]), spec.name  # the bag's bytes and times
        if got:
            decode = factory.decoder_for("cdr", Schema(id=ch["id"], name=ch["schemaName"],
                                                       encoding="ros2msg",
                                                       data=ch["schema"].encode()))
            assert repr(decode(got[-1][1])) == repr(decode(sorted(bag[spec.name])[-1][1]))
    assert len(client.topic(topics.ROBOT_POSES)) == 301  # ticks 0-300: every tick
    robots = decode_last(factory, advertised, client, topics.ROBOT_POSES)
    assert len(robots.poses) == 3
    summary = decode_last(factory, advertised, client, topics.SUMMARY)
    assert json.loads(summary.data) == json.loads(out)
    progress = [json.loads(d) for _, d in client.topic("/ei/progress")]
    assert progress[-1]["done"] and progress[-1]["delivered"] == json.loads(out)["pucks_delivered"]
    assert sum(progress[-1]["methods"].values()) == 3
    assert [p["tick"] for p in progress[:-1]] == list(range(0, 301, 5))


def decode_last(factory, advertised, client, topic):
    from mcap.records import Schema

    ch = advertised[topic]
    decode = factory.decoder_for("cdr", Schema(id=ch["id"], name=ch["schemaName"], encoding="ros2msg",
                                               data=ch["schema"].encode()))
    return decode(client.topic(topic)[-1][1])


def test_slow_and_vanished_clients_neither_stall_nor_change_the_run(token):
    """One client never reads (a 4 KB receive buffer, a backlog of 16 messages), one
    drops its connection mid-run: the lockstep run ends with the headless result, the
    slow client's overflow is counted, the reading client still gets the last tick."""
    trial = ["--robots", "5", "--selector", "ei", "--duration", "60", "--seed", "2"]
    run = LiveRun(["launch", *trial, "--json", "--foxglove", "0", "--foxglove-backlog", "16"],
                  token)
    clients = []
    try:
        url = run.url()
        slow = FoxgloveClient(url, slow=True)
        vanishing = FoxgloveClient(url)
        good = FoxgloveClient(url, [topics.ROBOT_POSES, topics.SUMMARY])
        clients = [slow, vanishing, good]
        end = time.monotonic() + 60
        while not vanishing.topic(topics.ROBOT_POSES) and time.monotonic() < end:
            time.sleep(0.05)
        vanishing.abort()
        out, err = run.finish()
        assert run.p.returncode == 0, err
    finally:
        run.kill()
        for c in clients:
            c.close()
    assert json.loads(out) == json.loads(headless_json(trial))
    assert "outbox overflowed" in err, err
    stamps = [codecs.header_stamp_ns(d) for _, d in good.topic(topics.ROBOT_POSES)]
    assert stamps and stamps[-1] == 600 * codecs.dt_ns(0.1)
    assert good.topic(topics.SUMMARY)


def test_replay_serves_the_bags_messages(token, tmp_path):
    """``ei-forage replay --foxglove``: a viewer gets the bag's messages, bytes and log
    times as recorded."""
    from support.bagmaker import make_bag, small_config

    bag_path = tmp_path / "made.mcap"
    make_bag(bag_path, small_config(robots=2, duration_s=3.0))
    run = LiveRun(["replay", str(bag_path), "--rate", "4", "--delay", "1", "--foxglove", "0"], token)
    client = None
    try:
        client = FoxgloveClient(run.url())
        _, err = run.finish()
        assert run.p.returncode == 0, err
        assert client.wait_closed(10)
    finally:
        run.kill()
        if client is not None:
            client.close()
    bag: dict[str, list] = defaultdict(list)
    for topic, _type, log_ns, data in open_bag(bag_path).iter_messages():
        bag[topic].append((log_ns, bytes(data)))
    assert set(bag) <= {ch["topic"] for ch in client.channels.values()}
    for topic, messages in bag.items():
        assert sorted(client.topic(topic)) == sorted(messages), topic
    assert "1 client(s)" in err


def test_demo_realtime_prints_the_view_url(token):
    """``make demo DEMO_ARGS=--realtime``: the run is served live and the view's URL
    printed; the page and its script are served from the package."""
    import urllib.request

    run = LiveRun(["demo", "--realtime", "--duration", "2", "--record", "/dev/null",
                   "--view", "0", "--foxglove", "0"], token)
    try:
        page = run.url(VIEW_LINE)
        html = urllib.request.urlopen(page, timeout=10).read().decode()
        script = urllib.request.urlopen(page + "view.js", timeout=10).read().decode()
        config = json.loads(urllib.request.urlopen(page + "config.json", timeout=10).read())
        _, err = run.finish()
    finally:
        run.kill()
    assert run.p.returncode == 0, err
    assert '<script src="view.js">' in html and "decodePoseArray" in script
    assert "http" not in script.replace("https://", "").split("fetch(")[0]  # no CDN
    assert config["ws"] == run.url()


def test_the_shipped_layout_names_what_the_server_serves():
    """docs/foxglove/layout.json: a 3D panel on /world/markers, a plot of the deliveries,
    a table of the method shares, every path one the live server really carries."""
    from ei_sim.live.server import PROGRESS_TOPIC, LiveServer

    layout = json.loads((Path(__file__).resolve().parents[1] / "docs" / "foxglove"
                         / "layout.json").read_text())
    panels = layout["configById"]
    kinds = {key.split("!")[0]: cfg for key, cfg in panels.items()}
    assert set(kinds) == {"3D", "Plot", "Table"}

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(layout["layout"])) == sorted(panels)
    served = {s.name for s in topics.run_topics(3)} | {PROGRESS_TOPIC}
    assert [t for t, c in kinds["3D"]["topics"].items() if c["visible"]] == [topics.MARKERS]
    srv = LiveServer("127.0.0.1", 0, topics.run_topics(3), codecs.dt_ns(0.1), ticks=10)
    try:
        message = srv.progress_message(0, done=False)
    finally:
        srv.close()
    for path in [p["value"] for p in kinds["Plot"]["paths"]] + [kinds["Table"]["topicPath"]]:
        topic, _, field = path.partition(".")
        assert topic in served and field in message, path
    assert kinds["Plot"]["paths"][0]["value"] == "/ei/progress.delivered"
    assert {row["method"] for row in message["shares"]} == {"foraging", "noise", "aggression", "repel"}


def test_view_command_serves_the_page_for_a_given_server():
    """``ei-forage view --connect ws://...``: the page, its script and a config naming
    that server; Ctrl-C ends it with status 0."""
    import urllib.request

    # started with SIGINT ignored, as a child of a process that ignores it inherits it
    # (once the suite's own state): Ctrl-C must stop it all the same
    p = subprocess.Popen(CLI + ["view", "--connect", "ws://127.0.0.1:9", "--listen", "0"],
                         stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    try:
        line = p.stderr.readline()
        page = re.search(r"open (http://\S+)", line).group(1)
        assert "view.js" in urllib.request.urlopen(page, timeout=10).read().decode()
        config = json.loads(urllib.request.urlopen(page + "config.json", timeout=10).read())
        assert config["ws"] == "ws://127.0.0.1:9" and set(config) == {"ws", "palette"}
        p.send_signal(signal.SIGINT)
        assert p.wait(30) == 0
    finally:
        if p.poll() is None:
            p.kill()
            p.wait(5)
