"""The simulator node: owns the pymunk world, is the clock master, applies commands.

Each tick k it senses for all robots at once (the same :class:`Sensors` call as the
headless runner), publishes robot i's own observation on ``/robot_<i>/observation``
(one message per robot, :mod:`ei_msgs_py.codecs`), ``/clock``, the robot and puck
poses and, every ``marker_every`` ticks, the arena MarkerArray; then it collects one
command per robot, stamped with the tick it answers, and steps the world.

Modes (parameter ``mode``):

* ``lockstep`` (default, for experiments): step k+1 happens only after every live
  robot has answered tick k, as fast as the machine allows.  The step is taken inside
  the callback of the last reply, so nothing waits on a timer.  A robot that has not
  answered ``dead_timeout_s`` (wall seconds) after its observation went out is
  declared dead: logged, its command is zero from then on, its replies are ignored,
  and the run goes on.  With every robot alive this reproduces the headless trial of
  the same config and seed exactly.
* ``realtime``: a wall timer steps the world every ``dt``.  A robot's reply counts if
  it arrives before the step; a late reply (stamped with an earlier tick) is dropped
  and counted, and the robot keeps its last command.  Not reproducible by design.

The end: after the last step the node publishes a final observation (flag final) to
every live robot; each robot closes its last event (``Controller.finish``) and sends
its final telemetry.  When all have (or ``final_timeout_s`` passed), the node computes
the summary with :func:`ei_sim.world.summary.summarize` from the world's deliveries and the
events received over telemetry, publishes it on ``/trial/summary`` (latched) and is
done.  The launcher reads :attr:`SimNode.summary`.

Recording in lockstep: the node never runs more than ``record_window`` (50) ticks ahead
of the sim time the recorder reports written (``/recorder/progress``), so that a
recorder short of CPU slows the run down instead of losing messages (the per-tick
streams have a QoS depth of 100).  A recorder silent for ``dead_timeout_s`` is no longer
waited for.

Start: the node waits until the graph is up (every observation publisher matched its
robot, and the recorder when ``wait_for_recorder``; every command and telemetry
subscription matched its robot's publisher; the recorder's latched ready flag) before
it publishes tick 0, and fails after ``graph_timeout_s``.

The node's timers run on a steady clock: it is the source of sim time, not a follower.
"""

from __future__ import annotations

import json
import time
from typing import Callable

import numpy as np
from rclpy.node import Node

from ei_coordination.config import ConfigError
from ei_coordination.rng import robot_generators
from ei_coordination.ros.parameters import NODE_OPTIONS, run_token_of, trial_node_parameters
from ei_msgs_py import codecs, topics
from ei_msgs_py.qos import CLOCK, COMMAND, LATCHED, STREAM, TELEMETRY, to_rclpy
from ei_msgs_py.records import NO_METHOD, Command, ConflictEvent

from ei_ros.process import steady_clock
from ei_sim.world.sensing import Sensors
from ei_sim.world.summary import TrialSummary, summarize
from ei_sim.world.models import make_world
from ei_sim.world.schedule import Phase, TickSchedule
from ei_sim.world.solver import PuckState

__all__ = ["SimNode", "LOCKSTEP", "REALTIME", "main"]

LOCKSTEP, REALTIME = "lockstep", "realtime"
WATCH_S = 0.05  # the watchdog's period
WAITING, RUNNING, FINISHING, DONE, FAILED = (Phase.WAITING, Phase.RUNNING, Phase.FINISHING,
                                             Phase.DONE, Phase.FAILED)

_SIM_PARAMETERS = (("mode", LOCKSTEP), ("dead_timeout_s", 10.0), ("final_timeout_s", 10.0),
                   ("marker_every", 5), ("wait_for_recorder", False), ("graph_timeout_s", 60.0),
                   ("record_window", 50))


