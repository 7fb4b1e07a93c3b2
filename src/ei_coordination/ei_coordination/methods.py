"""The three spatial-coordination methods of the paper, over a batch of robots.

Each method is a controller that runs from the conflict's start until its own
completion condition (and never longer than ``max_coordination_s``):

* **Noise**: keep doing the task but with strong random heading noise (uniform in
  +-``noise_angle_deg`` each tick) at full speed; collisions are allowed.  Complete
  when no pending collision has been seen for ``clear_ticks`` ticks.
* **Aggression** (Vaughan et al. 2000): draw an aggression level in (0, 1] and show
  it on the displayed signal.  A robot that sees the robot it is in conflict with
  display a higher level concedes: it backs away for ``aggression_backoff_s`` and is
  then done.  Otherwise it keeps going and is done when clear (as Noise).
* **Repel**: move directly away from the other robot (forwards or backwards,
  whichever turns less) for a random distance in [``repel_min_distance``,
  ``repel_max_distance``], then done.

Random numbers come from the robot's own stream (``rng.py``), drawn in a fixed order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, NamedTuple

import numpy as np
from numba import njit

from ei_coordination.config import RobotConfig, WorldConfig
from ei_msgs_py.records import NO_METHOD, Method, Observation

from .fsm import Task
from .geometry import steer, steer_either_way

_NOISE, _AGGRESSION, _REPEL = int(Method.NOISE), int(Method.AGGRESSION), int(Method.REPEL)
_GRASP, _DROP = int(Task.GRASP), int(Task.DROP)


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

    def reset(self, i: int) -> None:
        self.method[i] = NO_METHOD
        self.level[i] = 0.0
        self.backoff[i] = 0


class MethodParams(NamedTuple):
    clear_ticks: int
    backoff_ticks: int
    max_ticks: int
    noise_angle: float  # rad
    backoff_speed: float  # fraction of max speed
    gain: float
    max_speed: float
    max_turn: float

    @classmethod
    def from_config(cls, world: WorldConfig, robot: RobotConfig) -> "MethodParams":
        return cls(clear_ticks=robot.clear_ticks,
                   backoff_ticks=max(1, int(round(robot.aggression_backoff_s / world.dt))),
                   max_ticks=max(1, int(round(robot.max_coordination_s / world.dt))),
                   noise_angle=math.radians(robot.noise_angle_deg),
                   backoff_speed=robot.aggression_backoff_speed, gain=robot.steer_gain,
                   max_speed=world.max_speed, max_turn=world.max_turn_rate)


@njit(cache=True, inline="always")
def advance_one(i, tick, pose, fuel, robot_mask, robot_ids, robot_signal, pending,
                method, start_tick, other, clear, level, backoff, repel_origin, repel_target, p):
    """Advance robot i's running method by one observation; True when it completed.
    ``pose``, ``fuel`` and the contact rows (L,) are robot i's own observation; the
    arrays after ``pending`` are the batch's coordination memory."""
    clear[i] = 0 if pending else clear[i] + 1
    m = method[i]
    if m < 0:
        return False
    elapsed = tick - start_tick[i]
    is_clear = clear[i] >= p.clear_ticks
    finished = False
    if m == _NOISE:
        finished = is_clear
    elif m == _AGGRESSION:
        if backoff[i] > 0:  # conceding: back away until the time is up
            backoff[i] -= 1
            finished = backoff[i] == 0
        else:
            seen = 0.0  # the level the other robot displays, if it is in view
            for j in range(robot_ids.shape[0]):
                if robot_mask[j] and robot_ids[j] == other[i]:
                    seen = max(seen, robot_signal[j])
            if seen > level[i]:
                backoff[i] = p.backoff_ticks
            else:
                finished = is_clear
    elif m == _REPEL:
        moved = math.hypot(pose[0] - repel_origin[i, 0], pose[1] - repel_origin[i, 1])
        finished = moved >= repel_target[i]
    if elapsed >= p.max_ticks or fuel <= 0.0:
        finished = True
    return finished and elapsed >= 1


@njit(cache=True, inline="always")
def command_one(i, theta, fuel, task_state, task_v, task_w, target, method, backoff, level,
                repel_dir, rand_buf, rand_ptr, p, out):
    """Robot i's command into ``out`` = (v, w, grasp, drop, signal, method) arrays: its
    method's if coordinating, its task's otherwise.  ``theta`` and ``fuel`` are its own;
    a Noise robot reads one number from its own stream.  ``p``: ``MethodParams``."""
    v, w, grasp, drop, signal, method_out = out
    m = method[i]
    v[i], w[i], signal[i], method_out[i] = task_v[i], task_w[i], 0.0, m
    grasp[i] = drop[i] = False
    if m == _NOISE:
        u = rand_buf[i, rand_ptr[i]]
        rand_ptr[i] += 1
        _, w[i] = steer(target[i] + p.noise_angle * (2.0 * u - 1.0), theta, p.gain, p.max_speed,
                        p.max_turn)
        v[i] = p.max_speed
    elif m == _AGGRESSION:
        signal[i] = level[i]
        if backoff[i] > 0:
            v[i] = -p.backoff_speed * p.max_speed
            w[i] = 0.0
    elif m == _REPEL:
        v[i], w[i] = steer_either_way(math.atan2(repel_dir[i, 1], repel_dir[i, 0]), theta, p.gain,
                                      p.max_speed, p.max_turn)
    if fuel <= 0.0:
        v[i] = 0.0
        w[i] = 0.0
        signal[i] = 0.0
    else:
        grasp[i] = task_state[i] == _GRASP
        drop[i] = task_state[i] == _DROP


@njit(cache=True)
def command_kernel(pose, fuel, task_state, task_v, task_w, target, method, backoff, level,
                   repel_dir, rand_buf, rand_ptr, params, out, robots):
    """``command_one`` for each robot index in ``robots``.  ``params``: ``MethodParams`` as
    a record (``params.as_record``)."""
    p = params[0]
    for i in robots:
        command_one(i, pose[i, 2], fuel[i], task_state, task_v, task_w, target, method, backoff,
                    level, repel_dir, rand_buf, rand_ptr, p, out)


def begin(st: CoordinationState, i: int, method: Method, tick: int, pose: np.ndarray,
          other: int, offset: np.ndarray, robot: RobotConfig, draw: Callable[[], float]) -> None:
    """Robot ``i`` starts ``method`` at ``tick`` against robot ``other`` (at ``offset``);
    Aggression draws its level, Repel its distance, from the robot's own stream."""
    st.method[i] = int(method)
    st.start_tick[i] = tick
    st.other[i] = other
    st.clear[i] = 0
    st.backoff[i] = 0
    st.level[i] = 0.0
    if method == Method.AGGRESSION:
        st.level[i] = 1.0 - draw()  # in (0, 1]
    elif method == Method.REPEL:
        ox, oy = float(offset[0]), float(offset[1])
        d = math.hypot(ox, oy)
        st.repel_dir[i] = (-ox / d, -oy / d) if d > 0 else (1.0, 0.0)
        st.repel_origin[i] = pose[i, 0:2]
        st.repel_target[i] = (robot.repel_min_distance
                              + draw() * (robot.repel_max_distance - robot.repel_min_distance))
