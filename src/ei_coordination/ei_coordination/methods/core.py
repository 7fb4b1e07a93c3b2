"""What every coordination method shares, over a batch of robots.

Each method (:mod:`.noise`, :mod:`.aggression`, :mod:`.repel`, a plugin's) is a
controller that runs from the conflict's start until its own completion condition, and
never longer than ``max_coordination_s`` nor past an empty fuel tank: that common part,
the robot's coordination memory and the kernels that run a tick of every robot's method
live here; what a method itself does is its module's (:mod:`.registry` says what a
method module provides), reached through the compiled switch of :mod:`.dispatch`.

Random numbers come from the robot's own stream (``rng.py``), drawn in a fixed order.
"""

from __future__ import annotations

import math

from typing import TYPE_CHECKING, Callable, NamedTuple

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

from ei_coordination.fsm import Task
from ei_coordination.methods import registry
from ei_coordination.methods.dispatch import advance_method, command_method

_NO_METHOD = int(NO_METHOD)
_APPROACH, _GRASP, _DROP = int(Task.APPROACH), int(Task.GRASP), int(Task.DROP)

if TYPE_CHECKING:  # annotations only: the config imports the methods' registry
    from ei_coordination.config import RobotConfig, WorldConfig


# Each robot's coordination memory: fields of the batch's memory record
# (``controller.MEMORY``), so that the compiled per-robot code reads and writes them as
# one struct (``r.method``) with no reference counting.  The common fields, then each
# method's own (``registry.fields()``).
COMMON_FIELDS = [
    ("method", np.int64),  # Method or NO_METHOD
    ("start_tick", np.int64),
    ("other", np.int64),  # the robot the conflict is with
    ("clear", np.int64),  # consecutive ticks without a pending collision
    ("ended_tick", np.int64),  # when the last method completed, and the fuel gauge then:
    ("ended_fuel", np.float64),  # the end of the active interval, for the robot's timeline
    ("timeouts", np.int64),  # how often the event's method reached max_coordination_s
    ("active_open", np.int64),  # 1 while the event's active interval runs (robot.active_until)
]
FIELDS = COMMON_FIELDS + registry.fields()


class CoordinationState:
    """Per-robot coordination memory of a batch: a view of each field of ``records``
    (a structured array of shape (B,) with at least ``FIELDS``) as an attribute of the
    same name, so Python code reads and writes ``state.method[i]`` while the compiled
    code works on ``records[i]``.  Takes fresh records and starts every robot with no
    method."""

    def __init__(self, records: np.ndarray):
        self.records = records
        for f in FIELDS:
            setattr(self, f[0], records[f[0]])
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
    heading_drive: int  # 1: commands are headings (geometry.head_for; ``Body.heading_drive``)
    arm_approach: int  # 1: the gripper is armed all the while the robot approaches (``Body.point_gripper``)
    inv_dt: float
    restart: int  # 1: a method done with a conflict pending restarts within its event
    active_clear: int  # 1: the active interval ends once no conflict has been pending for clear_ticks

    @classmethod
    def from_config(cls, world: WorldConfig, robot: RobotConfig) -> "MethodParams":
        return cls(clear_ticks=robot.clear_ticks,
                   backoff_ticks=max(1, int(round(robot.aggression_backoff_s / world.dt))),
                   max_ticks=max(1, int(round(robot.max_coordination_s / world.dt))),
                   noise_angle=math.radians(robot.noise_angle_deg),
                   backoff_speed=robot.aggression_backoff_speed, gain=robot.steer_gain,
                   max_speed=world.max_speed, max_turn=world.max_turn_rate,
                   heading_drive=int(world.body.heading_drive),
                   arm_approach=int(world.body.point_gripper), inv_dt=1.0 / world.dt,
                   restart=int(robot.event_end == "resolved"),
                   active_clear=int(robot.active_until == "clear"))


@njit(cache=True, inline="always")
def advance_one(tick, pose, fuel, robot_mask, robot_ids, robot_signal, pending, r, p):
    """Advance a robot's running method by one observation; True when it completed.
    ``pose``, ``fuel`` and the contact rows (L,) are the robot's own observation, ``r``
    its memory record.  (Array arguments are read before any branch: numba pays an
    atomic reference count for an array whose last use is conditional.)"""
    x, y, th = pose[0], pose[1], pose[2]
    seen = 0.0  # the level the robot it is in conflict with displays, if in view
    for j in range(robot_ids.shape[0] if r.method >= 0 else 0):  # only a method reads it
        if robot_mask[j] and robot_ids[j] == r.other:
            seen = max(seen, robot_signal[j])
    r.clear = 0 if pending else r.clear + 1
    m = r.method
    if m < 0:
        return False
    elapsed = tick - r.start_tick
    if p.active_clear and r.active_open and r.clear >= p.clear_ticks and elapsed >= 1:
        close_active(r, tick, fuel)  # the conflict cleared: the rest of the manoeuvre is passive
    finished = advance_method(m, r, p, x, y, th, fuel, seen, r.clear >= p.clear_ticks)
    if elapsed >= p.max_ticks or fuel <= 0.0:
        finished = True
    done = finished and elapsed >= 1
    if done and elapsed >= p.max_ticks:
        r.timeouts += 1
    return done