class SimNode(Node):
    def __init__(self, *, parameter_overrides=None, context=None,
                 on_progress: Callable[[int], None] | None = None):
        super().__init__(topics.SIM_NODE, context=context,
                         parameter_overrides=list(parameter_overrides or []), **NODE_OPTIONS)
        self.cfg, self.seed = trial_node_parameters(self, _SIM_PARAMETERS)
        self.run_token = run_token_of(self)
        get = lambda name: self.get_parameter(name).value  # noqa: E731
        self.mode = str(get("mode"))
        if self.mode not in (LOCKSTEP, REALTIME):
            raise ConfigError(f"mode must be {LOCKSTEP} or {REALTIME}, got {self.mode!r}")
        self.dead_timeout_s = float(get("dead_timeout_s"))
        self.final_timeout_s = float(get("final_timeout_s"))
        self.marker_every = max(1, int(get("marker_every")))
        self.wait_for_recorder = bool(get("wait_for_recorder"))
        self.graph_timeout_s = float(get("graph_timeout_s"))
        # lockstep with a recorder: never more than this many ticks ahead of what it wrote
        self.record_window = int(get("record_window")) if self.wait_for_recorder else 0
        self.on_progress = on_progress

        cfg = self.cfg
        n = self.n = cfg.robots
        self.ticks = cfg.ticks
        world_rng, _ = robot_generators(self.seed, n)
        self.world = make_world(n, cfg.world, cfg.cost, world_rng)
        self.sensors = Sensors(cfg.world, n, self.world.m)
        self.period_ns = codecs.dt_ns(cfg.world.dt)
        self._static_markers = codecs.arena_markers(cfg.world.arena_size, self.world.homes.points,
                                                    cfg.world.home_radius)

        # the command being applied, per robot (lockstep: this tick's; realtime: last received)
        self.v = np.zeros(n)
        self.w = np.zeros(n)
        self.grasp = np.zeros(n, dtype=bool)
        self.drop = np.zeros(n, dtype=bool)
        self.signal = np.zeros(n)
        self.method = np.full(n, NO_METHOD, dtype=np.int64)

        self.schedule = TickSchedule(
            robots=n, ticks=self.ticks, lockstep=self.mode == LOCKSTEP, driver=self,
            dead_timeout_s=self.dead_timeout_s, final_timeout_s=self.final_timeout_s,
            graph_timeout_s=self.graph_timeout_s, record_window=self.record_window,
            created=time.monotonic())
        self.summary: TrialSummary | None = None
        self.events: list[ConflictEvent] = []
        self.late_commands = 0
        self.dropped: dict[str, int] = {}  # malformed messages dropped, per topic
        self.robots_dropped: dict[int, int] = {}  # robot -> observations it dropped (final telemetry)
        self.telemetry_lost: dict[int, int] = {}
        self.recorder_ready = False
        self.wall_s = 0.0
        self._received = np.zeros(n, dtype=np.int64)  # events received per robot
        self._final_total: dict[int, int] = {}

        arr_t = topics.message_class(topics.ARRAY_TYPE)
        twist_t = topics.message_class(topics.TWIST_TYPE)
        poses_t = topics.message_class(topics.POSES_TYPE)
        string_t = topics.message_class(topics.STRING_TYPE)
        self.clock_pub = self.create_publisher(topics.message_class(topics.CLOCK_TYPE),
                                               topics.CLOCK, to_rclpy(CLOCK))
        self.obs_pubs = [self.create_publisher(arr_t, topics.observation(i), to_rclpy(STREAM))
                         for i in range(n)]
        self.robot_poses_pub = self.create_publisher(poses_t, topics.ROBOT_POSES, to_rclpy(STREAM))
        self.puck_poses_pub = self.create_publisher(poses_t, topics.PUCK_POSES, to_rclpy(STREAM))
        self.markers_pub = self.create_publisher(topics.message_class(topics.MARKERS_TYPE),
                                                 topics.MARKERS, to_rclpy(STREAM))
        self.summary_pub = self.create_publisher(string_t, topics.SUMMARY, to_rclpy(LATCHED))
        self.diagnostics_pub = self.create_publisher(string_t, topics.DIAGNOSTICS, to_rclpy(LATCHED))
        self.dead_telemetry_pub = self.create_publisher(arr_t, topics.DEAD_TELEMETRY, to_rclpy(TELEMETRY))
        self.cmd_subs = [self.create_subscription(
            twist_t, topics.command(i), lambda data, i=i: self._on_command(i, data),
            to_rclpy(COMMAND), raw=True) for i in range(n)]
        self.tel_subs = [self.create_subscription(
            arr_t, topics.telemetry(i), lambda data, i=i: self._on_telemetry(i, data),
            to_rclpy(TELEMETRY), raw=True) for i in range(n)]
        self.ready_sub = self.create_subscription(string_t, topics.RECORDER_READY,
                                                  self._on_recorder_ready, to_rclpy(LATCHED),
                                                  raw=True)
        self.progress_sub = self.create_subscription(
            topics.message_class(topics.CLOCK_TYPE), topics.RECORDER_PROGRESS,
            self._on_recorder_progress, to_rclpy(LATCHED), raw=True)
        self._clock = steady_clock()
        self._last_watch = time.monotonic()
        self._watch = self.create_timer(WATCH_S, self._on_watch, clock=self._clock)
        self._rt_timer = None

    # ------------------------------------------------------------------ status

    # the schedule's state, as the launcher and the tests read it
    state = property(lambda self: self.schedule.phase)
    finished = property(lambda self: self.schedule.finished)
    error = property(lambda self: self.schedule.error)
    collision = property(lambda self: self.schedule.collision)  # another graph in our domain
    never_up = property(lambda self: self.schedule.never_up)  # the graph timed out
    dead = property(lambda self: self.schedule.dead)  # declared unresponsive (lockstep)
    missing_final = property(lambda self: self.schedule.missing_final)
    throttled_s = property(lambda self: self.schedule.throttled_s)  # waiting for the recorder
    recorder_tick = property(lambda self: self.schedule.recorder_tick)

    @property
    def tick(self) -> int:
        return self.world.tick

    def graph_status(self) -> str:
        """What the start is still waiting for (one line)."""
        need = 2 if self.wait_for_recorder else 1
        obs = sum(p.get_subscription_count() >= need for p in self.obs_pubs)
        cmd = sum(s.get_publisher_count() >= 1 for s in self.cmd_subs)
        tel = sum(s.get_publisher_count() >= 1 for s in self.tel_subs)
        rec = "" if not self.wait_for_recorder else f", recorder ready: {self.recorder_ready}"
        return (f"observation topics matched {obs}/{self.n}, command {cmd}/{self.n}, "
                f"telemetry {tel}/{self.n}{rec}")

    def _other_graph(self) -> str:
        """Non-empty if a second simulator or a second robot 0 is in our domain (two
        launchers that picked the same free domain id at the same moment).  Another node
        publishing on a run's topics is a stranger, not another run: its messages lack
        the run token and are dropped and counted; only a second node named like ours
        (the simulator publishing robot 0's observations, robot 0 its commands) means
        another run."""
        for topic, name in ((topics.observation(0), topics.SIM_NODE),
                            (topics.command(0), topics.robot_node_name(0))):
            if self.count_publishers(topic) > 1:  # cheap; the names only when needed
                same = sum(e.node_name == name for e in self.get_publishers_info_by_topic(topic))
                if same > 1:
                    return f"{same} {name} nodes publishing {topic}"
        return ""

    def _graph_up(self) -> bool:
        if self.wait_for_recorder and not self.recorder_ready:
            return False
        need = 2 if self.wait_for_recorder else 1
        return (all(p.get_subscription_count() >= need for p in self.obs_pubs)
                and all(s.get_publisher_count() >= 1 for s in self.cmd_subs)
                and all(s.get_publisher_count() >= 1 for s in self.tel_subs))

    # ------------------------------------------------------------------ timers

    def _on_watch(self) -> None:
        sched = self.schedule
        waiting = sched.phase is Phase.WAITING
        now = time.monotonic()
        # a watch 10 periods late: this process was stalled (e.g. in a publish to a host
        # that went away), and the robots it hosts have had no chance to answer yet
        stalled, self._last_watch = now - self._last_watch > 10 * WATCH_S, now
        sched.watch(now, stalled=stalled,
                    other_graph=self._other_graph() if waiting or sched.phase is Phase.RUNNING else "",
                    graph_up=waiting and self._graph_up(),
                    graph_status=self.graph_status() if waiting else "")

    def _on_realtime_step(self) -> None:
        self.schedule.realtime_step(time.monotonic())

    # ------------------------------------------------- the schedule's driver (TickSchedule)

    def step(self) -> int:
        cmd = Command(v=self.v.copy(), w=self.w.copy(), grasp=self.grasp.copy(),
                      drop=self.drop.copy(), signal=self.signal.copy(), method=self.method.copy())
        self.world.step(cmd)
        if self.on_progress is not None:
            self.on_progress(self.world.tick)
        return self.world.tick

    def publish(self, final: bool, live: list[int]) -> None:
        self._publish_tick(live, final)

    def declare_dead(self, i: int) -> None:
        self.v[i] = self.w[i] = self.signal[i] = 0.0
        self.grasp[i] = self.drop[i] = False
        self.method[i] = NO_METHOD
        self.get_logger().warning(
            f"robot {i} did not answer tick {self.world.tick} within {self.dead_timeout_s:g} s: "
            "declared dead, it gets zero commands from now on")

    def warn(self, message: str) -> None:
        self.get_logger().warning(message)

    def failed(self, message: str) -> None:
        self.get_logger().error(message)

    def start_realtime(self) -> None:
        self._rt_timer = self.create_timer(self.cfg.world.dt, self._on_realtime_step,
                                           clock=self._clock)

    def stop_realtime(self) -> None:
        if self._rt_timer is not None:
            self._rt_timer.cancel()

    # --------------------------------------------------------------- the tick

    def _publish_tick(self, live: list[int], final: bool = False) -> None:
        w = self.world
        stamp = w.tick * self.period_ns
        obs = self.sensors.observe(w)
        msgs = codecs.encode_observations(obs, final=final, rows=live, token=self.run_token)
        for i, data in zip(live, msgs):
            self.obs_pubs[i].publish(data)
        self.clock_pub.publish(codecs.encode_clock(stamp))
        self.robot_poses_pub.publish(codecs.encode_pose_array(
            stamp, topics.FRAME, w.robot_pos, w.robot_theta))
        self.puck_poses_pub.publish(codecs.encode_pose_array(
            stamp, topics.FRAME, w.puck_pos, None, z=w.puck_state.astype(float)))
        if final or w.tick % self.marker_every == 0:
            visible = w.puck_state != PuckState.DELIVERED
            markers = self._static_markers + codecs.robot_markers(
                w.robot_pos, w.robot_theta, w.method, w.alive, self.cfg.world.robot_radius,
                w.puck_pos, visible, self.cfg.world.puck_radius)
            self.markers_pub.publish(codecs.encode_marker_array(markers, stamp, topics.FRAME))

    def _on_command(self, i: int, data: bytes) -> None:
        if not self.schedule.accepts_command(i):
            return
        c = self._decode(codecs.decode_command, topics.command(i), data)
        if c is None:
            return
        if c.token != self.run_token:
            self._drop(topics.command(i), "not this run's robot (its run token differs)")
            return
        if codecs.stamp_to_tick(c.stamp_ns, self.period_ns) != self.world.tick:
            self.late_commands += 1  # realtime: answered after the step; lockstep: a repeat
            return
        self.v[i] = c.v
        self.w[i] = c.w
        self.grasp[i] = c.grasp
        self.drop[i] = c.drop
        self.signal[i] = c.signal
        self.method[i] = c.method
        self.schedule.answered(i, time.monotonic())

    def _decode(self, decode, topic: str, data: bytes):
        """``decode(data)``, or None when it is malformed (dropped and counted)."""
        try:
            return decode(data)
        except codecs.CodecError as e:
            self._drop(topic, e)
            return None

    def _drop(self, topic: str, why: Exception) -> None:
        """A malformed or foreign message: dropped and counted (``dropped``), logged once a topic."""
        n = self.dropped.get(topic, 0)
        self.dropped[topic] = n + 1
        if n == 0:
            self.get_logger().warning(f"dropped a message on {topic}: {why} "
                                      "(further ones are counted, not logged)")

    def _on_recorder_progress(self, data: bytes) -> None:
        self.schedule.recorder_progress(
            codecs.stamp_to_tick(codecs.decode_clock(data), self.period_ns), time.monotonic())

    def recorder_lost(self) -> None:
        """The recorder died: stop pacing the run by it (the trial goes on unrecorded)."""
        self.wait_for_recorder = False
        self.schedule.recorder_lost(time.monotonic())

    # --------------------------------------------------------------- the end

    def _on_telemetry(self, i: int, data: bytes) -> None:
        if self.schedule.finished:  # the trial is over (its diagnostics are published)
            return
        t = self._decode(codecs.decode_telemetry, topics.telemetry(i), data)
        if t is None:
            return
        if t.token != self.run_token or t.robot != i or any(e.robot != i for e in t.events):
            self._drop(topics.telemetry(i), "not this run's robot %d (run token or robot id differs)" % i)
            return
        self.events.extend(t.events)
        self._received[i] += len(t.events)
        if t.final:
            self._final_total[i] = t.total
            if t.dropped:  # what the robot dropped, counted with what this node dropped
                self.robots_dropped[i] = t.dropped
            self.schedule.final_received(i)

    def complete(self) -> None:
        """The schedule's end of the trial: the summary, published latched."""
        for i, total in self._final_total.items():
            if total != self._received[i]:
                self.telemetry_lost[i] = int(total - self._received[i])
        if self.telemetry_lost:
            self.get_logger().error(f"telemetry events lost per robot: {self.telemetry_lost}")
        w = self.world
        self.summary = summarize(self.cfg, self.seed, [d.tick for d in w.deliveries], self.events,
                                 float(w.fuel_spent.sum()), int((~w.alive).sum()))
        self.wall_s = time.monotonic() - self.schedule.started
        for i in sorted(self.dead):  # what the bag may have missed of robots that died
            mine = [e for e in self.events if e.robot == i]
            self.dead_telemetry_pub.publish(codecs.encode_telemetry(
                i, w.tick, mine, total=len(mine), selector=self.cfg.selector, final=True,
                token=self.run_token))
        self.diagnostics_pub.publish(codecs.encode_string(json.dumps(self.diagnostics(), sort_keys=True)))
        self.summary_pub.publish(codecs.encode_string(self.summary.to_json()))

    def _on_recorder_ready(self, data: bytes) -> None:
        self.recorder_ready = True

    def diagnostics(self) -> dict:
        """What the graph did not take or lost: the ``/trial/diagnostics`` message (the
        summary itself stays the headless run's)."""
        return {"dropped": dict(sorted(self.dropped.items())), "late_commands": self.late_commands,
                "dead": sorted(self.dead), "missing_final": sorted(self.missing_final),
                "telemetry_lost": {str(k): v for k, v in sorted(self.telemetry_lost.items())},
                "robots_dropped": {topics.observation(i): n
                                   for i, n in sorted(self.robots_dropped.items())}}

    @property
    def ticks_per_s(self) -> float:
        return self.world.tick / self.wall_s if self.wall_s > 0 else 0.0


def main(args: list[str] | None = None) -> int:
    """``sim_node``: the simulator alone in its process (``ros2 run`` entry point).

    Runs one trial and exits; prints the summary JSON on stdout.
    """
    from ei_ros.process import serve

    def print_summary(node: SimNode) -> None:
        if node.summary is not None:
            print(node.summary.to_json())

    node, stopped = serve("sim_node", lambda context: SimNode(context=context),
                          lambda node: node.finished, args=args, executor="events", step=0.1,
                          finish=print_summary, refuse=(ConfigError,))
    if node is None:
        return 2
    if stopped:
        return 130
    return 0 if node.state == DONE else 1


if __name__ == "__main__":
    raise SystemExit(main())
