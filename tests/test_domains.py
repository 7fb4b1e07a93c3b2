"""The ROS domain a launcher picks: in ``EI_FORAGING_DOMAIN_RANGE`` when set (the test
suite gives each pytest-xdist worker a slice of its own), a malformed value one line."""

from __future__ import annotations

import os
import random
import subprocess
import sys

import pytest

from ei_ros.dds import (DOMAIN_RANGE, DOMAIN_RANGE_VARIABLE, domain_range, domain_slice,
                        pick_domain_id)


def test_the_range_is_the_variables_else_the_default(monkeypatch):
    monkeypatch.delenv(DOMAIN_RANGE_VARIABLE, raising=False)
    assert domain_range() == DOMAIN_RANGE
    assert domain_range({DOMAIN_RANGE_VARIABLE: " 160-171 "}) == (160, 171)
    monkeypatch.setenv(DOMAIN_RANGE_VARIABLE, "200-200")
    assert domain_range() == (200, 200)


@pytest.mark.parametrize("text", ["", "160", "160-", "a-b", "171-160", "0-233", "-1-5", "1.5-3"])
def test_a_malformed_range_names_the_variable(text):
    with pytest.raises(ValueError, match=DOMAIN_RANGE_VARIABLE):
        domain_range({DOMAIN_RANGE_VARIABLE: text})


def test_picks_stay_inside_the_range(monkeypatch):
    monkeypatch.setenv(DOMAIN_RANGE_VARIABLE, "180-189")  # (a domain in use is never picked)
    picks = {pick_domain_id(rng=random.Random(s)) for s in range(200)}
    assert picks <= set(range(180, 190)) and len(picks) > 1


def test_this_worker_picks_in_a_slice_of_its_own():
    """tests/conftest.py: under pytest-xdist the worker's slice is in the environment its
    launchers inherit, and the slices of two workers do not overlap."""
    worker = os.environ.get("PYTEST_XDIST_WORKER")
    count = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1") or 1)
    if worker is None or count < 2:
        assert os.environ.get(DOMAIN_RANGE_VARIABLE) is None
        return
    assert os.environ[DOMAIN_RANGE_VARIABLE] == domain_slice(int(worker[2:]), count)


@pytest.mark.parametrize("count", [1, 2, 3, 8, 83])
def test_slices_are_disjoint_non_empty_and_inside_the_range(count):
    ranges = [domain_range({DOMAIN_RANGE_VARIABLE: domain_slice(k, count)}) for k in range(count)]
    ids = [d for lo, hi in ranges for d in range(lo, hi + 1)]
    assert all(lo <= hi for lo, hi in ranges) and len(ids) == len(set(ids))
    assert DOMAIN_RANGE[0] <= min(ids) and max(ids) <= DOMAIN_RANGE[1]


@pytest.mark.parametrize("index,count", [(2, 2), (-1, 2), (0, 84)])
def test_no_such_slice(index, count):
    with pytest.raises(ValueError):
        domain_slice(index, count)


def test_the_launcher_says_so_in_one_line_and_exits_2():
    env = dict(os.environ, **{DOMAIN_RANGE_VARIABLE: "240-250"})
    r = subprocess.run([sys.executable, "-m", "ei_sim.cli.main", "launch", "--robots", "2",
                        "--duration", "5"], env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert DOMAIN_RANGE_VARIABLE in r.stderr and "240-250" in r.stderr and "Traceback" not in r.stderr
