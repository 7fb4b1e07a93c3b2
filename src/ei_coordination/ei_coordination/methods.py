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
from typing import Callable, NamedTuple

import numpy as np
from ei_msgs_py.records import (
    CMD_DROP,
    CMD_GRASP,
    CMD_METHOD,
    CMD_SIGNAL,
    CMD_V,
    CMD_W,
    NO_METHOD,
    Method,
)
from numba import njit

from ei_coordination.config import RobotConfig, WorldConfig
from ei_coordination.fsm import Task
from ei_coordination.geometry import head_for, steer, steer_either_way

_NOISE, _AGGRESSION, _REPEL = int(Method.NOISE), int(Method.AGGRESSION), int(Method.REPEL)
_NO_METHOD = int(NO_METHOD)
_APPROACH, _GRASP, _DROP = int(Task.APPROACH), int(Task.GRASP), int(Task.DROP)


# Each robot's coordination memory: fields of the batch's memory record
# (``controller.MEMORY``), so that the compiled per-robot code reads and writes them as
# one struct (``r.method``) with no reference counting.
FIELDS = [
    ("method", np.int64),  # Method or NO_METHOD
    ("start_tick", np.int64),
    ("other", np.int64),  # the robot the conflict is with
    ("clear", np.int64),  # consecutive ticks without a pending collision
    ("level", np.float64),  # Aggression level shown (0 = none)
    ("backoff", np.int64),  # Aggression: ticks left backing away (0 = not conceding)
    ("repel_dir", np.float64, (2,)),  # unit vector away from the other robot
    ("repel_origin", np.float64, (2,)),
    ("repel_target", np.float64),  # m
    ("ended_tick", np.int64),  # when the last method completed, and the fuel gauge then:
    ("ended_fuel", np.float64),  # the end of the active interval, for the robot's timeline
]


class CoordinationState:
    """Per-robot coordination memory of a batch: a view of each field of ``records``
    (a structured array of shape (B,) with at least ``FIELDS``), so Python code reads
    and writes ``state.method[i]`` while the compiled code works on ``records[i]``.
    Takes fresh records and starts every robot with no method."""

    def __init__(self, records: np.ndarray):
        self.records = records
        self.method, self.start_tick, self.other, self.clear, self.level, self.backoff = (
            records[f] for f in ("method", "start_tick", "other", "clear", "level", "backoff"))
        self.repel_dir, self.repel_origin, self.repel_target, self.ended_tick, self.ended_fuel = (
            records[f] for f in ("repel_dir", "repel_origin", "repel_target", "ended_tick",
                                 "ended_fuel"))
        self.method[:] = NO_METHOD
        self.other[:] = -1

    @classmethod
    def create(cls, n: int) -> "CoordinationState":
        """State for n robots, in records of its own."""
        return cls(np.zeros(n, dtype=np.dtype(FIELDS, align=True)))

    @property
    def coordinating(self) -> np.ndarray:
        return self.method != NO_METHOD


class MethodParams(NamedTuple):
    clear_ticks: int
    backoff_ticks: int
    max_ticks: int
    noise_angle: float  # rad
    backoff_speed: float  # fraction of max speed
    gain: float
    max_speed: float
    max_turn: float
    teambots: int  # 1: TeamBots' commands (geometry.head_for) and a gripper armed while approaching
    inv_dt: float

    @classmethod
    def from_config(cls, world: WorldConfig, robot: RobotConfig) -> "MethodParams":
        return cls(clear_ticks=robot.clear_ticks,
                   backoff_ticks=max(1, int(round(robot.aggression_backoff_s / world.dt))),
                   max_ticks=max(1, int(round(robot.max_coordination_s / world.dt))),
                   noise_angle=math.radians(robot.noise_angle_deg),
                   backoff_speed=robot.aggression_backoff_speed, gain=robot.steer_gain,
                   max_speed=world.max_speed, max_turn=world.max_turn_rate,
                   teambots=int(world.teambots), inv_dt=1.0 / world.dt)


