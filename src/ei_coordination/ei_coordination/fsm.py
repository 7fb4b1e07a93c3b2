"""The foraging task: a finite-state machine computed from the observation.

    SEARCH --puck seen--> APPROACH --puck in gripper--> GRASP --carrying--> CARRY
      ^                      |                                                |
      +------puck lost-------+                    DROP <--inside home---------+
      +------------------------------- dropped ------+

COORDINATE is an interrupt on top of any task state (see ``controller.py``): while a
method runs the robot is in COORDINATE and returns to the task state its observation
implies when the method completes.  DEAD: the fuel tank is empty.

Every task state is a function of the current observation (and, for SEARCH, of the
robot's wander heading), so the FSM needs no memory beyond the coordination state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from ei_coordination.config import RobotConfig, WorldConfig
from ei_msgs_py.records import Observation

from .geometry import in_cone, nearest, wrap


class Task(IntEnum):
    SEARCH = 0
    APPROACH = 1
    GRASP = 2
    CARRY = 3
    DROP = 4
    COORDINATE = 5
    DEAD = 6


@dataclass
class TaskView:
    """The task layer's reading of one observation batch."""

    state: np.ndarray  # (B,) Task
    heading: np.ndarray  # (B, 2) unit heading vectors
    target_heading: np.ndarray  # (B,) where the task wants to go (rad)
    v: np.ndarray  # (B,) task command
    w: np.ndarray
    grasp: np.ndarray  # (B,) bool
    drop: np.ndarray  # (B,) bool


class TaskLayer:
    """Search/wander, approach, grasp, carry home, drop."""

    def __init__(self, world: WorldConfig, robot: RobotConfig):
        self.world = world
        self.robot = robot
        self.cos_grip = math.cos(math.radians(world.gripper_fov_deg) / 2)
        self.drop_radius = 0.8 * world.home_radius  # drop with the centre well inside home

    def read(self, obs: Observation, wander_heading: np.ndarray) -> TaskView:
        wc = self.world
        th = obs.pose[:, 2]
        heading = np.stack([np.cos(th), np.sin(th)], axis=1)
        carrying = obs.carrying
        home_dist = np.hypot(obs.home[:, 0], obs.home[:, 1])
        in_home = home_dist <= self.drop_radius

        # the nearest visible puck that is not already inside the home region
        po = obs.puck_offset
        pdist = np.hypot(po[..., 0], po[..., 1])
        ph = po - obs.home[:, None, :]
        usable = obs.puck_mask & (np.hypot(ph[..., 0], ph[..., 1]) > wc.home_radius)
        k, nd = nearest(np.where(usable, pdist, np.inf))
        has_puck = np.isfinite(nd) & ~carrying
        b = np.arange(obs.size)
        p_off = po[b, k] if po.shape[1] else np.zeros((obs.size, 2))
        grip = has_puck & (nd <= wc.gripper_range)
        if po.shape[1]:
            grip &= in_cone(p_off[:, None, :], nd[:, None], heading, self.cos_grip)[:, 0]

        state = np.where(carrying, np.where(in_home, Task.DROP, Task.CARRY),
                         np.where(has_puck, np.where(grip, Task.GRASP, Task.APPROACH), Task.SEARCH))
        target = np.where(carrying, np.arctan2(obs.home[:, 1], obs.home[:, 0]),
                          np.where(has_puck, np.arctan2(p_off[:, 1], p_off[:, 0]), wander_heading))
        v, w = self.steer(target, th)
        return TaskView(state=state, heading=heading, target_heading=target, v=v, w=w,
                        grasp=state == Task.GRASP, drop=state == Task.DROP)

    def steer(self, target: np.ndarray, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Turn toward ``target``; slow down while the heading error is large."""
        wc, rc = self.world, self.robot
        err = wrap(target - theta)
        w = np.clip(rc.steer_gain * err, -wc.max_turn_rate, wc.max_turn_rate)
        v = wc.max_speed * np.clip(np.cos(err), 0.0, 1.0)
        return v, w

    def steer_either_way(self, target: np.ndarray, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Move along ``target`` forwards or backwards, whichever needs less turning."""
        wc, rc = self.world, self.robot
        err = wrap(target - theta)
        back = np.abs(err) > math.pi / 2
        err = np.where(back, wrap(err - math.pi), err)
        w = np.clip(rc.steer_gain * err, -wc.max_turn_rate, wc.max_turn_rate)
        v = wc.max_speed * np.clip(np.cos(err), 0.0, 1.0) * np.where(back, -1.0, 1.0)
        return v, w

    def wall_bound(self, pose: np.ndarray, wander_heading: np.ndarray) -> np.ndarray:
        """Robots near a wall whose wander heading points at it (they turn back in)."""
        s, m = self.world.arena_size, self.robot.wall_margin
        x, y = pose[:, 0], pose[:, 1]
        cx, cy = np.cos(wander_heading), np.sin(wander_heading)
        return (((x < m) & (cx < 0)) | ((x > s - m) & (cx > 0))
                | ((y < m) & (cy < 0)) | ((y > s - m) & (cy > 0)))
