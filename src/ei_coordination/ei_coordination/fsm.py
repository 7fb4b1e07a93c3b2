"""The foraging task: a finite-state machine computed from the observation.

    SEARCH --puck seen--> APPROACH --puck in gripper--> GRASP --carrying--> CARRY
      ^                      |                                                |
      +------puck lost-------+                    DROP <--inside home---------+
      +------------------------------- dropped ------+

COORDINATE is an interrupt on top of any task state (``controller.py``): while a
method runs the robot is in COORDINATE, and it returns to the task state its
observation implies when the method completes.  DEAD: the fuel tank is empty.

Every task state is a function of the current observation (and, in SEARCH, of the
robot's wander heading), so the task needs no memory but the wander timer (``FIELDS``,
part of the robot's memory record, ``controller.MEMORY``).
The per-robot functions here are compiled (numba) and composed by the controller's
per-tick kernel.
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numba import njit

if TYPE_CHECKING:  # annotations only: the config imports the methods' registry
    from ei_coordination.config import RobotConfig, WorldConfig


from ei_coordination.forage import forage_vector, noise_one
from ei_coordination.geometry import head_for, steer


class Task(IntEnum):
    SEARCH = 0
    APPROACH = 1
    GRASP = 2
    CARRY = 3
    DROP = 4
    COORDINATE = 5
    DEAD = 6


_SEARCH, _APPROACH, _GRASP, _CARRY, _DROP = (int(Task.SEARCH), int(Task.APPROACH), int(Task.GRASP),
                                            int(Task.CARRY), int(Task.DROP))


class TaskParams(NamedTuple):
    """The task layer's constants, as one compiled-code argument."""

    ignore_radius: float  # pucks this close to home are not sought
    drop_radius: float
    gripper_range: float
    cos_grip: float
    gain: float
    max_speed: float
    max_turn: float
    arena: float
    wall_margin: float
    wander_ticks: float
    heading_drive: int  # 1: commands are headings (geometry.head_for; ``world.body``)
    point_gripper: int  # 1: a puck is in the gripper near the point R ahead (``world.body``)
    inv_dt: float
    slow_radius: float  # slow down linearly within this of the target (0: never)
    grip_offset: float  # the gripper point, this far ahead (a point gripper)
    capture2: float  # squared capture radius around it (a point gripper)
    forage: int  # 1: the steering of forage.java's control system (``robot.control``)
    noise_ticks: float  # its noise vector's period, in ticks
    avoid_sphere: float
    avoid_safety: float  # beyond R
    swirl_sphere: float
    swirl_safety: float  # beyond R, round the target and home
    swirl_noise_safety: float  # beyond R, round the noise vector
    task_noise_weight: float

    @classmethod
    def from_config(cls, world: WorldConfig, robot: RobotConfig) -> "TaskParams":
        return cls(ignore_radius=robot.ignore_home_radius,
                   drop_radius=robot.drop_fraction * world.home_radius,
                   gripper_range=world.gripper_range,
                   cos_grip=math.cos(math.radians(world.gripper_fov_deg) / 2),
                   gain=robot.steer_gain, max_speed=world.max_speed, max_turn=world.max_turn_rate,
                   arena=world.arena_size, wall_margin=robot.wall_margin,
                   wander_ticks=robot.wander_turn_interval_s / world.dt,
                   heading_drive=int(world.body.heading_drive),
                   point_gripper=int(world.body.point_gripper), inv_dt=1.0 / world.dt,
                   slow_radius=robot.approach_slow_radius, grip_offset=world.robot_radius,
                   capture2=world.gripper_capture_radius ** 2,
                   forage=int(robot.control == "forage"),
                   noise_ticks=robot.wander_turn_interval_s / world.dt,
                   avoid_sphere=robot.avoid_sphere, avoid_safety=robot.avoid_safety,
                   swirl_sphere=robot.swirl_sphere, swirl_safety=robot.swirl_safety,
                   swirl_noise_safety=robot.swirl_noise_safety,
                   task_noise_weight=robot.task_noise_weight)


# The wander timer's memory: fields of the batch's memory record (``controller.MEMORY``).
FIELDS = [("wander_heading", np.float64), ("wander_left", np.int64)]


@njit(cache=True, inline="always")
def wander_one(pose, r, u_heading, u_time, p):
    """The wander heading's timer: the forage control system's noise vector
    (``forage.noise_one``, a fixed period) or the direct control's wander."""
    if p.forage:
        return noise_one(r, u_heading, u_time, p.noise_ticks)
    return direct_wander_one(pose, r, u_heading, u_time, p)


