"""The conflict-event rule (docs/world.md): a decision at every collision by default
(``robot.event_end = "timeout"``), the rule of 2026-12-20 kept by name (``resolved``), and
what counts as active time (``robot.active_until``).

A scripted conflict with exact ticks: robot 0 is held where it is with robot 1 0.5 m
ahead, so the conflict is pending every tick; Noise cannot finish (it needs the conflict
clear) and Repel cannot (it needs to move), so each reaches its timeout of L ticks."""

from __future__ import annotations

import csv
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from ei_coordination.config import TrialConfig, from_mapping, world_config
from ei_msgs_py.records import NO_METHOD, Method

from support.helpers import observation, polar

ROOT = Path(__file__).resolve().parents[1]
AHEAD = [(1, *polar(0.5, 0), 0.0)]


def _jammed(selector: str = "ei", **robot):
    """Controller and batch of robot 0 in the default world, EI greedy (beta 0) with
    Q = (noise -0.7, aggression -2, repel 0): it picks Repel first."""
    from ei_coordination.controller import Controller, RobotBatch

    cfg = world_config("teambots")
    cfg = replace(cfg, robots=2, selector=selector, robot=replace(cfg.robot, **robot),
                  learning=replace(cfg.learning, beta=0.0))
    ctrl = Controller(cfg)
    rb = RobotBatch.create(cfg, [0], [np.random.default_rng(3)])
    if selector == "ei":
        rb.selectors[0].learner.q[:] = [-0.7, -2.0, 0.0]
    chosen: list[tuple[int, Method]] = []
    choose = rb.selectors[0].choose

    def spy(draw, tick, timeline):
        m = choose(draw, tick, timeline)
        chosen.append((tick, m))
        return m

    rb.selectors[0].choose = spy
    return cfg, ctrl, rb, chosen


def test_the_default_is_a_decision_at_every_collision():
    assert TrialConfig().robot.event_end == "timeout"
    assert TrialConfig().robot.active_until == "manoeuvre"


def test_a_robot_jammed_past_its_methods_timeout_selects_again():
    """Each timeout ends the event (I_p = 0, EI = 1, reward -1) and the robot selects at
    once, learning from it: Repel, then Noise (Q(repel) fell to -0.8 below Noise's -0.7),
    then Repel again (Q(noise) fell to -0.94)."""
    cfg, ctrl, rb, chosen = _jammed()
    L = round(cfg.robot.max_coordination_s / cfg.world.dt)
    closed = []
    for t in range(100, 100 + 3 * L + 1):
        closed += ctrl.step(observation(tick=t, robots=AHEAD), rb)[1]
    assert chosen == [(100, Method.REPEL), (100 + L, Method.NOISE), (100 + 2 * L, Method.REPEL),
                      (100 + 3 * L, Method.NOISE)]
    assert [(e.start_tick, e.active_end_tick, e.next_start_tick, e.timeouts, e.method) for e in closed] == [
        (100, 100 + L, 100 + L, 1, Method.REPEL), (100 + L, 100 + 2 * L, 100 + 2 * L, 1, Method.NOISE),
        (100 + 2 * L, 100 + 3 * L, 100 + 3 * L, 1, Method.REPEL)]
    assert [e.ei for e in closed] == [1.0, 1.0, 1.0]
    assert [e.q for e in closed][-1] == pytest.approx({"noise": -0.94, "aggression": -2.0, "repel": -0.96})


def test_under_resolved_the_same_jam_is_one_event_and_one_decision():
    cfg, ctrl, rb, chosen = _jammed(event_end="resolved")
    L = round(cfg.robot.max_coordination_s / cfg.world.dt)
    closed = []
    for t in range(100, 100 + 3 * L + 1):
        closed += ctrl.step(observation(tick=t, robots=AHEAD), rb)[1]
    assert chosen == [(100, Method.REPEL)] and closed == []
    assert rb.coord.timeouts[0] == 3 and rb.coord.method[0] == Method.REPEL


def test_active_until_clear_ends_the_active_interval_when_the_conflict_clears():
    """Repel begins at tick 100 with the other robot ahead, which is gone from tick 101:
    under ``clear`` the active interval ends after ``clear_ticks`` clear ticks (tick
    100 + clear_ticks) while the manoeuvre goes on; under ``manoeuvre`` it ends with the
    manoeuvre.  The next conflict closes the event."""
    ends = {}
    for until in ("manoeuvre", "clear"):
        cfg, ctrl, rb, chosen = _jammed(selector="repel", active_until=until)
        assert ctrl.step(observation(tick=100, robots=AHEAD), rb)[1] == []
        t = 101
        while rb.coord.method[0] != NO_METHOD:  # the robot is held: Repel times out at 100 + L
            assert ctrl.step(observation(tick=t, robots=[]), rb)[1] == []
            t += 1
        (ev,) = ctrl.step(observation(tick=t + 5, robots=AHEAD), rb)[1]
        ends[until] = (ev.start_tick, ev.active_end_tick, ev.next_start_tick)
    L = round(cfg.robot.max_coordination_s / cfg.world.dt)
    assert ends["manoeuvre"] == (100, 100 + L, 100 + L + 6)
    assert ends["clear"] == (100, 100 + cfg.robot.clear_ticks, 100 + L + 6)


