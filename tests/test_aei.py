"""The aligned EI (``aei``, ``aei-oracle``; docs/aei.md): the reward by hand from a
scripted conflict, the estimate equal to the oracle where the robot met stays in sight,
the refusal of the oracle on the ROS graph, the telemetry round trip, and (tier ``ros``)
``aei`` on the live graph: no robot subscribes to another's topics, and lockstep equals
the headless run."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from ei_coordination import aligned
from ei_coordination.config import ConfigError, from_mapping
from ei_coordination.controller import MEMORY, RobotBatch
from ei_coordination.ei import Timeline
from ei_coordination.selectors.aei import AEISelector, OracleSelector, _factory
from ei_coordination.selectors.registry import SelectorSpec, get, register
from ei_msgs_py import codecs
from ei_msgs_py.records import ConflictEvent, Method
from ei_sim.world.runner import run_trial

R, CLEAR, MAX = 0.57, 3, 100  # conflict range (m), clear ticks, timeout ticks


def _track(offsets_by_tick, start=10, restart=1):
    """The tracker of robot 0 armed at ``start`` against robot 1, then fed one
    observation per tick: ``{tick: [(id, x, y), ...]}`` (the robots robot 0 senses)."""
    records = np.zeros(1, dtype=MEMORY)
    aligned.arm(records, 0, 1, start)
    rec = records.view(np.recarray)[0]
    for tick in sorted(offsets_by_tick):
        rows = offsets_by_tick[tick]
        off = np.array([[x, y] for _, x, y in rows], dtype=float).reshape(-1, 2)
        ids = np.array([i for i, _, _ in rows], dtype=np.int64)
        aligned.track_one.py_func(tick, off, np.ones(len(rows), dtype=np.bool_), ids, rec,
                                  R * R, CLEAR, MAX, restart)
    return records[0]


def test_the_reward_of_a_scripted_conflict_by_hand():
    # robot 1 is 0.3 m away at the start (tick 10) and 0.4 m until tick 14; from tick 15
    # it is 1.0 m away (clear): clear for 3 ticks at tick 17, its active end.  At tick 25
    # robot 2 comes within 0.5 m of robot 1: robot 1's next event begins there.
    obs = {t: [(1, 0.4, 0.0)] for t in range(11, 15)}
    obs.update({t: [(1, 1.0, 0.0), (2, 3.0, 0.0)] for t in range(15, 25)})
    obs.update({t: [(1, 1.0, 0.0), (2, 1.5, 0.0)] for t in range(25, 30)})
    rec = _track(obs)
    assert (rec["tr_start"], rec["tr_end"], rec["tr_next"]) == (10, 17, 25)
    assert aligned.estimate(rec, 30) == pytest.approx((17 - 10) / (25 - 10))
    # robot 0's own event: active 10-14, next conflict at 30: EI = 4/20 (no costs)
    tl = Timeline(0, 0.1, 0.0)
    tl.start(10, 1, 100.0, Method.REPEL)
    tl.end_active(14, 100.0)
    ev = tl.start(30, 3, 100.0)
    ev.other_ei_estimate = aligned.estimate(rec, 30)
    sel = AEISelector("aei", rho=0.8, gamma=1.0, beta=0.1, q_init=0.0)
    sel.observe(ev)
    want = -(4 / 20 + 7 / 15)
    assert ev.ei == pytest.approx(0.2) and ev.other_ei == pytest.approx(7 / 15)
    assert ev.reward == pytest.approx(want)
    assert sel.q_values()[Method.REPEL.label] == pytest.approx(0.8 * want)  # Q + rho (R - gamma Q)


def test_the_tracker_stops_where_the_other_robot_leaves_sight_and_restarts_on_timeouts():
    # still close (active) when it leaves sight at tick 13: the active part ends there
    rec = _track({11: [(1, 0.4, 0.0)], 12: [(1, 0.4, 0.0)], 13: []})
    assert (rec["tr_end"], rec["tr_next"], rec["tr_phase"]) == (13, -1, aligned.LOST)
    assert aligned.estimate(rec, 23) == pytest.approx(3 / 13)
    # pending through a timeout: the manoeuvre restarts in the same event (paper's rule);
    # under event_end = "timeout" the event ends and the next begins on that tick
    obs = {t: [(1, 0.4, 0.0)] for t in range(11, 10 + MAX + 5)}
    rec = _track(obs)
    assert rec["tr_end"] == -1 and rec["tr_restart"] == 10 + MAX
    rec = _track(obs, restart=0)
    assert (rec["tr_end"], rec["tr_next"]) == (10 + MAX, 10 + MAX)
    assert aligned.estimate(rec, 10 + MAX + 5) == 1.0


def test_window_ei_clips_to_the_window():
    assert aligned.window_ei(-1, -1, -1, 50) == 0.0  # no event of the other robot
    assert aligned.window_ei(10, -1, -1, 50) == 1.0  # active to the window's end
    assert aligned.window_ei(10, 20, 90, 50) == pytest.approx(10 / 40)
    assert aligned.window_ei(10, 20, 30, 50, c=5.0) == pytest.approx(15 / 20)


class _NoiseOracle(OracleSelector):
    """The oracle with every robot on Noise (a method that completes on clearance)."""

    def choose(self, draw, tick, timeline):
        draw(), draw()
        return Method.NOISE


@pytest.fixture
def noise_oracle():
    """A selector of this test's own, registered for the test only."""
    from ei_coordination.selectors import registry

    spec = register(SelectorSpec("test-noise-oracle", _factory(_NoiseOracle, "test-noise-oracle"),
                                 label="test", tracks=True, oracle=True))
    yield spec
    registry._SPECS.pop(spec.name, None)


