"""One robot's decision, ``observation -> command``, written over a batch of robots.

This is the single code path of both runners: the headless runner passes all N
robots at once, the ROS 2 robot node a batch of one.  Per tick:

1. ``_perceive`` (compiled): for every robot, the wander timer (``fsm.wander_one``),
   the task state and its command (``fsm.task_one``), the nearest pending collision
   (``detector.detect_one``) and the running method's progress
   (``methods.advance_one``);
2. Python, only at events: robots whose method completed end their active interval;
   robots with a new pending collision close their previous event (its EI is now known
   and the selector learns from it), choose a method and begin it;
3. ``methods.command_kernel`` (compiled): the commands, the method's where
   coordinating, the task's elsewhere.

All randomness is read from each robot's own stream (``rng.UniformStreams``) in a
fixed order, so a robot's numbers do not depend on which batch it runs in.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ei_msgs_py.records import Command, ConflictEvent, Method, Observation

from .config import TrialConfig
from .detector import DetectParams, detect_one
from .ei import Timeline
from .fsm import TaskParams, task_one, wander_one
from .methods import CoordinationState, MethodParams, advance_one, begin, command_kernel
from .params import as_record
from .rng import UniformStreams
from .selectors import Selector, make_selector

# numbers a robot may read inside the compiled kernels in one tick: two in _perceive
# (wander heading and timer), one in command_kernel (Noise)
_KERNEL_DRAWS = 3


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

    @classmethod
    def create(cls, cfg: TrialConfig, ids: list[int], generators: list[np.random.Generator],
               thresholds: object | None = None) -> "RobotBatch":
        n = len(ids)
        fw = cfg.learner_fuel_weight
        return cls(ids=np.asarray(ids, dtype=np.int64), streams=UniformStreams(generators),
                   selectors=[make_selector(cfg, thresholds) for _ in ids],
                   timelines=[Timeline(int(i), cfg.world.dt, fw, cfg.selector) for i in ids],
                   coord=CoordinationState(n), wander_heading=np.zeros(n),
                   wander_left=np.zeros(n, dtype=np.int64))


@njit(cache=True)
def _perceive(tick, pose, carrying, home, fuel, puck_offset, puck_mask, robot_offset, robot_mask,
              robot_ids, robot_signal, wander_heading, wander_left, rand_buf, rand_ptr,
              method, start_tick, other, clear, level, backoff, repel_origin, repel_target,
              task_params, detect_params, method_params):
    tp, dp, mp = task_params[0], detect_params[0], method_params[0]
    b = pose.shape[0]
    state = np.empty(b, dtype=np.int64)
    target = np.empty(b)
    v = np.empty(b)
    w = np.empty(b)
    conflict_with = np.full(b, -1, dtype=np.int64)
    conflict_offset = np.zeros((b, 2))
    done = np.zeros(b, dtype=np.bool_)
    starts = np.zeros(b, dtype=np.bool_)
    for i in range(b):
        wander_one(i, pose, wander_heading, wander_left, rand_buf, rand_ptr, tp)
        state[i], target[i], v[i], w[i] = task_one(i, pose, carrying, home, puck_offset,
                                                   puck_mask, wander_heading, tp)
        pending, conflict_with[i], conflict_offset[i, 0], conflict_offset[i, 1] = detect_one(
            i, pose, robot_offset, robot_mask, robot_ids, dp)
        done[i] = advance_one(i, tick, pose, fuel, robot_mask, robot_ids, robot_signal, pending,
                              method, start_tick, other, clear, level, backoff, repel_origin,
                              repel_target, mp)
        starts[i] = pending and (method[i] < 0 or done[i]) and fuel[i] > 0.0
    return (state, target, v, w, conflict_with, conflict_offset,
            np.flatnonzero(done), np.flatnonzero(starts))


class Controller:
    def __init__(self, cfg: TrialConfig):
        self.cfg = cfg
        self.tp = as_record(TaskParams.from_config(cfg.world, cfg.robot))
        self.dp = as_record(DetectParams.from_config(cfg.robot))
        self.mp = as_record(MethodParams.from_config(cfg.world, cfg.robot))

    def step(self, obs: Observation, rb: RobotBatch) -> tuple[Command, list[ConflictEvent]]:
        """This tick's command for every robot of the batch, and the events it closed."""
        st, streams = rb.coord, rb.streams
        streams.ensure(_KERNEL_DRAWS)
        (state, target, v, w, conflict_with, conflict_offset, done, starts) = _perceive(
            obs.tick, obs.pose, obs.carrying, obs.home, obs.fuel, obs.puck_offset, obs.puck_mask,
            obs.robot_offset, obs.robot_mask, obs.robot_ids, obs.robot_signal,
            rb.wander_heading, rb.wander_left, streams.buf, streams.ptr, st.method,
            st.start_tick, st.other, st.clear, st.level, st.backoff, st.repel_origin,
            st.repel_target, self.tp, self.dp, self.mp)

        closed: list[ConflictEvent] = []
        for i in done:
            rb.timelines[i].end_active(obs.tick, float(obs.fuel[i]))
            st.reset(i)
        for i in starts:
            closed.extend(self._begin_conflict(obs, rb, int(i), int(conflict_with[i]),
                                               conflict_offset[i]))

        # the selectors' draws (UniformStreams.one) always leave a number for this kernel
        v, w, grasp, drop, signal = command_kernel(
            obs.pose, obs.fuel, state, v, w, target, st.method, st.backoff, st.level,
            st.repel_dir, streams.buf, streams.ptr, self.mp)
        return Command(v=v, w=w, grasp=grasp, drop=drop, signal=signal, method=st.method.copy()), closed

    def _begin_conflict(self, obs: Observation, rb: RobotBatch, i: int, other: int,
                        offset: np.ndarray) -> list[ConflictEvent]:
        """Close robot i's previous event (the selector learns from it), choose, begin."""
        tl, sel = rb.timelines[i], rb.selectors[i]
        ev = tl.start(obs.tick, other, float(obs.fuel[i]))
        if ev is not None:
            sel.observe(ev)
        streams = rb.streams

        def draw() -> float:
            return streams.one(i)

        method: Method = sel.choose(draw, obs.tick, tl)
        tl.current.method = method
        begin(rb.coord, i, method, obs.tick, obs.pose, other, offset, self.cfg.robot, draw)
        return [ev] if ev is not None else []

    def finish(self, obs: Observation, rb: RobotBatch) -> list[ConflictEvent]:
        """The trial ends at ``obs.tick``: close every robot's last event."""
        closed = []
        for i, (tl, sel) in enumerate(zip(rb.timelines, rb.selectors)):
            ev = tl.finish(obs.tick, float(obs.fuel[i]))
            if ev is not None:
                sel.observe(ev)
                closed.append(ev)
        return closed
