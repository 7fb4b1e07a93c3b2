"""``ei-forage sim --events``: one JSON line per closed event, self-consistent."""

import json
import subprocess
import sys
from collections import defaultdict

import pytest

from ei_coordination.config import LearningConfig


def run_events(tmp_path, *args):
    path = tmp_path / "events.jsonl"
    out = subprocess.run([sys.executable, "-m", "ei_sim.cli.main", "sim", "--events", str(path), "--json",
                          *args], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout), [json.loads(line) for line in path.read_text().splitlines()]


@pytest.mark.parametrize("selector, cost", [("ei", "known"), ("ei-nofuel", "unknown")])
def test_events_recompute_and_q_values_follow_the_rewards(tmp_path, selector, cost):
    summary, events = run_events(tmp_path, "--robots", "15", "--duration", "120",
                                 "--selector", selector, "--cost", cost, "--seed", "2")
    assert len(events) == summary["conflicts"] > 20
    lc = LearningConfig()
    for e in events:
        assert {"robot", "method", "start_s", "i_active", "i_passive", "c", "ei", "reward", "q"} <= e.keys()
        assert e["ei"] == pytest.approx((e["i_active"] + e["c"]) / (e["i_active"] + e["i_passive"]))
        assert e["reward"] == pytest.approx(-e["ei"])
        if selector == "ei-nofuel":
            assert e["c"] == 0.0
        else:
            assert e["c"] == pytest.approx(lc.fuel_weight * e["fuel"])
    # replay each robot's learner from its rewards
    by_robot = defaultdict(list)
    for e in events:
        by_robot[e["robot"]].append(e)
    for evs in by_robot.values():
        evs.sort(key=lambda e: e["index"])
        q = {m: lc.q_init for m in ("noise", "aggression", "repel")}
        for e in evs:
            q[e["method"]] += lc.rho * (e["reward"] - lc.gamma * q[e["method"]])
            assert e["q"] == pytest.approx(q)
    uses = defaultdict(int)
    for e in events:
        uses[e["method"]] += 1
    assert dict(uses) == {k: v for k, v in summary["method_uses"].items() if v}


@pytest.mark.parametrize("world, robots, rule", [("teambots", 39, "timeout"), ("teambots", 39, "resolved"),
                                               ("direct", 25, "timeout")])
def test_the_regime_fields_count_what_the_events_file_holds(tmp_path, world, robots, rule):
    """coordination_share, reconflict_share, timeout_share and the lock-in's
    decisions_per_robot_min, longest_event_s and long_event_share against a count made
    here from the events (seconds, not ticks: an independent path)."""
    summary, events = run_events(tmp_path, "--robots", str(robots), "--duration", "200",
                                 "--selector", "ei", "--world", world, "--seed", "4",
                                 "--set", f"robot.event_end={rule}")
    assert len(events) == summary["conflicts"] > 30
    active = sum(e["i_active"] for e in events)
    assert summary["coordination_share"] == pytest.approx(active / (robots * 200.0), abs=1e-6)
    assert summary["decisions_per_robot_min"] == pytest.approx(len(events) / (robots * 200.0 / 60.0),
                                                               abs=1e-6)
    assert summary["longest_event_s"] == pytest.approx(max(e["i_active"] for e in events), abs=1e-6)
    long = sum(e["i_active"] for e in events if e["i_active"] > 60.0)
    assert summary["long_event_share"] == pytest.approx(long / (robots * 200.0), abs=1e-6)
    if rule == "resolved":  # 39 robots jam: some event outlasts a minute under this rule
        assert summary["long_event_share"] > 0.0 and summary["longest_event_s"] > 60.0
    else:  # a decision at least every max_coordination_s
        assert summary["longest_event_s"] <= 10.0 and summary["long_event_share"] == 0.0
    last = {}
    for e in events:
        last[e["robot"]] = max(last.get(e["robot"], -1), e["index"])
    again = sum(1 for e in events if e["i_passive"] == 0 and e["index"] < last[e["robot"]])
    assert summary["reconflict_share"] == pytest.approx(again / len(events), abs=1e-6)
    timed = sum(1 for e in events if e["timeouts"] > 0)
    assert summary["timeout_share"] == pytest.approx(timed / len(events), abs=1e-6)
    if rule == "timeout":  # a timeout ends the event: one timeout at most
        assert {e["timeouts"] for e in events} <= {0, 1} and again > 0
    else:  # a pending conflict never ends an event, so none follows at once
        assert again == 0 and summary["reconflict_share"] == 0.0