@njit(cache=True, inline="always")
def advance_one(tick, pose, fuel, robot_mask, robot_ids, robot_signal, pending, r, p):
    """Advance a robot's running method by one observation; True when it completed.
    ``pose``, ``fuel`` and the contact rows (L,) are the robot's own observation, ``r``
    its memory record.  (Array arguments are read before any branch: numba pays an
    atomic reference count for an array whose last use is conditional.)"""
    x, y, th = pose[0], pose[1], pose[2]
    seen = 0.0  # the level the robot it is in conflict with displays, if in view
    for j in range(robot_ids.shape[0]):
        if robot_mask[j] and robot_ids[j] == r.other:
            seen = max(seen, robot_signal[j])
    r.clear = 0 if pending else r.clear + 1
    m = r.method
    if m < 0:
        return False
    elapsed = tick - r.start_tick
    is_clear = r.clear >= p.clear_ticks
    finished = False
    if m == _NOISE:
        finished = is_clear
    elif m == _AGGRESSION:
        if r.backoff > 0:  # conceding: back away until the time is up
            r.backoff -= 1
            finished = r.backoff == 0
        elif seen > r.level:
            r.backoff = p.backoff_ticks
            if p.teambots:  # back away along the line it faces now
                r.repel_dir[0], r.repel_dir[1] = -math.cos(th), -math.sin(th)
        else:
            finished = is_clear
    elif m == _REPEL:
        moved = math.hypot(x - r.repel_origin[0], y - r.repel_origin[1])
        finished = moved >= r.repel_target
    if elapsed >= p.max_ticks or fuel <= 0.0:
        finished = True
    return finished and elapsed >= 1


@njit(cache=True, inline="always")
def end_one(r, tick, fuel):
    """The method completed at ``tick``: the robot shows nothing and backs off no more;
    the tick and its fuel gauge are kept as the end of the active interval."""
    r.method = _NO_METHOD
    r.level = 0.0
    r.backoff = 0
    r.ended_tick = tick
    r.ended_fuel = fuel


@njit(cache=True, inline="always")
def command_one(theta, fuel, task_state, task_v, task_w, target, r, u, p):
    """A robot's command (v, w, grasp, drop, signal, method, numbers read): its
    method's if coordinating, its task's otherwise.  ``theta``, ``fuel`` and the task's
    state, command and target heading are its own, ``r`` its memory record; a Noise
    robot reads one number, ``u``, the next of its stream.  ``p``: ``MethodParams``."""
    m = r.method
    v, w, signal, used = task_v, task_w, 0.0, 0
    if m == _NOISE:
        used = 1
        noisy = target + p.noise_angle * (2.0 * u - 1.0)
        if p.teambots:
            v, w = head_for(noisy, theta, p.max_speed, p.inv_dt)
        else:
            _, w = steer(noisy, theta, p.gain, p.max_speed, p.max_turn)
            v = p.max_speed
    elif m == _AGGRESSION:
        signal = r.level
        if r.backoff > 0:
            if p.teambots:  # straight back: the body reverses at once
                v, w = head_for(math.atan2(r.repel_dir[1], r.repel_dir[0]), theta,
                                p.backoff_speed * p.max_speed, p.inv_dt)
            else:
                v = -p.backoff_speed * p.max_speed
                w = 0.0
    elif m == _REPEL:
        away = math.atan2(r.repel_dir[1], r.repel_dir[0])
        if p.teambots:  # the world drives in reverse where that turns less
            v, w = head_for(away, theta, p.max_speed, p.inv_dt)
        else:
            v, w = steer_either_way(away, theta, p.gain, p.max_speed, p.max_turn)
    if fuel <= 0.0:
        return 0.0, 0.0, False, False, 0.0, m, used
    # TeamBots' forage arms the gripper (trigger mode) all the while it acquires a puck
    grasp = task_state == _GRASP or (p.teambots and task_state == _APPROACH)
    return v, w, grasp, task_state == _DROP, signal, m, used


@njit(cache=True, inline="always")
def write_command(i, pose, fuel, task_state, task_v, task_w, target, records, rand_buf, rand_ptr,
                  p, out):
    """Robot i's ``command_one`` into ``out`` (``Command.arrays``, indexed by the
    ``CMD_*`` constants), reading its stream (``rand_buf``, ``rand_ptr``:
    ``rng.UniformStreams``)."""
    ptr = rand_ptr[i]
    (out[CMD_V][i], out[CMD_W][i], out[CMD_GRASP][i], out[CMD_DROP][i], out[CMD_SIGNAL][i],
     out[CMD_METHOD][i], used) = command_one(
        pose[i, 2], fuel[i], task_state[i], task_v[i], task_w[i], target[i], records[i],
        rand_buf[i, ptr], p)
    rand_ptr[i] = ptr + used


@njit(cache=True)
def command_kernel(pose, fuel, task_state, task_v, task_w, target, records, rand_buf, rand_ptr,
                   params, out, robots):
    """``command_one`` for each robot index in ``robots``.  ``params``: ``MethodParams`` as
    a record (``params.as_record``)."""
    p = params[0]
    for i in robots:
        write_command(i, pose, fuel, task_state, task_v, task_w, target, records, rand_buf,
                      rand_ptr, p, out)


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