@njit(cache=True, inline="always")
def direct_wander_one(pose, r, u_heading, u_time, p):
    """Count down a robot's wander timer (``r``: its memory record); when it runs out,
    or the heading points at a nearby wall, draw a new heading from the next two numbers
    of its stream, ``u_heading`` and ``u_time``.  Returns how many numbers it read."""
    r.wander_left -= 1
    x, y = pose[0], pose[1]
    cx, cy = math.cos(r.wander_heading), math.sin(r.wander_heading)
    m, s = p.wall_margin, p.arena
    wall = (x < m and cx < 0) or (x > s - m and cx > 0) or (y < m and cy < 0) or (y > s - m and cy > 0)
    if not (wall or r.wander_left <= 0):
        return 0
    if wall:
        inward = math.atan2(s / 2 - y, s / 2 - x)
        r.wander_heading = inward + (u_heading - 0.5) * math.pi / 2
    else:
        r.wander_heading = (2.0 * u_heading - 1.0) * math.pi
    r.wander_left = 1 + int(-math.log(1.0 - u_time) * p.wander_ticks)
    return 2


@njit(cache=True, inline="always")
def task_one(pose, carrying, home, puck_offset, puck_mask, wander_heading, p):
    """One robot's task state, target heading and task command (state, target, v, w),
    from its own observation row: pose (3,), carrying, home offset (2,), the pucks it
    sees (K, 2) with their mask (K,), and its wander heading."""
    th = pose[2]
    gx, gy = home[0], home[1]
    # the nearest visible puck that is not near home (where it counts as delivered)
    best2, bx, by = math.inf, 0.0, 0.0
    hr2 = p.ignore_radius * p.ignore_radius
    for k in range(puck_offset.shape[0]):
        if puck_mask[k]:
            ox, oy = puck_offset[k, 0], puck_offset[k, 1]
            d2 = ox * ox + oy * oy
            if d2 < best2 and (ox - gx) ** 2 + (oy - gy) ** 2 > hr2:
                best2, bx, by = d2, ox, oy
    dist = math.inf  # to the target, for slowing down near it
    if carrying:
        dist = math.sqrt(gx * gx + gy * gy)
        state = _DROP if dist <= p.drop_radius else _CARRY
        target = math.atan2(gy, gx)
    elif best2 < math.inf:
        gx, gy = bx, by
        dist = math.sqrt(best2)
        hx, hy = math.cos(th), math.sin(th)
        if p.point_gripper:  # the puck's centre near the gripper point, R ahead
            ex, ey = bx - p.grip_offset * hx, by - p.grip_offset * hy
            grip = ex * ex + ey * ey < p.capture2
        else:
            grip = dist <= p.gripper_range and bx * hx + by * hy >= dist * p.cos_grip
        state = _GRASP if grip else _APPROACH
        target = math.atan2(by, bx)
    else:
        state = _SEARCH
        target = wander_heading
        gx, gy = 0.0, 0.0
    if p.heading_drive:
        speed = p.max_speed
        if p.slow_radius > 0.0 and dist < p.slow_radius:  # v_LinearAttraction_v
            speed = p.max_speed * dist / p.slow_radius
        v, w = head_for(target, th, speed, p.inv_dt)
    else:
        v, w = steer(target, th, p.gain, p.max_speed, p.max_turn)
    return state, target, v, w, gx, gy


@njit(cache=True, inline="always")
def control_one(pose, state, v, w, gx, gy, wander_heading, robot_offset, robot_mask, p):
    """The task's command (v, w): with the forage control system, the direction and
    length of its motor-schema sum (``forage.forage_vector``: WANDER while searching or
    putting a puck down, ACQUIRE while approaching or grasping, DELIVER while carrying),
    the length clipped to [0, 1] of the base speed; with direct control, (v, w) as
    ``task_one`` computed them, straight at the goal."""
    if not p.forage:
        return v, w
    wander = state == _SEARCH or state == _DROP
    fx, fy = forage_vector(wander, gx, gy, wander_heading, robot_offset, robot_mask, p)
    n = math.sqrt(fx * fx + fy * fy)
    heading = math.atan2(fy, fx) if n > 0.0 else pose[2]
    speed = p.max_speed * min(n, 1.0)
    if p.heading_drive:
        return head_for(heading, pose[2], speed, p.inv_dt)
    return steer(heading, pose[2], p.gain, speed, p.max_turn)
