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
