"""The ROS 2 node graph in one process: simulator, robots and recorder on one executor.

Equivalence with the headless runner, the recorded bag (counts, sim-time stamps,
telemetry; read back with our reader and with the mcap package's own reader and
mcap_ros2's decoder), the no-communication graph check, the dead-robot timeout and
the real-time mode.  Short trials with few robots: the whole module takes ~20 s.
"""

from __future__ import annotations

import json
import time

import pytest

pytest.importorskip("rclpy")

from ei_coordination.config import TrialConfig  # noqa: E402
from ei_msgs_py import codecs, topics  # noqa: E402
from ei_msgs_py.bag import open_bag  # noqa: E402
from ei_ros.process import spin_until  # noqa: E402
from ei_ros.dds import fastdds_segments, pick_domain_id, remove_segments  # noqa: E402
from ei_sim.ros.graph import InProcessRun  # noqa: E402
from ei_sim.world.runner import run_trial  # noqa: E402
from ei_sim.world.summary import events_digest  # noqa: E402

N, DURATION, SEED = 8, 30.0, 2  # 8 robots: 5 conflicts in 30 s (the forage world coordinates loosely)
CFG = TrialConfig(robots=N, selector="ei", duration_s=DURATION).validate()


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """One recorded lockstep run (module-wide; isolated in its own ROS domain)."""
    bag = tmp_path_factory.mktemp("graph") / "run.mcap"
    with pytest.MonkeyPatch.context() as mp:
        domain = pick_domain_id()
        mp.setenv("ROS_DOMAIN_ID", str(domain))
        mp.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        before = fastdds_segments()
        graph = {}
        with InProcessRun(CFG, SEED, record=str(bag), domain_id=domain) as run:
            # the graph while the trial runs: which node subscribes / publishes what
            assert spin_until(run.executor, lambda: run.sim.tick >= 5 or run.sim.finished,
                              timeout=60, context=run.context)
            for i in range(N):
                name = topics.robot_node_name(i)
                graph[i] = (
                    {t for t, _ in run.sim.get_subscriber_names_and_types_by_node(name, "/")},
                    {t for t, _ in run.sim.get_publisher_names_and_types_by_node(name, "/")})
            assert run.run(timeout=120), run.sim.error
            result = dict(summary=run.sim.summary, dead=set(run.sim.dead),
                          lost=dict(run.sim.telemetry_lost), counts=dict(run.recorder.counts),
                          events=list(run.sim.events))
        remove_segments(before)
    return bag, result, graph


def test_lockstep_in_process_equals_headless(recorded):
    _, result, _ = recorded
    ref = run_trial(CFG, SEED).summary
    assert result["summary"] == ref
    assert result["dead"] == set() and result["lost"] == {}
    assert ref.conflicts > 0 and ref.pucks_delivered > 0


def test_no_robot_subscribes_to_another_robots_topics(recorded):
    _, _, graph = recorded
    for i, (subs, pubs) in graph.items():
        assert topics.observation(i) in subs
        assert subs <= {topics.observation(i), topics.CLOCK}, subs
        assert {topics.command(i), topics.telemetry(i)} <= pubs
        others = {t for t in pubs | subs if t.startswith("/robot_") and not t.startswith(f"/robot_{i}/")}
        assert not others, others
        assert pubs <= {topics.command(i), topics.telemetry(i), "/parameter_events", "/rosout"}


