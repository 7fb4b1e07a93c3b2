"""The robot node: one robot = the headless runner's controller behind topics.

Wiring only (docs/architecture.md: a node is wiring).  The node subscribes to its own observation topic
and nothing else (plus ``/clock``, through rclpy's time source when ``use_sim_time``
is true); it publishes its command and its telemetry.  On each observation it
checks the message's values (:func:`ei_msgs_py.codecs.observation_values`: exactly
``Observation.row(i)`` of the simulator's batch, float64 values bit for bit, column
order = simulator index order), runs the *same*
:class:`~ei_coordination.controller.Controller` the headless runner runs on them
(``step_values``: the same compiled per-robot code, on views of the values), with robot
i's own generator ``robot_generator(seed, i, n)``, and answers with one command whose
stamp is the observation's tick.  That is why a lockstep run reproduces the headless
trial exactly.  Events the controller closes go out on telemetry at once; the final
observation (flagged final) makes the node call ``Controller.finish`` and publish the
last events with the final flag.

Everything happens inside the subscription callback: no thread of ours ever publishes
(rclpy's EventsExecutor, which the launcher uses, hangs when another thread publishes
while it spins).

Parameters: ``robot_id`` and the trial's (:mod:`ei_coordination.ros.parameters`).
``use_sim_time`` should be true (the launcher sets it); the node's own logic never
reads the clock, the tick comes with each observation.

Standalone (one node per process, e.g. under ``ros2 run``)::

    robot_node --ros-args -r __node:=robot_3 -p robot_id:=3 -p robots:=5 \\
        -p selector:=ei -p seed:=7 -p use_sim_time:=true
"""

from __future__ import annotations

import math

import numpy as np
from rclpy.node import Node
from rclpy.parameter import Parameter

from ei_msgs_py import codecs, topics
from ei_msgs_py.qos import COMMAND, STREAM, TELEMETRY, to_rclpy
from ei_msgs_py.records import Command, Observation

from ei_coordination.config import ConfigError, TrialConfig
from ei_coordination.controller import Controller, RobotBatch
from ei_coordination.rng import robot_generator
from ei_coordination.selectors import load_needs
from ei_coordination.ros.parameters import (NODE_OPTIONS, declare_trial_parameters, run_token_of,
                                            trial_config_from_parameters)
from ei_ros.process import serve

__all__ = ["RobotNode", "main"]

