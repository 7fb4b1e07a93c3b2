"""The three spatial-coordination methods of the paper, over a batch of robots.

Each method is a controller that runs from the conflict's start until its own
completion condition (and never longer than ``max_coordination_s``):

* **Noise**: keep doing the task but with strong random heading noise (uniform in
  +-``noise_angle_deg`` each tick); collisions are allowed.  Complete when no pending
  collision has been seen for ``clear_ticks`` ticks.
* **Aggression** (Vaughan et al. 2000): draw an aggression level in (0, 1] and show
  it on the displayed signal.  A robot that sees the robot it is in conflict with
  display a higher level concedes: it backs away for ``aggression_backoff_s`` and is
  then done.  Otherwise it keeps going and is done when clear (as Noise).
* **Repel**: move directly away from the other robot (forwards or backwards,
  whichever turns less) for a random distance in [``repel_min_distance``,
  ``repel_max_distance``], then done.

Random numbers come from the robot's own stream, drawn in a fixed order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ei_coordination.config import RobotConfig, WorldConfig
from ei_msgs_py.records import NO_METHOD, Method, Observation

from .detector import Conflicts
from .fsm import TaskLayer, TaskView
from .geometry import wrap
from .rng import UniformStreams


@dataclass
class CoordinationState:
    """Per-robot coordination memory, arrays of shape (B,)."""

    n: int
    method: np.ndarray = field(init=False)  # Method or NO_METHOD
    start_tick: np.ndarray = field(init=False)
    other: np.ndarray = field(init=False)
    clear: np.ndarray = field(init=False)  # consecutive ticks without a pending collision
    level: np.ndarray = field(init=False)  # Aggression level shown (0 = none)
    backoff: np.ndarray = field(init=False)  # Aggression: ticks left backing away (0 = not conceding)
    repel_dir: np.ndarray = field(init=False)  # (B, 2) unit vector away from the other robot
    repel_origin: np.ndarray = field(init=False)  # (B, 2)
    repel_target: np.ndarray = field(init=False)  # m

    def __post_init__(self) -> None:
        n = self.n
        self.method = np.full(n, NO_METHOD, dtype=np.int64)
        self.start_tick = np.zeros(n, dtype=np.int64)
        self.other = np.full(n, -1, dtype=np.int64)
        self.clear = np.zeros(n, dtype=np.int64)
        self.level = np.zeros(n)
        self.backoff = np.zeros(n, dtype=np.int64)
        self.repel_dir = np.zeros((n, 2))
        self.repel_origin = np.zeros((n, 2))
        self.repel_target = np.zeros(n)

    @property
    def coordinating(self) -> np.ndarray:
        return self.method != NO_METHOD


class Methods:
    def __init__(self, world: WorldConfig, robot: RobotConfig, task: TaskLayer):
        self.world = world
        self.robot = robot
        self.task = task
        self.noise = math.radians(robot.noise_angle_deg)
        self.backoff_ticks = max(1, int(round(robot.aggression_backoff_s / world.dt)))
        self.max_ticks = max(1, int(round(robot.max_coordination_s / world.dt)))

    def begin(self, st: CoordinationState, i: int, method: Method, obs: Observation,
              conflicts: Conflicts, draw) -> None:
        """Robot ``i`` starts ``method`` at this tick (draws its parameters)."""
        st.method[i] = int(method)
        st.start_tick[i] = obs.tick
        st.other[i] = conflicts.other[i]
        st.clear[i] = 0
        st.backoff[i] = 0
        st.level[i] = 0.0
        if method == Method.AGGRESSION:
            st.level[i] = 1.0 - draw()  # in (0, 1]
        elif method == Method.REPEL:
            off = conflicts.offset[i]
            d = math.hypot(off[0], off[1])
            st.repel_dir[i] = (-off / d) if d > 0 else np.array([1.0, 0.0])
            st.repel_origin[i] = obs.pose[i, 0:2]
            rc = self.robot
            st.repel_target[i] = rc.repel_min_distance + draw() * (rc.repel_max_distance - rc.repel_min_distance)

    def other_signal(self, st: CoordinationState, obs: Observation) -> np.ndarray:
        """The signal displayed by the robot each one is coordinating with (0 if unseen)."""
        if obs.robot_ids.shape[1] == 0:
            return np.zeros(obs.size)
        match = obs.robot_mask & (obs.robot_ids == st.other[:, None])
        return np.max(np.where(match, obs.robot_signal, 0.0), axis=1)

    def advance(self, st: CoordinationState, obs: Observation, conflicts: Conflicts,
                alive: np.ndarray) -> np.ndarray:
        """Update the running methods with this tick's observation; returns which are done."""
        coord = st.coordinating
        st.clear = np.where(conflicts.pending, 0, st.clear + 1)
        elapsed = obs.tick - st.start_tick
        clear = st.clear >= self.robot.clear_ticks

        aggr = coord & (st.method == Method.AGGRESSION)
        conceding = st.backoff > 0
        st.backoff = np.where(conceding, st.backoff - 1, st.backoff)
        conceded = conceding & (st.backoff == 0)
        newly = aggr & ~conceding & ~conceded & (self.other_signal(st, obs) > st.level)
        st.backoff = np.where(newly, self.backoff_ticks, st.backoff)
        aggr_done = aggr & (conceded | (~conceding & ~newly & clear))

        noise_done = (st.method == Method.NOISE) & clear
        moved = obs.pose[:, 0:2] - st.repel_origin
        repel_done = (st.method == Method.REPEL) & (np.hypot(moved[:, 0], moved[:, 1]) >= st.repel_target)
        done = noise_done | aggr_done | repel_done | (elapsed >= self.max_ticks) | ~alive
        return coord & done & (elapsed >= 1)

    def command(self, st: CoordinationState, obs: Observation, tv: TaskView,
                streams: UniformStreams) -> tuple[np.ndarray, np.ndarray]:
        """Velocity commands of every robot: its method's where coordinating, else the task's."""
        v, w = tv.v.copy(), tv.w.copy()
        th = obs.pose[:, 2]
        noise = np.flatnonzero(st.method == Method.NOISE)
        if noise.size:
            jitter = self.noise * (2.0 * streams.take(noise) - 1.0)
            nv, nw = self.task.steer(tv.target_heading[noise] + jitter, th[noise])
            v[noise] = self.world.max_speed
            w[noise] = nw
        conceding = (st.method == Method.AGGRESSION) & (st.backoff > 0)
        v = np.where(conceding, -self.robot.aggression_backoff_speed * self.world.max_speed, v)
        w = np.where(conceding, 0.0, w)
        repel = st.method == Method.REPEL
        if repel.any():
            target = np.arctan2(st.repel_dir[:, 1], st.repel_dir[:, 0])
            rv, rw = self.task.steer_either_way(target, th)
            v = np.where(repel, rv, v)
            w = np.where(repel, rw, w)
        return v, w


__all__ = ["CoordinationState", "Methods", "wrap"]