@njit(cache=True, inline="always")
def close_active(r, tick, fuel):
    """The event's active interval ends at ``tick``: the tick and the fuel gauge then are
    kept for the robot's timeline."""
    r.active_open = 0
    r.ended_tick = tick
    r.ended_fuel = fuel


@njit(cache=True, inline="always")
def end_one(r, tick, fuel):
    """The method completed at ``tick``: the robot has none; the active interval ends
    here unless it ended already (``robot.active_until = "clear"``)."""
    r.method = _NO_METHOD
    if r.active_open:
        close_active(r, tick, fuel)


@njit(cache=True, inline="always")
def command_one(theta, fuel, task_state, task_v, task_w, cs_v, cs_w, target, r, u, p):
    """A robot's command (v, w, grasp, drop, signal, method, numbers read): its
    method's if coordinating, its task's control system's (``cs_v``, ``cs_w``)
    otherwise.  ``theta``, ``fuel`` and the task's state, command straight at its target
    (what a method steers from) and target heading are its own, ``r`` its memory record;
    a method may read one number, ``u``, the next of its stream.  ``p``: ``MethodParams``."""
    m = r.method
    v, w, signal, used = cs_v, cs_w, 0.0, 0
    if m >= 0:
        v, w, signal, used = command_method(m, r, p, theta, target, task_v, task_w, u)
    if fuel <= 0.0:
        return 0.0, 0.0, False, False, 0.0, m, used
    # a point gripper is armed (trigger mode) all the while the robot acquires a puck
    grasp = task_state == _GRASP or (p.arm_approach and task_state == _APPROACH)
    return v, w, grasp, task_state == _DROP, signal, m, used


@njit(cache=True, inline="always")
def write_command(i, pose, fuel, task_state, task_v, task_w, cs_v, cs_w, target, records,
                  rand_buf, rand_ptr, p, out):
    """Robot i's ``command_one`` into ``out`` (``Command.arrays``, indexed by the
    ``CMD_*`` constants), reading its stream (``rand_buf``, ``rand_ptr``:
    ``rng.UniformStreams``)."""
    ptr = rand_ptr[i]
    (out[CMD_V][i], out[CMD_W][i], out[CMD_GRASP][i], out[CMD_DROP][i], out[CMD_SIGNAL][i],
     out[CMD_METHOD][i], used) = command_one(
        pose[i, 2], fuel[i], task_state[i], task_v[i], task_w[i], cs_v[i], cs_w[i], target[i],
        records[i], rand_buf[i, ptr], p)
    rand_ptr[i] = ptr + used


@njit(cache=True)
def command_kernel(pose, fuel, task_state, task_v, task_w, cs_v, cs_w, target, records,
                   rand_buf, rand_ptr, params, out, robots):
    """``command_one`` for each robot index in ``robots``.  ``params``: ``MethodParams`` as
    a record (``params.as_record``)."""
    p = params[0]
    for i in robots:
        write_command(i, pose, fuel, task_state, task_v, task_w, cs_v, cs_w, target, records,
                      rand_buf, rand_ptr, p, out)


def begin(st: CoordinationState, i: int, method: Method, tick: int, pose: np.ndarray,
          other: int, offset: np.ndarray, robot: RobotConfig, draw: Callable[[], float],
          restart: bool = False) -> None:
    """Robot ``i`` starts ``method`` at ``tick`` against robot ``other`` (at ``offset``);
    the method's own ``begin`` sets its fields, drawing from the robot's own stream.
    ``restart``: the same event goes on (its count of timeouts is kept)."""
    st.method[i] = int(method)
    st.start_tick[i] = tick
    st.other[i] = other
    st.clear[i] = 0
    st.active_open[i] = 1  # a restarted manoeuvre reopens the event's active interval
    if not restart:
        st.timeouts[i] = 0
    registry.get(method).begin(st, i, pose, offset, robot, draw)
