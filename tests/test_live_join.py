"""A viewer joining a run mid-way, and a replay a viewer controls (issue 24, item 7):
the latest state of the world (markers: arena, home, every robot's colour; poses;
progress; the run's settings on ``/ei/run``) at once on subscribing; pause, resume and
speed on ``replay --foxglove`` (the protocol's playback control request); ``replay
--foxglove --wait-for-viewer``.  The browser's side is ``test_view_browser.py``."""

from __future__ import annotations

import json
import secrets
import sys
import threading
import time
from pathlib import Path

import pytest

from ei_sim.live.playback import PlaybackClock

sys.path.insert(0, str(Path(__file__).parent))


# ------------------------------------------------------------------ the clock (pure)


class FakeTime:
    def __init__(self):
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_clock_reanchors_on_speed_and_pause():
    now = FakeTime()
    clock = PlaybackClock(2.0, now=now)
    assert clock.due(0) == 100.0 and clock.due(10**9) == 100.5  # 1 s recorded at 2x
    clock.position_ns = 10**9
    now.t = 100.5
    clock.set(rate=4.0)  # from here, a quarter of the recorded time
    assert clock.due(2 * 10**9) == pytest.approx(100.75)
    clock.set(paused=True)
    now.t = 200.0  # a long pause
    clock.set(paused=False)
    assert clock.due(2 * 10**9) == pytest.approx(200.25)  # the pause does not count
    clock.restart()
    assert clock.due(0) == 200.0  # a new pass starts at once


def test_paused_clock_holds_the_player():
    clock = PlaybackClock(1.0, paused=True)
    played = threading.Event()
    t = threading.Thread(target=lambda: (clock.wait(0), played.set()), daemon=True)
    t.start()
    assert not played.wait(0.4)  # held while paused
    clock.set(paused=False)
    assert played.wait(2.0)
    assert clock.position_ns == 0


# ------------------------------------------------------------------ over the protocol

pytest.importorskip("foxglove")
pytest.importorskip("websocket")
pytest.importorskip("rclpy")

from support.foxglove_client import FoxgloveClient  # noqa: E402
from support.helpers import wait_for as _wait  # noqa: E402
from test_live import LiveRun  # noqa: E402

from ei_msgs_py import codecs, topics  # noqa: E402
from ei_msgs_py.bag import open_bag  # noqa: E402
from ei_sim.live.server import PROGRESS_TOPIC, RUN_TOPIC  # noqa: E402


@pytest.fixture
def bag(tmp_path):
    from support.bagmaker import make_bag, small_config

    path = tmp_path / "run.mcap"
    make_bag(path, small_config(robots=4, duration_s=30.0), seed=3)
    return path


