"""One robot's decision, ``observation -> command``, written over a batch of robots.

This is the single code path of both runners: the headless runner passes all N
robots at once, the ROS 2 robot node a batch of one.  Per-robot Python runs only at
events (a conflict starting or ending, a wander heading change); everything per tick
is array operations.  Each tick:

1. the task layer reads the observation (search / approach / grasp / carry / drop);
2. wander headings due for a change draw new ones;
3. the detector finds pending collisions;
4. running methods advance and may complete (the active interval ends);
5. robots with a new pending collision close their previous event (its EI is now
   known and the selector learns from it), choose a method and begin it;
6. the commands: the method's where coordinating, the task's elsewhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ei_msgs_py.records import NO_METHOD, Command, ConflictEvent, Method, Observation

from .config import TrialConfig
from .detector import ConflictDetector
from .ei import Timeline
from .fsm import Task, TaskLayer
from .methods import CoordinationState, Methods
from .rng import UniformStreams
from .selectors import Selector, make_selector


@dataclass
class RobotBatch:
    """Everything the robots of a batch remember, and nothing about other robots."""

    ids: np.ndarray
    streams: UniformStreams
    selectors: list[Selector]
    timelines: list[Timeline]
    coord: CoordinationState
    wander_heading: np.ndarray
    wander_left: np.ndarray
    task: np.ndarray = field(default=None)  # (B,) last Task state, for telemetry

    @classmethod
    def create(cls, cfg: TrialConfig, ids: list[int], generators: list[np.random.Generator],
               thresholds: object | None = None) -> "RobotBatch":
        n = len(ids)
        streams = UniformStreams(generators)
        fw = cfg.learner_fuel_weight
        return cls(ids=np.asarray(ids, dtype=np.int64), streams=streams,
                   selectors=[make_selector(cfg, thresholds) for _ in ids],
                   timelines=[Timeline(int(i), cfg.world.dt, fw, cfg.selector) for i in ids],
                   coord=CoordinationState(n), wander_heading=np.zeros(n),
                   wander_left=np.zeros(n, dtype=np.int64), task=np.zeros(n, dtype=np.int64))


class Controller:
    def __init__(self, cfg: TrialConfig):
        self.cfg = cfg
        self.task = TaskLayer(cfg.world, cfg.robot)
        self.detector = ConflictDetector(cfg.robot)
        self.methods = Methods(cfg.world, cfg.robot, self.task)
        self.wander_ticks = cfg.robot.wander_turn_interval_s / cfg.world.dt

    def step(self, obs: Observation, rb: RobotBatch) -> tuple[Command, list[ConflictEvent]]:
        """This tick's command for every robot of the batch, and the events it closed."""
        st = rb.coord
        alive = obs.fuel > 0.0
        self._wander(obs, rb)
        tv = self.task.read(obs, rb.wander_heading)
        conflicts = self.detector.detect(obs, tv.heading)
        closed: list[ConflictEvent] = []

        for i in np.flatnonzero(self.methods.advance(st, obs, conflicts, alive)):
            rb.timelines[i].end_active(obs.tick, float(obs.fuel[i]))
            st.method[i] = NO_METHOD
            st.level[i] = 0.0
            st.backoff[i] = 0

        for i in np.flatnonzero(conflicts.pending & ~st.coordinating & alive):
            tl, sel = rb.timelines[i], rb.selectors[i]
            ev = tl.start(obs.tick, Method.NOISE, int(conflicts.other[i]), float(obs.fuel[i]))
            if ev is not None:
                sel.observe(ev)
                closed.append(ev)
            draw = _drawer(rb.streams, int(i))
            method = sel.choose(draw, obs.tick, tl)
            tl.current.method = method
            self.methods.begin(st, int(i), method, obs, conflicts, draw)

        v, w = self.methods.command(st, obs, tv, rb.streams)
        v = np.where(alive, v, 0.0)
        w = np.where(alive, w, 0.0)
        coordinating = st.coordinating
        rb.task = np.where(~alive, Task.DEAD, np.where(coordinating, Task.COORDINATE, tv.state))
        cmd = Command(v=v, w=w, grasp=tv.grasp & alive, drop=tv.drop & alive,
                      signal=np.where(st.method == Method.AGGRESSION, st.level, 0.0),
                      method=st.method.copy())
        return cmd, closed

    def finish(self, obs: Observation, rb: RobotBatch) -> list[ConflictEvent]:
        """The trial ends at ``obs.tick``: close every robot's last event."""
        closed = []
        for i, (tl, sel) in enumerate(zip(rb.timelines, rb.selectors)):
            ev = tl.finish(obs.tick, float(obs.fuel[i]))
            if ev is not None:
                sel.observe(ev)
                closed.append(ev)
        return closed

    def _wander(self, obs: Observation, rb: RobotBatch) -> None:
        """New wander headings: when the timer runs out, or to turn back from a wall."""
        rb.wander_left -= 1
        due = (rb.wander_left <= 0) | self.task.wall_bound(obs.pose, rb.wander_heading)
        s = self.cfg.world.arena_size
        for i in np.flatnonzero(due):
            u_heading, u_time = rb.streams.one(i), rb.streams.one(i)
            x, y = obs.pose[i, 0], obs.pose[i, 1]
            if self.task.wall_bound(obs.pose[i:i + 1], rb.wander_heading[i:i + 1])[0]:
                inward = math.atan2(s / 2 - y, s / 2 - x)
                rb.wander_heading[i] = inward + (u_heading - 0.5) * math.pi / 2
            else:
                rb.wander_heading[i] = (2.0 * u_heading - 1.0) * math.pi
            rb.wander_left[i] = 1 + int(-math.log(1.0 - u_time) * self.wander_ticks)


def _drawer(streams: UniformStreams, i: int):
    return lambda: streams.one(i)
