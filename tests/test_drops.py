"""Every drop counted (issue 25): a robot's count of the observations it dropped (a
stranger's, malformed) rides in its final telemetry to the simulator, and from there
into ``/trial/diagnostics``, ``report`` and the launcher's warning, beside the
simulator's own counts (today's main counted them nowhere); the live server counts the
clients connected, not only those that subscribed ("1 client(s)" with more than 200)."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
CLI = [sys.executable, "-m", "ei_sim.cli.main"]
STRANGER = [sys.executable, str(ROOT / "tests" / "support" / "stranger.py")]


def test_robots_dropped_observations_reach_the_warning_diagnostics_and_report(ros_domain, tmp_path):
    bag = tmp_path / "run.mcap"
    stranger = subprocess.Popen(STRANGER + ["60", "1", "observations"], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(2.0)
        # in real time, so that the stranger (20 junk messages a second, once it has
        # discovered robot 1) is heard for the run's 8 s whatever the machine's load; a
        # lockstep run of the same length can end before discovery completes
        r = subprocess.run(CLI + ["launch", "--robots", "3", "--duration", "8", "--seed", "3",
                                  "-P", "1", "--domain-id", str(ros_domain), "--record", str(bag),
                                  "--realtime", "--json"],
                           capture_output=True, text=True, timeout=120)
    finally:
        stranger.kill()
        stranger.communicate()
    assert r.returncode == 0, r.stderr
    warning = next(line for line in r.stderr.splitlines() if "malformed messages dropped" in line)
    m = re.search(r"/robot_1/observation \(at the robot\) (\d+)", warning)
    assert m and int(m.group(1)) > 0, warning
    assert "/robot_0/observation (at the robot)" not in warning  # robot 0 heard none
    from ei_sim.bags.summary import read_run

    diag = read_run(bag).diagnostics
    assert diag["robots_dropped"] == {"/robot_1/observation": int(m.group(1))}
    rep = subprocess.run(CLI + ["report", str(bag), "--out", str(tmp_path / "rep")],
                         capture_output=True, text=True, timeout=120)
    assert rep.returncode == 0, rep.stderr
    assert f"messages dropped by the robots: /robot_1/observation {m.group(1)}" in rep.stderr


def test_the_live_server_counts_every_connected_client():
    """220 clients connect, one subscribes to everything, the others to nothing: 220."""
    from support.foxglove_client import FoxgloveClient

    from ei_msgs_py import codecs, topics
    from ei_sim.live.server import LiveServer

    srv = LiveServer("127.0.0.1", 0, topics.run_topics(3), codecs.dt_ns(0.1), ticks=10)
    clients = []
    try:
        clients = [FoxgloveClient(srv.url)] + [FoxgloveClient(srv.url, topics=["/none"])
                                              for _ in range(219)]
        end = time.monotonic() + 20
        while srv.stats()["clients"] < 220 and time.monotonic() < end:
            time.sleep(0.2)
        s = srv.stats()
        assert s["clients"] == 220 and s["subscribed"] == 1, s
        assert srv.describe().startswith("220 client(s) (1 subscribed)")
    finally:
        for c in clients:
            c.close()
        srv.close()