def _oracle_events(robots, seed, *, see_all):
    world = {"robot_sense_range": 10.0} if see_all else {}
    # docs/aei.md's conditions include the event rule the tracker was proven under
    # (resolved: a robot met that re-conflicts at once stays in its event)
    robot = {"conflict_fov_deg": 360.0, "event_end": "resolved"} if see_all else {}
    cfg = from_mapping({"robots": robots, "selector": "test-noise-oracle", "duration_s": 300,
                        "world": world, "robot": robot})
    return run_trial(cfg, seed).events


@pytest.mark.parametrize("robots,seed", [(6, 0), (10, 1)])
def test_the_estimate_equals_the_oracle_where_the_other_robot_stays_in_sight(robots, seed,
                                                                            noise_oracle):
    # docs/aei.md's conditions: every robot in sight of every other (a sensing range over
    # the arena's diagonal), a 360 deg detector, a method that completes on clearance
    events = _oracle_events(robots, seed, see_all=True)
    assert len(events) >= 10
    assert any(0.0 < e.other_ei < 1.0 for e in events)  # not only the trivial values
    for e in events:
        assert e.other_ei == e.other_ei_estimate, e.to_json()


def test_the_estimate_is_not_the_oracle_on_the_default_world(noise_oracle):
    # the control: out of sight, a 90 deg cone, third robots unseen: they differ
    events = _oracle_events(15, 0, see_all=False)
    assert sum(e.other_ei != e.other_ei_estimate for e in events) >= len(events) // 10 > 0


def test_aei_events_carry_their_other_ei_and_other_selectors_do_not():
    cfg = from_mapping({"robots": 10, "selector": "aei", "duration_s": 120})
    events = run_trial(cfg, 1).events
    assert events and all(e.other_ei is not None and e.other_ei_estimate is not None for e in events)
    assert all(e.reward == pytest.approx(-(e.ei + e.other_ei)) for e in events)
    assert all(e.other_ei == e.other_ei_estimate for e in events)  # aei uses its own estimate
    plain = run_trial(replace(cfg, selector="ei"), 1).events
    assert all(e.other_ei is None and "other_ei" not in e.to_json() for e in plain)
    again = ConflictEvent.from_json(events[0].to_json(), 0.1)
    assert again.other_ei == events[0].other_ei


def test_the_oracle_needs_the_whole_team_in_one_batch():
    cfg = from_mapping({"robots": 3, "selector": "aei-oracle"})
    with pytest.raises(ConfigError, match="headless runs only"):
        RobotBatch.create(cfg, [1], [np.random.default_rng(0)])
    assert get("aei-oracle").oracle and not get("aei").oracle and get("aei").tracks


