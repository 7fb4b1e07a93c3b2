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


def test_the_default_layout_follows_the_cores():
    import os

    from ei_sim.ros.launch import SIM_SHARE, default_processes, default_sim_robots

    cores = len(os.sched_getaffinity(0))
    # one core is the simulator's process, which hosts robots too
    assert default_processes(200) == max(1, cores - 1) and default_processes(1) == 1
    # a little more than an even share in the simulator's process, at least one robot
    # left to each container, every robot there without containers
    assert default_sim_robots(39, 1) == int(SIM_SHARE * 39 / 2 + 0.5) == 24
    assert default_sim_robots(200, 3) == 63
    assert default_sim_robots(3, 3) == 0 and default_sim_robots(4, 3) == 1
    assert default_sim_robots(5, 0) == 5
