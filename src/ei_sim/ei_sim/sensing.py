"""What each robot senses: its local observation, for all robots at once.

Pure core.  A few array operations per tick over the robot-robot and robot-puck
offset matrices; the result is an :class:`~ei_msgs_py.records.Observation` batch
with one column per puck and per robot, masked to what each robot's sensors reach:

* pucks: within ``vision_range`` and inside the ``vision_fov_deg`` cone ahead, and
  free (not carried, not delivered);
* robots: within ``robot_sense_range`` all round (dead robots too: they are obstacles),
  with their world velocity and displayed signal (the aggression "light").
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ei_coordination.config import WorldConfig
from ei_msgs_py.records import Observation

from .world import PuckState, World


@njit(cache=True)
def _sense_kernel(pos, theta, vel, signal, puck_pos, puck_free, vision_range, cos_half_fov,
                  sense_range):
    n, m = pos.shape[0], puck_pos.shape[0]
    vision_range2, sense_range2 = vision_range * vision_range, sense_range * sense_range
    pose = np.empty((n, 3))
    pd = np.empty((n, m, 2))
    pmask = np.zeros((n, m), dtype=np.bool_)
    rd = np.empty((n, n, 2))
    rv = np.empty((n, n, 2))
    rs = np.empty((n, n))
    rmask = np.zeros((n, n), dtype=np.bool_)
    for i in range(n):
        pose[i, 0], pose[i, 1], pose[i, 2] = pos[i, 0], pos[i, 1], theta[i]
        x, y = pos[i, 0], pos[i, 1]
        hx, hy = math.cos(theta[i]), math.sin(theta[i])
        for k in range(m):
            ox, oy = puck_pos[k, 0] - x, puck_pos[k, 1] - y
            pd[i, k, 0], pd[i, k, 1] = ox, oy
            if puck_free[k]:
                d2 = ox * ox + oy * oy
                if d2 <= vision_range2:
                    pmask[i, k] = ox * hx + oy * hy >= math.sqrt(d2) * cos_half_fov
        for j in range(n):
            ox, oy = pos[j, 0] - x, pos[j, 1] - y
            rd[i, j, 0], rd[i, j, 1] = ox, oy
            rv[i, j, 0], rv[i, j, 1] = vel[j, 0], vel[j, 1]
            rs[i, j] = signal[j]
            rmask[i, j] = j != i and ox * ox + oy * oy <= sense_range2
    return pose, pd, pmask, rd, rv, rs, rmask


class Sensors:
    """All robots' observations of a world, one compiled loop per tick."""

    def __init__(self, cfg: WorldConfig, n_robots: int, n_pucks: int):
        self.cfg = cfg
        self.cos_half_fov = math.cos(math.radians(cfg.vision_fov_deg) / 2)
        self.ids = np.arange(n_robots)
        self.ids_row = np.broadcast_to(self.ids, (n_robots, n_robots))

    def observe(self, world: World) -> Observation:
        c = self.cfg
        pos = world.robot_pos
        pose, pd, pmask, rd, rv, rs, rmask = _sense_kernel(
            pos, world.robot_theta, world.robot_vel, world.signal, world.puck_pos,
            world.puck_state == _FREE, c.vision_range, self.cos_half_fov, c.robot_sense_range)
        return Observation(
            tick=world.tick,
            robot_id=self.ids,
            pose=pose,
            velocity=world.robot_vel,
            fuel=world.fuel.copy(),
            carrying=world.carrying >= 0,
            home=world.home - pos,
            puck_offset=pd,
            puck_mask=pmask,
            robot_offset=rd,
            robot_velocity=rv,
            robot_signal=rs,
            robot_ids=self.ids_row,
            robot_mask=rmask,
        )


_FREE = int(PuckState.FREE)