def test_launch_refuses_the_oracle_with_one_line():
    p = subprocess.run([sys.executable, "-m", "ei_sim.cli.main", "launch", "--robots", "3",
                        "--selector", "aei-oracle", "--duration", "5"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    assert p.stderr.strip().count("\n") == 0 and "headless only" in p.stderr


def test_telemetry_carries_other_ei():
    cfg = from_mapping({"robots": 10, "selector": "aei", "duration_s": 120})
    events = run_trial(cfg, 1).events[:5]
    back = codecs.decode_telemetry(codecs.encode_telemetry(0, 7, events, total=5, selector="aei"))
    assert [e.other_ei for e in back.events] == [e.other_ei for e in events]
    plain = [replace(e, other_ei=None, other_ei_estimate=None) for e in events]
    back = codecs.decode_telemetry(codecs.encode_telemetry(0, 7, plain, total=5, selector="ei"))
    assert all(e.other_ei is None for e in back.events)
    assert b"other_ei" not in codecs.encode_telemetry(0, 7, plain, total=5, selector="ei")
    for bad in (float("inf"), -0.5):  # a stranger's table: refused, so dropped and counted
        junk = [replace(e, other_ei=bad) for e in events]
        with pytest.raises(codecs.CodecError, match="other_ei"):
            codecs.decode_telemetry(codecs.encode_telemetry(0, 7, junk, total=5, selector="aei"))


@pytest.mark.ros
def test_aei_on_the_graph_equals_headless_and_robots_listen_only_to_their_own(ros_domain):
    from ei_ros.process import spin_until
    from ei_msgs_py import topics
    from ei_sim.ros.graph import InProcessRun

    n, seed = 10, 1
    cfg = from_mapping({"robots": n, "selector": "aei", "duration_s": 60}).validate()
    graph = {}
    with InProcessRun(cfg, seed, domain_id=ros_domain) as run:
        assert spin_until(run.executor, lambda: run.sim.tick >= 5 or run.sim.finished,
                          timeout=60, context=run.context)
        for i in range(n):
            name = topics.robot_node_name(i)
            graph[i] = ({t for t, _ in run.sim.get_subscriber_names_and_types_by_node(name, "/")},
                        {t for t, _ in run.sim.get_publisher_names_and_types_by_node(name, "/")})
        assert run.run(timeout=180), run.sim.error
        summary, events = run.sim.summary, list(run.sim.events)
    ref = run_trial(cfg, seed)
    assert summary == ref.summary and ref.summary.conflicts > 0
    key = lambda e: (e.robot, e.index)  # noqa: E731
    assert [(key(e), e.other_ei) for e in sorted(events, key=key)] == \
        [(key(e), e.other_ei) for e in sorted(ref.events, key=key)]
    for i, (subs, pubs) in graph.items():
        assert subs <= {topics.observation(i), topics.CLOCK}, subs
        others = {t for t in pubs | subs if t.startswith("/robot_") and not t.startswith(f"/robot_{i}/")}
        assert not others, others


def test_the_game_shows_the_aligned_game_beside_the_ei_game(tmp_path, capsys):
    """A made-up trial whose EI game is a prisoner's dilemma: Noise (driving on) is
    cheapest for the robot that uses it, whatever the other does, so all-Noise is the EI
    game's only equilibrium; the pair's total EI is lowest when both repel.  The aligned
    game has all-Repel as an equilibrium, the EI game does not."""
    from ei_sim.experiments.game import empirical as emp
    from ei_sim.cli import game as game_cli

    # own method x other's method, in Method order (noise, aggression, repel)
    table = np.array([[0.70, 0.60, 0.20],
                      [0.80, 0.75, 0.40],
                      [0.90, 0.70, 0.30]])
    path = emp.write_events(tmp_path / "pd.jsonl", emp.synthetic_events(
        table, n_robots=10, n_rounds=200, seed=3, noise=0.05))
    rc = game_cli.main([str(path), "--json", "--rounds", "600", "--population", "40",
                        "--sweep-betas", "0.02", "--sweep-seeds", "1"])
    out = capsys.readouterr().out
    assert rc == 0
    import json
    a = json.loads(out)["aligned_game"]
    assert a["team_best"]["cells"] == [["repel", "repel"]]
    assert a["team_best_is_equilibrium"] == {"ei_game": [False], "aligned_game": [True]}
    by = {r["method"]: r for r in a["symmetric_pure"]}
    assert by["noise"]["ei_game"] and not by["noise"]["aligned_game"]
    assert by["repel"]["total_ei"] == pytest.approx(0.6, abs=0.05)
    rc = game_cli.main([str(path), "--rounds", "600", "--population", "40",
                        "--sweep-betas", "0.02", "--sweep-seeds", "1"])
    text = capsys.readouterr().out
    assert "Aligned game (beyond the paper" in text
    assert "an equilibrium of the EI game: no, of the aligned game: yes" in text
