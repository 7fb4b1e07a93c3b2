"""Shared fixtures.  ROS isolation: a test that starts ROS 2 participants takes
``ros_domain``, which puts it in a free ROS domain of its own with localhost-only
discovery and, afterwards, removes the Fast DDS shared-memory files that appeared
during the test and that no live process uses (what its killed participants left)."""

from __future__ import annotations

import os

import pytest


@pytest.fixture
def ros_domain(monkeypatch):
    from ei_sim.ros.dds import fastdds_segments, isolated_env, pick_domain_id, remove_segments

    domain = pick_domain_id()
    env = isolated_env(domain, dict(os.environ))  # the launcher's isolation, in this process
    for key in set(os.environ) - set(env):
        monkeypatch.delenv(key)
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    before = fastdds_segments()
    yield domain
    remove_segments(before)


@pytest.fixture(scope="session", autouse=True)
def no_shared_memory_left():
    """The whole run's net: Fast DDS shared-memory files that appeared during the test
    session and that no live process uses are removed at its end (the replay and report
    tests' recorded bags and replays run ROS 2 outside ``ros_domain``)."""
    from ei_sim.ros.dds import fastdds_segments, remove_segments

    before = fastdds_segments()
    yield
    remove_segments(before)


# -- tiers (docs/architecture.md, "Tests"): markers by what a test needs ---------------------
#: modules whose tests start ROS 2 participants (or the launcher, replay, live server)
ROS_MODULES = {"test_ros_graph", "test_launch", "test_launch_scale", "test_live", "test_live_join",
               "test_replay", "test_hosts", "test_drops", "test_auth", "test_colcon"}
TIER_OF_MODULE = {"test_hosts_netns": "netns", "test_view_browser": "browser", "test_fuzz": "fuzz"}
#: pure tests that take more than a few seconds (measured with --durations; docs/architecture.md)
SLOW: set[str] = set()


def pytest_configure(config):
    for name, what in (("ros", "starts ROS 2 participants (rclpy, DDS)"),
                       ("netns", "runs hosts in network namespaces (root, ip, nft)"),
                       ("browser", "drives headless Chromium"),
                       ("fuzz", "the seeded fuzz suite"),
                       ("slow", "a pure test of more than a few seconds (whole trials, sweeps)")):
        config.addinivalue_line("markers", f"{name}: {what}")


def pytest_collection_modifyitems(config, items):
    for item in items:
        module = item.module.__name__.rpartition(".")[2]
        if module in TIER_OF_MODULE:
            item.add_marker(TIER_OF_MODULE[module])
        elif module in ROS_MODULES or "ros_domain" in getattr(item, "fixturenames", ()):
            item.add_marker("ros")
        if item.nodeid in SLOW or module + ".py" in SLOW:
            item.add_marker("slow")
