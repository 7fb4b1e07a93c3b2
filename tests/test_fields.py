"""The observation's and telemetry's named fields (issue 24, item 11): each message
path ``ei_msgs_py.fields`` gives reads, from a recorded message's ``data``, the value
the decoder gives for that field, and docs/replay.md shows exactly that table."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from support.bagmaker import make_bag, small_config  # noqa: E402

from ei_msgs_py import fields, topics  # noqa: E402
from ei_msgs_py.bag import open_bag  # noqa: E402
from ei_msgs_py.codecs import decode_float64_array, decode_observation, decode_telemetry  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _index(path: str) -> int:
    return int(path.rsplit("[", 1)[1].rstrip("]"))


@pytest.fixture(scope="module")
def messages(tmp_path_factory):
    bag = tmp_path_factory.mktemp("f") / "run.mcap"
    make_bag(bag, small_config(robots=8, duration_s=40.0))
    obs, tel = [], []
    for topic, _type, _t, data in open_bag(bag).iter_messages():
        if topic == topics.observation(1):
            obs.append(bytes(data))
        elif topic.endswith("/telemetry"):
            tel.append(bytes(data))
    return obs, [t for t in tel if decode_telemetry(t).events]


def test_observation_paths_read_the_decoded_fields(messages):
    obs, _ = messages
    data = obs[len(obs) // 2]
    values = decode_float64_array(data)[2]
    o, _ = decode_observation(data)
    want = {"tick": o.tick, "robot_id": o.robot_id[0], "x": o.pose[0, 0], "y": o.pose[0, 1],
            "theta": o.pose[0, 2], "vx": o.velocity[0, 0], "vy": o.velocity[0, 1],
            "omega": o.velocity[0, 2], "fuel": o.fuel[0], "carrying": float(o.carrying[0]),
            "home_dx": o.home[0, 0], "home_dy": o.home[0, 1],
            "pucks_seen": o.puck_offset.shape[1], "robots_seen": o.robot_offset.shape[1]}
    for name, value in want.items():
        path = fields.observation_path(1, name)
        assert path.startswith("/robot_1/observation.data[")
        assert values[_index(path)] == pytest.approx(value), name
    assert o.robot_id[0] == 1


def test_telemetry_paths_read_the_first_event(messages):
    _, tel = messages
    assert tel, "no telemetry with events in the bag"
    data = tel[0]
    values = decode_float64_array(data)[2]
    t = decode_telemetry(data)
    e = t.events[0]
    assert fields.telemetry_path(t.robot, "tick").startswith(f"/robot_{t.robot}/telemetry.data[")
    for name, value in {"event0.robot": e.robot, "event0.method": int(e.method),
                        "event0.start_tick": e.start_tick, "event0.ei": e.ei,
                        "event0.c": e.c, "events": len(t.events)}.items():
        assert values[_index(fields.telemetry_path(t.robot, name))] == pytest.approx(value, nan_ok=True), name


def test_docs_show_the_table():
    assert fields.table(0) in (ROOT / "docs" / "replay.md").read_text()
