"""Shared fixtures.  ROS isolation: a test that starts ROS 2 participants takes
``ros_domain``, which puts it in a free ROS domain of its own with localhost-only
discovery and, afterwards, removes the Fast DDS shared-memory files that appeared
during the test and that no live process uses (what its killed participants left)."""

from __future__ import annotations

import os

import pytest


@pytest.fixture
def ros_domain(monkeypatch):
    from ei_ros.dds import fastdds_segments, isolated_env, pick_domain_id, remove_segments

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
    from ei_ros.dds import fastdds_segments, remove_segments

    before = fastdds_segments()
    yield
    remove_segments(before)


# -- tiers (docs/architecture.md, "Tests"): markers by what a test needs ---------------------
#: modules whose tests start ROS 2 participants (or the launcher, replay, live server)
ROS_MODULES = {"test_ros_graph", "test_launch", "test_launch_scale", "test_live", "test_live_join",
               "test_replay", "test_hosts", "test_drops", "test_auth", "test_colcon"}
TIER_OF_MODULE = {"test_hosts_netns": "netns", "test_view_browser": "browser", "test_fuzz": "fuzz"}
#: pure tests of more than about a second (measured with ``pytest --durations``, 2026-12-20):
#: whole modules of trials, sweeps and command-line runs, and single tests elsewhere
SLOW_MODULES = {"test_density", "test_inputs_outputs", "test_sweep", "test_report", "test_cli",
                "test_events_file", "test_worlds", "test_checkpoints", "test_game_cli",
                "test_extending", "test_determinism", "test_committed_results", "test_acim"}
SLOW = {
    "tests/test_teambots_world.py::test_head_on_robots_stop_within_one_step_of_2r_and_stay[0.0-12-12]",
    "tests/test_grid.py::test_a_thousand_robot_trial_has_the_same_events_with_the_grid_as_with_all_pairs",
    "tests/test_grid.py::test_the_gripper_takes_the_same_puck_through_the_grid",
    "tests/test_mix.py::test_a_mix_runs_in_a_sweep_and_its_rows_name_it",
    "tests/test_packaging.py::test_wheel_builds_without_setuptools_warnings",
    "tests/test_plot_layout.py::test_no_flat_fuel_plot_without_costs_and_an_index",
    "tests/test_spec.py::test_unreachable_scheduler_fails_fast_with_exit_2",
    "tests/test_api.py::test_the_summary_is_sims",
    "tests/test_report_snapshot.py::test_end_snapshot_shows_the_robots_still_in_their_method",
    "tests/test_matching.py::test_bias_shrinks_with_the_learning_rate",
    "tests/test_recording.py::test_report_says_a_bag_is_cut_short_and_where",
    "tests/test_empirical.py::test_synthetic_trial_recovers_its_ei_table",
    "tests/test_layout.py::test_only_ros_subpackages_import_rclpy",
    "tests/test_core_imports.py::test_core_runs_a_trial_without_rclpy",
}


def pytest_configure(config):
    for name, what in (("ros", "starts ROS 2 participants (rclpy, DDS)"),
                       ("alone", "needs the machine to itself: it watches machine-wide state "
                                 "(/dev/shm), times the graph or starts many ROS processes at "
                                 "once; run in the serial tier"),
                       ("netns", "runs hosts in network namespaces (root, ip, nft)"),
                       ("browser", "drives headless Chromium"),
                       ("fuzz", "the seeded fuzz suite"),
                       ("slow", "a pure test of more than a few seconds (whole trials, sweeps)")):
        config.addinivalue_line("markers", f"{name}: {what}")
    # Under pytest-xdist each worker picks ROS domains (its tests' and their launchers') in
    # a slice of the launcher's range of its own, so that two tests running at once never
    # pick the same free domain before either has bound a port of it.
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    count = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1") or 1)
    if worker.startswith("gw") and worker[2:].isdigit() and count > 1:
        from ei_ros.dds import DOMAIN_RANGE_VARIABLE, domain_slice

        os.environ[DOMAIN_RANGE_VARIABLE] = domain_slice(int(worker[2:]), count)


def pytest_collection_modifyitems(config, items):
    for item in items:
        module = item.module.__name__.rpartition(".")[2]
        if module in TIER_OF_MODULE:
            item.add_marker(TIER_OF_MODULE[module])
        elif module in ROS_MODULES or "ros_domain" in getattr(item, "fixturenames", ()):
            item.add_marker("ros")
        if module in SLOW_MODULES or item.nodeid in SLOW:
            item.add_marker("slow")
