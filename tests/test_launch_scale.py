"""The ROS 2 graph at 200 robots (issue 16): a lockstep launch of a 200-robot world at the
paper's density, its robots split over the default number of processes (one per core),
prints exactly what the headless ``ei-forage sim`` prints, and leaves nothing behind."""

from __future__ import annotations

import subprocess

import pytest

pytest.importorskip("rclpy")

from test_launch import CLI, _env, _wait_gone, token  # noqa: E402,F401  (the fixture)


def test_two_hundred_robots_in_lockstep_equal_the_headless_run(token):  # noqa: F811
    trial = ["--robots", "200", "--density", "paper", "--selector", "ei", "--duration", "8",
             "--seed", "9", "--json"]
    out = subprocess.run(CLI + ["launch"] + trial, env=_env(token), capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    sim = subprocess.run(CLI + ["sim"] + trial, capture_output=True, text=True, timeout=300)
    assert sim.returncode == 0, sim.stderr
    assert '"robots": 200' in sim.stdout and '"conflicts": 0' not in sim.stdout
    assert out.stdout == sim.stdout
    assert _wait_gone(token) == []


def test_the_default_processes_follow_the_cores():
    import os

    from ei_sim.ros.launch import default_processes

    cores = len(os.sched_getaffinity(0))
    assert default_processes(200) == cores and default_processes(1) == 1