class RobotNode(Node):
    """Robot ``robot_id`` of the trial given by the parameters."""

    def __init__(self, robot_id: int | None = None, *, parameter_overrides=None, context=None,
                 node_name: str | None = None, warm_up: bool = True):
        overrides = list(parameter_overrides or [])
        if robot_id is not None:
            overrides.append(Parameter("robot_id", value=int(robot_id)))
        name = node_name or (topics.robot_node_name(robot_id) if robot_id is not None else "robot")
        super().__init__(name, context=context, parameter_overrides=overrides, **NODE_OPTIONS)
        self.declare_parameter("robot_id", -1)
        declare_trial_parameters(self)
        self.cfg, self.seed = trial_config_from_parameters(self)
        self.run_token = run_token_of(self)
        i = int(self.get_parameter("robot_id").value)
        if not 0 <= i < self.cfg.robots:
            raise ConfigError(f"robot_id must be in [0, {self.cfg.robots}), got {i}")
        self.robot_id = i
        thresholds = load_needs(self.cfg)
        self.controller = Controller(self.cfg)
        self.batch = RobotBatch.create(self.cfg, [i], [robot_generator(self.seed, i, self.cfg.robots)],
                                       thresholds)
        if warm_up:
            _warm_up(self.cfg, thresholds)
        self.period_ns = codecs.dt_ns(self.cfg.world.dt)
        self.command = Command.zeros(1)  # this tick's, published at once: reused
        self.frame = topics.robot_frame(i)
        self.last_tick = -1
        self.events_sent = 0
        self.finished = False
        self.dropped = 0  # malformed or foreign observations dropped
        cmd_t = topics.message_class(topics.TWIST_TYPE)
        arr_t = topics.message_class(topics.ARRAY_TYPE)
        self.command_pub = self.create_publisher(cmd_t, topics.command(i), to_rclpy(COMMAND))
        self.telemetry_pub = self.create_publisher(arr_t, topics.telemetry(i), to_rclpy(TELEMETRY))
        self.observation_sub = self.create_subscription(
            arr_t, topics.observation(i), self._on_observation, to_rclpy(STREAM), raw=True)

    def _on_observation(self, data: bytes) -> None:
        try:
            d, k, l = codecs.observation_values(data)
        except codecs.CodecError as e:
            return self._drop(e)
        token, final = codecs.values_flags(d)
        if token != self.run_token:
            return self._drop("not this run's simulator (its run token differs)")
        tick, robot = int(d[codecs.OBS_TICK]), int(d[codecs.OBS_ROBOT_ID])
        if robot != self.robot_id or not 0 <= tick <= self.cfg.ticks:
            return self._drop(f"robot {robot}, tick {tick}: not ours")
        if self.finished:
            return
        if final:
            self.finished = True
            events = self.controller.finish(tick, d[codecs.OBS_FUEL:codecs.OBS_FUEL + 1], self.batch)
            self._publish_telemetry(tick, events, final=True)
            return
        if tick <= self.last_tick:  # a repeat (transient delivery); answered already
            return
        self.last_tick = tick
        cmd, closed = self.controller.step_values(d, k, l, self.batch, self.command)
        self.command_pub.publish(codecs.encode_command(cmd, 0, tick * self.period_ns, self.frame,
                                                       self.run_token))
        if closed:
            self._publish_telemetry(tick, closed)

    def _drop(self, why: object) -> None:
        """A malformed or foreign observation: dropped and counted, logged the first time."""
        self.dropped += 1
        if self.dropped == 1:
            self.get_logger().warning(f"dropped an observation: {why} (further ones are counted)")

    def _publish_telemetry(self, tick: int, events, final: bool = False) -> None:
        self.events_sent += len(events)
        self.telemetry_pub.publish(codecs.encode_telemetry(
            self.robot_id, tick, events, total=self.events_sent, selector=self.cfg.selector,
            final=final, token=self.run_token, dropped=self.dropped))


#: the selectors whose code a process has warmed up already (:func:`_warm_up`)
_WARMED: set[str] = set()


def _warm_up(cfg: TrialConfig, thresholds) -> None:
    """Run a throwaway controller a few ticks, through the messages a node gets, so that
    lazy compilation and imports happen before the graph is up, not at tick 0 (where a
    slow first answer would eat into the dead-robot timeout): once a process and
    selector (compiled code is the process's, not a node's).  Its state and generator
    are discarded; the robot's own batch and generator are untouched."""
    if cfg.selector in _WARMED:
        return
    ctrl = Controller(cfg)
    batch = RobotBatch.create(cfg, [0], [np.random.default_rng(12345)], thresholds)
    out = Command.zeros(1)
    r = cfg.world.robot_radius
    for tick in range(3):
        obs = Observation(
            tick=tick, robot_id=np.array([0]), pose=np.array([[1.0, 1.0, 0.0]]),
            velocity=np.zeros((1, 3)), fuel=np.array([cfg.cost.fuel_capacity]),
            carrying=np.array([False]), home=np.array([[1.5, 1.5]]),
            puck_offset=np.array([[[0.5, 0.1]]]), puck_mask=np.ones((1, 1), dtype=bool),
            robot_offset=np.array([[[3 * r, 0.0]]]), robot_velocity=np.zeros((1, 1, 2)),
            robot_signal=np.zeros((1, 1)), robot_ids=np.array([[1]]),
            robot_mask=np.ones((1, 1), dtype=bool))
        d, k, l = codecs.observation_values(codecs.encode_observations(obs)[0])
        codecs.encode_command(ctrl.step_values(d, k, l, batch, out)[0], 0, 0, "warm_up")
    ctrl.finish(obs.tick, obs.fuel, batch)
    assert math.isfinite(float(batch.wander_heading[0]))
    _WARMED.add(cfg.selector)


def main(args: list[str] | None = None) -> int:
    """``robot_node``: one robot node in its own process (``ros2 run`` entry point)."""
    node, _ = serve("robot_node", lambda context: RobotNode(context=context), args=args,
                    refuse=(ConfigError,))
    return 2 if node is None else 0


if __name__ == "__main__":
    raise SystemExit(main())
