"""scripts/mechanism.py (docs/mechanism.md): its tables count what the trials' events hold."""

from __future__ import annotations

import math

import pytest

from support.helpers import load_script

mechanism = load_script("mechanism")


def test_the_tables_count_the_events_of_the_trials():
    from ei_coordination.config import from_mapping
    from ei_sim.world.runner import run_trial

    results = [mechanism.one_trial(("timeout", "ei", 15, seed, 120.0)) for seed in (0, 1)]
    ev_rows, pair_rows = mechanism.reduce(results)
    trials = [run_trial(from_mapping({"robots": 15, "selector": "ei", "duration_s": 120.0}), s)
              for s in (0, 1)]
    events = [e for t in trials for e in t.events]
    assert sum(r["events"] for r in ev_rows) == len(events)
    assert math.isclose(sum(r["share_of_events"] for r in ev_rows), 1.0)
    for r in ev_rows:
        mine = [e for e in events if e.method.label == r["method"]]
        assert r["events"] == len(mine)
        assert r["i_a_mean"] == pytest.approx(sum(e.i_active for e in mine) / len(mine))
        assert r["timeout_ended_share"] == pytest.approx(sum(e.timeouts > 0 for e in mine) / len(mine))
        assert r["decisions_per_robot_min"] == pytest.approx(
            sum(t.summary.decisions_per_robot_min for t in trials) / 2)
    # every pair is an event of a robot whose partner has an event ending at its start or later
    assert 0 < sum(r["pairs"] for r in pair_rows) <= len(events)


def test_bad_flags_are_one_line_and_exit_2(capsys):
    import sys

    argv = sys.argv
    sys.argv = ["mechanism.py", "--sizes", "x", "--out", "/tmp/never"]
    try:
        assert mechanism.main() == 2
    finally:
        sys.argv = argv
    assert capsys.readouterr().err.count("\n") == 1