def test_paused_replay_and_a_viewer_joining_it(ros_domain, bag):
    """A controller pauses the replay mid-run; nothing more is played while paused; a
    viewer that joins then gets, from the join alone, the latest markers (arena, home,
    robots), poses, progress and the run's settings; resuming at 8x plays the rest."""
    run = LiveRun(["replay", str(bag), "--rate", "1", "--delay", "0", "--foxglove", "0"],
                  secrets.token_hex(6))
    control = late = None
    try:
        url = run.url()
        control = FoxgloveClient(url, [topics.ROBOT_POSES])
        _wait(lambda: len(control.topic(topics.ROBOT_POSES)) >= 20, 30, "20 ticks played")
        assert "playbackControl" in control.server_info["capabilities"]
        control.playback(paused=True)
        _wait(lambda: control.playback_states and control.playback_states[-1][0] == 1, 10,
              "the paused state")
        time.sleep(0.3)
        before = len(control.topic(topics.ROBOT_POSES))
        time.sleep(1.0)
        assert len(control.topic(topics.ROBOT_POSES)) == before  # paused: nothing played
        held_tick = codecs.header_stamp_ns(control.topic(topics.ROBOT_POSES)[-1][1])

        late = FoxgloveClient(url, [topics.MARKERS, topics.ROBOT_POSES, topics.PUCK_POSES,
                                    PROGRESS_TOPIC, RUN_TOPIC])
        wanted = (topics.MARKERS, topics.ROBOT_POSES, topics.PUCK_POSES, PROGRESS_TOPIC, RUN_TOPIC)
        _wait(lambda: all(late.topic(t) for t in wanted), 5, "the latest state at once")
        assert late.playback_states and late.playback_states[-1][0] == 1  # told it is paused
        assert len(control.topic(topics.ROBOT_POSES)) in (before, before + 1)  # a repeat at most

        control.playback(paused=False, speed=8.0)
        out, err = run.finish(60)
        assert run.p.returncode == 0, err
    finally:
        run.kill()
        for c in (control, late):
            if c is not None:
                c.close()
    recorded = {t: [] for t in wanted}
    for topic, _type, log_ns, data in open_bag(bag).iter_messages():
        if topic in recorded:
            recorded[topic].append((log_ns, bytes(data)))
    # the late viewer's first robots message is the held tick's, as recorded
    first_poses = late.topic(topics.ROBOT_POSES)[0]
    assert codecs.header_stamp_ns(first_poses[1]) == held_tick
    assert first_poses in recorded[topics.ROBOT_POSES]
    markers = late.topic(topics.MARKERS)[0]
    assert markers in recorded[topics.MARKERS]  # the bag's latest markers before the pause
    later = [t for t, _ in recorded[topics.MARKERS] if markers[0] < t <= held_tick]
    assert not later
    for ns in (b"arena\0", b"home\0", b"robots\0"):  # the namespaces, as CDR strings
        assert ns in markers[1], ns
    info = json.loads(late.topic(RUN_TOPIC)[0][1])
    assert (info["selector"], info["seed"], info["robots"], info["source"]) == ("ei", 3, 4, "replay")
    progress = json.loads(late.topic(PROGRESS_TOPIC)[0][1])
    assert sum(r["robots"] for r in progress["shares"]) == 4
    # after the resume, the whole bag was played (the controller got the join's repeat too)
    got = control.topic(topics.ROBOT_POSES)
    assert sorted(set(got)) == sorted(recorded[topics.ROBOT_POSES])
    assert len(got) == len(recorded[topics.ROBOT_POSES]) + 1
    assert "stopped" not in err


def test_launch_serves_its_settings_to_a_viewer(ros_domain):
    """``launch --foxglove``: ``/ei/run`` names the trial's selector and seed."""
    trial = ["--robots", "3", "--selector", "repel", "--duration", "20", "--seed", "11"]
    run = LiveRun(["launch", *trial, "--json", "--foxglove", "0"], secrets.token_hex(6))
    client = None
    try:
        client = FoxgloveClient(run.url(), [RUN_TOPIC])
        out, err = run.finish()
        assert run.p.returncode == 0, err
    finally:
        run.kill()
        if client is not None:
            client.close()
    info = json.loads(client.topic(RUN_TOPIC)[0][1])
    assert (info["selector"], info["seed"], info["robots"], info["source"]) == ("repel", 11, 3, "launch")


def test_replay_waits_for_a_viewer(ros_domain, bag):
    """``--wait-for-viewer``: nothing plays until a viewer is connected; it gets tick 0."""
    run = LiveRun(["replay", str(bag), "--rate", "8", "--delay", "0", "--foxglove", "0",
                   "--wait-for-viewer"], secrets.token_hex(6))
    client = None
    try:
        url = run.url()
        _wait(lambda: any("waiting for a viewer" in line for line in run.err), 20, "the wait line")
        time.sleep(1.5)
        assert run.p.poll() is None and not any("done" in line for line in run.err)
        client = FoxgloveClient(url, [topics.ROBOT_POSES])
        _, err = run.finish(60)
        assert run.p.returncode == 0, err
    finally:
        run.kill()
        if client is not None:
            client.close()
    stamps = [codecs.header_stamp_ns(d) for _, d in client.topic(topics.ROBOT_POSES)]
    assert stamps[0] == 0 and len(stamps) == 301  # from tick 0, every tick


def test_wait_for_viewer_needs_a_server(bag):
    import subprocess

    r = subprocess.run([sys.executable, "-m", "ei_sim.cli.main", "replay", str(bag),
                        "--wait-for-viewer"], capture_output=True, text=True, timeout=60)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and "Traceback" not in r.stderr
    assert "--wait-for-viewer needs --foxglove" in lines[0]