def _committed_rows(selector: str, robots: int, seeds: set[int]) -> list[dict[str, str]]:
    path = ROOT / "docs" / "results" / "resolved" / "fig2a" / "results.csv"
    with path.open() as f:
        return [r for r in csv.DictReader(f) if r["selector"] == selector and
                int(r["robots"]) == robots and int(r["seed"]) in seeds]


@pytest.mark.slow
@pytest.mark.parametrize("selector", ["noise", "aggression", "repel"])
def test_the_fixed_methods_deliver_the_same_under_either_rule(selector):
    """The committed rows of each fixed method (made under ``resolved``) re-run under the
    default rule to the same deliveries at every checkpoint: a timed-out method begins the
    same method again either way, drawing the same numbers.  Only the bookkeeping differs
    (the events, so the digest)."""
    from ei_sim.world.runner import run_trial

    rows = _committed_rows(selector, 15, {0, 1})
    assert len(rows) == 2 and all(r["robot.event_end"] == "resolved" for r in rows)
    for row in rows:
        cfg = from_mapping({"robots": 15, "selector": selector, "duration_s": 1200,
                            "checkpoints_s": [60, 120, 600, 1200],
                            "robot": {"event_end": "timeout"}})
        s = run_trial(cfg, int(row["seed"])).summary
        got = [s.pucks_delivered] + [s.delivered_at[k] for k in ("60", "120", "600", "1200")]
        want = [int(row[c]) for c in ("pucks_delivered", "delivered_at_60", "delivered_at_120",
                                      "delivered_at_600", "delivered_at_1200")]
        assert got == want, (selector, row["seed"])
        assert s.events_digest != row["events_digest"]  # the rule did change the events


def test_the_shipped_thresholds_follow_the_rule_and_the_home():
    from ei_msgs_py.worlds import thresholds_world

    assert thresholds_world("teambots", "forage") == "teambots"
    assert thresholds_world("teambots", "forage", "resolved") == "resolved"
    assert thresholds_world("teambots", "forage", "timeout", [0.5, 0.5]) == "centre"
    assert thresholds_world("teambots", "direct", "resolved") == "direct"


@pytest.mark.slow
def test_a_committed_acim_row_of_the_earlier_rule_reproduces(tmp_path):
    """The rule of 2026-12-20 keeps its ACIM thresholds (data/acim_thresholds_resolved.json):
    a committed ACIM row of docs/results/resolved/fig2a re-runs to the same CSV text, its
    config hash included (scripts/check_results.py)."""
    import subprocess
    import sys

    src = ROOT / "docs" / "results" / "resolved" / "fig2a" / "results.csv"
    with src.open() as f:
        rows = list(csv.reader(f))
    header = rows[0]
    row = next(r for r in rows[1:] if r[header.index("selector")] == "acim" and r[header.index("robots")] == "15")
    (tmp_path / "results.csv").write_text(",".join(header) + "\n" + ",".join(
        f'"{c}"' if "," in c else c for c in row) + "\n")
    out = subprocess.run([sys.executable, "scripts/check_results.py", "--all", str(tmp_path)], cwd=ROOT,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0 and "1 rows re-run, 1 identical, 0 different" in out.stdout, out.stdout
    assert "config hash" not in out.stdout


def test_every_committed_fixed_method_row_delivers_the_same_under_both_rules():
    """The committed Figure 2(a) under each rule (the same seeds): all 540 fixed-method rows
    deliver the same at every checkpoint (scripts/compare_rules.py), with more events
    under the default rule."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "scripts/compare_rules.py", "docs/results/resolved/fig2a",
                          "docs/results/fig2a"], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "540 fixed-method rows in both" in out.stdout and "different: 0" in out.stdout


@pytest.mark.parametrize("field, value", [("robot.active_until", "sideways"), ("robot.event_end", "never")])
def test_a_bad_rule_is_one_line_and_exit_2(field, value):
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "ei_sim.cli.main", "sim", "--robots", "3", "--duration", "5",
                          "--set", f"{field}={value}"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and out.stderr.count("\n") == 1 and field in out.stderr, out.stderr
    assert "Traceback" not in out.stderr