def test_bag_counts_stamps_and_telemetry(recorded):
    bag_path, result, _ = recorded
    ticks = CFG.ticks
    bag = open_bag(bag_path)
    assert bag.indexed and not bag.truncated
    counts = {t: c for t, (_, c) in bag.topics().items()}
    assert counts == result["counts"]
    assert counts[topics.CLOCK] == ticks + 1
    assert counts[topics.ROBOT_POSES] == counts[topics.PUCK_POSES] == ticks + 1
    assert counts[topics.MARKERS] == len({k for k in range(ticks) if k % 5 == 0} | {ticks})
    assert counts[topics.SUMMARY] == 1
    for i in range(N):
        assert counts[topics.observation(i)] == ticks + 1  # every tick, and the final one
        assert counts[topics.command(i)] == ticks
        assert counts[topics.telemetry(i)] >= 1
    # sim-time log times: strictly increasing per per-tick topic, never decreasing elsewhere
    last: dict[str, int] = {}
    period = codecs.dt_ns(CFG.world.dt)
    events = []
    finals = set()
    for m in bag.iter_messages():
        prev = last.get(m.topic)
        if prev is not None:
            if m.topic.endswith(("/observation", "/command")) or m.topic == topics.CLOCK:
                assert m.log_time_ns > prev, m.topic
            else:
                assert m.log_time_ns >= prev, m.topic
        last[m.topic] = m.log_time_ns
        assert 0 <= m.log_time_ns <= ticks * period
        if m.topic.endswith("/telemetry"):
            t = codecs.decode_telemetry(m.data)
            events += t.events
            if t.final:
                finals.add(t.robot)
                assert t.total == sum(1 for e in events if e.robot == t.robot)
        if m.topic.endswith("/command"):
            assert m.log_time_ns == codecs.header_stamp_ns(m.data)
    assert finals == set(range(N))  # every robot's telemetry, to its final message
    summary = json.loads(codecs.decode_string(next(bag.iter_messages(topics.SUMMARY)).data))
    assert summary == result["summary"].to_dict()  # the latched message is the summary's JSON
    assert events_digest(events) == summary["events_digest"] and len(events) == summary["conflicts"]
    meta = bag.rosbag2_metadata()
    assert meta["message_count"] == sum(counts.values())
    assert json.loads(meta["custom_data"]["ei.config"])["robots"] == N


def test_bag_opens_with_the_mcap_reader_and_mcap_ros2_decoder(recorded):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    bag_path, result, _ = recorded
    with open(bag_path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        assert header.profile == "ros2"
        summary = reader.get_summary()
        for ch in summary.channels.values():
            schema = summary.schemas[ch.schema_id]
            assert schema.encoding == "ros2msg" and ch.message_encoding == "cdr"
            assert "MSG: " in schema.data.decode() or schema.name == "std_msgs/msg/String"
            assert "reliability: reliable" in ch.metadata["offered_qos_profiles"]
        n = 0
        kinds = set()
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            n += 1
            kinds.add(schema.name)
            if channel.topic == topics.ROBOT_POSES:
                assert len(decoded.poses) == N
            elif channel.topic.endswith("/command"):
                assert decoded.header.frame_id.endswith("/base_link")
            elif channel.topic == topics.MARKERS:
                assert [m.ns for m in decoded.markers][:2] == ["arena", "home"]
        assert n == sum(result["counts"].values())
        assert kinds == {"rosgraph_msgs/msg/Clock", "geometry_msgs/msg/PoseArray",
                         "visualization_msgs/msg/MarkerArray", "std_msgs/msg/String",
                         "std_msgs/msg/Float64MultiArray", "geometry_msgs/msg/TwistStamped"}
        assert any(r.name == "rosbag2" for r in reader.iter_metadata())


def test_single_threaded_executor_is_equivalent_too(ros_domain):
    cfg = TrialConfig(robots=2, selector="rnd", duration_s=10.0).validate()
    with InProcessRun(cfg, 3, executor="single", domain_id=ros_domain, sim_time=False) as run:
        assert run.run(timeout=60), run.sim.error
        assert run.sim.summary == run_trial(cfg, 3).summary


def test_a_silent_robot_is_declared_dead_and_the_run_goes_on(ros_domain):
    cfg = TrialConfig(robots=3, selector="repel", duration_s=8.0).validate()
    with InProcessRun(cfg, 2, domain_id=ros_domain, dead_timeout_s=1.0) as run:
        assert spin_until(run.executor, lambda: run.sim.tick >= 20, timeout=60, context=run.context)
        victim = run.robots[1]
        run.executor.remove_node(victim)  # robot 1 stops answering at once
        t = time.monotonic()
        assert run.run(timeout=60), run.sim.error
        assert run.sim.dead == {1}
        assert time.monotonic() - t >= 1.0
        assert run.sim.summary.robots == 3 and run.sim.state == "done"
        # from its death on robot 1 gets zero commands
        assert run.sim.v[1] == 0.0 and run.sim.w[1] == 0.0 and run.sim.method[1] == -1
        # and it is not waited for at the end
        assert 1 not in run.sim.missing_final


@pytest.mark.alone  # times the graph against the wall clock
def test_realtime_mode_runs_at_the_control_rate(ros_domain):
    cfg = TrialConfig(robots=2, selector="ei", duration_s=2.0).validate()
    with InProcessRun(cfg, 1, mode="realtime", domain_id=ros_domain) as run:
        assert run.run(timeout=60), run.sim.error
        assert run.sim.state == "done"
        assert 0.9 * cfg.duration_s <= run.sim.wall_s <= 3 * cfg.duration_s
        assert set(run.sim.summary.to_dict()) == set(run_trial(cfg, 1).summary.to_dict())


def test_config_fields_are_ros_parameters_under_their_dotted_names(ros_domain):
    import rclpy
    from rclpy.parameter import Parameter

    from ei_coordination.config import ConfigError
    from ei_coordination.ros.parameters import trial_parameters
    from ei_coordination.ros.robot_node import RobotNode

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    try:
        base = trial_parameters(CFG, 3)
        node = RobotNode(1, context=context, parameter_overrides=base + [
            Parameter("learning.rho", value=0.5), Parameter("checkpoints_s", value=[5.0, 10.0]),
            Parameter("selector", value="rnd")])
        assert node.cfg.learning.rho == 0.5 and node.cfg.checkpoints_s == (5.0, 10.0)
        assert node.cfg.selector == "rnd" and node.cfg.robots == N
        assert node.get_parameter("world.arena_size").value == CFG.world.arena_size
        node.destroy_node()
        with pytest.raises(ConfigError, match="learning.rho"):
            RobotNode(2, context=context, parameter_overrides=base + [
                Parameter("learning.rho", value=1)])  # an int where a float belongs
        with pytest.raises(ConfigError, match="robot_id"):
            RobotNode(N, context=context, parameter_overrides=base)
    finally:
        context.try_shutdown()


def _twist_bytes(stamp_ns: int, **fields: float) -> bytes:
    """A TwistStamped as our codec writes it, with any of its six doubles replaced."""
    import struct

    from ei_msgs_py.records import Command

    frame = topics.robot_frame(1)
    data = bytearray(codecs.encode_command(Command.zeros(1), 0, stamp_ns, frame))
    rel = 12 + len(frame.encode()) + 1
    rel += (-rel) % 8
    at = 4 + rel
    order = ("vx", "vy", "grip", "signal", "method", "wz")
    values = list(struct.unpack_from("<6d", data, at))
    for k, v in fields.items():
        values[order.index(k)] = v
    struct.pack_into("<6d", data, at, *values)
    return bytes(data)


def test_a_stranger_with_malformed_messages_changes_nothing(ros_domain):
    """Issue 14's strangers, the malformed kind: NaN and out-of-range commands stamped with
    the tick being collected, short, NaN and far-future observations.  Each is dropped and
    counted; no process dies; the run equals the headless one exactly."""
    import struct

    import rclpy

    from ei_msgs_py.qos import COMMAND, STREAM, to_rclpy
    from ei_sim.world.runner import build

    # 60 s of sim time: the lockstep graph runs a 3-robot tick in about a millisecond, so
    # the trial is open for about half a second of wall time, some 25 of the stranger's
    # 20 ms rounds (it needs 2-4); 6 s gave it 3 rounds on an idle machine, some before
    # the run started
    cfg = TrialConfig(robots=3, selector="ei", duration_s=60.0).validate()
    with InProcessRun(cfg, 4, domain_id=ros_domain) as run:
        stranger = rclpy.create_node("stranger", context=run.context)
        cmd_pub = stranger.create_publisher(topics.message_class(topics.TWIST_TYPE),
                                            topics.command(1), to_rclpy(COMMAND))
        arr_t = topics.message_class(topics.ARRAY_TYPE)
        obs_pub = stranger.create_publisher(arr_t, topics.observation(2), to_rclpy(STREAM))
        period = codecs.dt_ns(cfg.world.dt)
        nan = float("nan")
        world, sensors, *_ = build(cfg, 4)  # a well-formed observation of robot 2, to spoil
        good_obs = codecs.encode_observations(sensors.observe(world), final=False, rows=[2])[0]
        n_values = (len(good_obs) - codecs.OBS_DATA_OFFSET) // 8

        def attack():
            stamp = run.sim.tick * period
            for bad in (dict(vx=nan), dict(wz=float("inf")), dict(method=nan), dict(method=7.0),
                        dict(grip=0.5), dict(grip=nan), dict(signal=-3.0), dict(vx=1e300)):
                cmd_pub.publish(_twist_bytes(stamp, **bad))
            cmd_pub.publish(b"\x00\x01\x00\x00" + b"\x00" * 8)  # too short
            msg = arr_t()
            msg.data = [1.0, 2.0]  # no ei_observation layout
            obs_pub.publish(msg)
            for head in ([1e9, 0, 2], [nan, 0, 2], [1.0, 0, 5]):  # far future, NaN, not robot 2's
                data = bytearray(good_obs)
                struct.pack_into("<3d", data, len(data) - 8 * n_values, *head)
                obs_pub.publish(bytes(data))

        _run_beside(run, stranger, attack)
        assert run.sim.summary == run_trial(cfg, 4).summary
        assert run.sim.dropped.get(topics.command(1), 0) >= 8
        assert run.robots[2].dropped >= 4 and run.sim.dead == set()


def _run_beside(run, stranger, attack) -> None:
    """The run to its end with ``stranger`` calling ``attack`` every 20 ms on its executor."""
    stranger.create_timer(0.02, attack)
    run.executor.add_node(stranger)
    try:
        assert run.run(timeout=90), run.sim.error
    finally:
        run.executor.remove_node(stranger)
        stranger.destroy_node()


def test_a_stranger_with_well_formed_messages_changes_nothing(ros_domain, tmp_path, capfd):
    """Well-formed commands on a robot's topic (the tick asked for, every field in range),
    observations to a robot and telemetry for a robot, from a node that is not of this run:
    they lack the run token, so they are dropped and counted, the run is not mistaken for
    a second one, and the result is the headless one exactly."""
    import rclpy

    from ei_msgs_py.qos import COMMAND, STREAM, TELEMETRY, to_rclpy
    from ei_msgs_py.records import Command, ConflictEvent, Method
    from ei_sim.world.runner import build

    # 60 s of sim time: the lockstep graph runs a 3-robot tick in about a millisecond, so
    # the trial is open for about half a second of wall time, some 25 of the stranger's
    # 20 ms rounds (it needs 2-4); 6 s gave it 3 rounds on an idle machine, some before
    # the run started
    cfg = TrialConfig(robots=3, selector="ei", duration_s=60.0).validate()
    bag = tmp_path / "stranger.mcap"
    with InProcessRun(cfg, 4, domain_id=ros_domain, record=str(bag)) as run:
        assert run.run_token != 0
        stranger = rclpy.create_node("stranger", context=run.context)
        twist_t = topics.message_class(topics.TWIST_TYPE)
        arr_t = topics.message_class(topics.ARRAY_TYPE)
        cmd_pub = stranger.create_publisher(twist_t, topics.command(0), to_rclpy(COMMAND))
        tel_pub = stranger.create_publisher(arr_t, topics.telemetry(1), to_rclpy(TELEMETRY))
        obs_pub = stranger.create_publisher(arr_t, topics.observation(2), to_rclpy(STREAM))
        period = codecs.dt_ns(cfg.world.dt)
        world, sensors, *_ = build(cfg, 4)
        full_speed = Command.zeros(1)
        full_speed.v[:] = cfg.world.max_speed
        fake = ConflictEvent(robot=1, index=0, method=Method.REPEL, other=0, start_tick=0,
                             active_end_tick=1, next_start_tick=2, fuel=0.0, c=0.0, dt=0.1,
                             ei=0.5, reward=-0.5)

        def attack():
            tick = run.sim.tick
            for token in (0, run.run_token + 1):  # none, and another run's
                cmd_pub.publish(codecs.encode_command(full_speed, 0, tick * period,
                                                      topics.robot_frame(0), token))
                tel_pub.publish(codecs.encode_telemetry(1, tick, [fake], total=1, selector="ei",
                                                        token=token))
                obs = sensors.observe(world)
                obs.tick = tick
                obs_pub.publish(codecs.encode_observations(obs, rows=[2], token=token)[0])

        _run_beside(run, stranger, attack)
        assert not run.sim.collision
        assert run.sim.summary == run_trial(cfg, 4).summary
        assert run.sim.dropped.get(topics.command(0), 0) >= 4
        assert run.sim.dropped.get(topics.telemetry(1), 0) >= 4
        assert run.robots[2].dropped >= 4 and run.sim.dead == set()
        dropped = dict(run.sim.dropped)
    # the bag says what was dropped (/trial/diagnostics), and the report says it
    from ei_sim.bags.summary import read_run
    from ei_sim.cli.main import main as cli_main

    assert read_run(bag).diagnostics["dropped"] == dropped
    assert cli_main(["report", str(bag), "--no-plots", "--out", str(tmp_path / "r")]) == 0
    err = capfd.readouterr().err
    assert f"{topics.command(0)} {dropped[topics.command(0)]}" in err and "dropped by the simulator" in err


def test_the_bag_gets_a_dead_robots_events_from_the_simulator(ros_domain, tmp_path):
    """A robot killed right after publishing telemetry can reach the simulator and not the
    recorder (its dead writer repairs nothing; seen in 1 of 6 killed-container runs): the
    simulator publishes every event it received from a robot it declared dead on
    /trial/dead_telemetry, and the bag reader merges it with the robot's own stream."""
    from ei_msgs_py.bag import open_bag
    from ei_sim.bags.summary import read_run, recompute_summary

    from dataclasses import replace

    from ei_coordination.config import world_config

    # the direct world: robot 1 meets a conflict within seconds (plumbing, not the world)
    cfg = replace(world_config("direct"), robots=5, selector="repel", duration_s=60.0).validate()
    bag = tmp_path / "dead.mcap"
    with InProcessRun(cfg, 2, domain_id=ros_domain, dead_timeout_s=1.0, record=str(bag)) as run:
        assert spin_until(run.executor, lambda: any(e.robot == 1 for e in run.sim.events),
                          timeout=60, context=run.context)
        run.executor.remove_node(run.robots[1])  # robot 1 stops answering at once
        assert run.run(timeout=60), run.sim.error
        assert run.sim.dead == {1}
        received = sorted((e.robot, e.index) for e in run.sim.events if e.robot == 1)
        summary = run.sim.summary
    assert received  # robot 1 had events before it fell silent
    copies = [codecs.decode_telemetry(m.data) for m in open_bag(bag).iter_messages([topics.DEAD_TELEMETRY])]
    assert [(t.robot, t.final, t.total) for t in copies] == [(1, True, len(received))]
    assert sorted((e.robot, e.index) for e in copies[0].events) == received
    assert recompute_summary(read_run(bag)) == summary


def test_the_reader_fills_a_dead_robots_lost_telemetry_from_the_simulators_copy(tmp_path):
    from ei_msgs_py.records import ConflictEvent, Method
    from ei_sim.bags.summary import _events

    def ev(k):
        return ConflictEvent(robot=1, index=k, method=Method.REPEL, other=0, start_tick=10 * k,
                             active_end_tick=10 * k + 2, next_start_tick=10 * k + 5, fuel=0.0,
                             c=0.0, dt=0.1, ei=0.5, reward=-0.5)
    own = [codecs.encode_telemetry(1, 10 * k, [ev(k)], total=k + 1, selector="repel") for k in range(3)]
    copy = codecs.encode_telemetry(1, 50, [ev(k) for k in range(5)], total=5, selector="repel",
                                   final=True)
    notes: list[str] = []
    events, _ = _events(own, notes)  # the recorder missed events 3 and 4
    assert len(events) == 3
    notes = []
    events, _ = _events(own + [copy], notes)
    assert [e.index for e in events] == [0, 1, 2, 3, 4] and not notes


def test_robot_nodes_of_a_process_share_one_clock_subscription(ros_domain):
    """share_sim_clock: a container's robots take /clock once, and every node's clock
    still follows it (their log stamps and now() are sim time)."""
    from rclpy.node import Node

    from ei_ros.process import RosProcess, share_sim_clock
    from ei_coordination.ros.robot_node import RobotNode
    from ei_sim.ros.graph import robot_parameters

    cfg = TrialConfig(robots=3, selector="ei", duration_s=10.0).validate()
    with RosProcess("shared clock test", domain_id=ros_domain, handle_signals=False) as proc:
        robots = [proc.add(RobotNode(i, parameter_overrides=robot_parameters(cfg, 1),
                                     context=proc.context, warm_up=False)) for i in range(3)]
        talker = proc.add(Node("clock_talker", context=proc.context))
        assert talker.count_subscribers(topics.CLOCK) == 3  # rclpy's default: one a node
        assert share_sim_clock(robots) == 2
        assert share_sim_clock(robots) == 0  # once is enough
        assert talker.count_subscribers(topics.CLOCK) == 1
        pub = talker.create_publisher(topics.message_class(topics.CLOCK_TYPE), topics.CLOCK, 10)
        for sec in (42, 43):
            def at(t=sec * 10**9):
                pub.publish(_clock(t))  # again until it arrives (the first may precede matching)
                return all(r.get_clock().now().nanoseconds == t for r in robots)

            assert spin_until(proc.executor, at, timeout=10.0, context=proc.context, step=0.05)


def _clock(ns: int):
    from rosgraph_msgs.msg import Clock

    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = divmod(ns, 10**9)
    return msg
