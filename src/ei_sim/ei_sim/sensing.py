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

from ei_coordination.config import WorldConfig
from ei_msgs_py.records import Observation

from .world import PuckState, World


class Sensors:
    """Precomputes the constant parts (cone cosine, identity mask) of the sensing."""

    def __init__(self, cfg: WorldConfig, n_robots: int, n_pucks: int):
        self.cfg = cfg
        self.cos_half_fov = math.cos(math.radians(cfg.vision_fov_deg) / 2)
        self.not_self = ~np.eye(n_robots, dtype=bool)
        self.ids = np.arange(n_robots)
        self.ids_row = np.broadcast_to(self.ids, (n_robots, n_robots))

    def observe(self, world: World) -> Observation:
        c = self.cfg
        pos, th = world.robot_pos, world.robot_theta
        heading = np.stack([np.cos(th), np.sin(th)], axis=1)

        # pucks: range and cone (cos test, no arctan), free only
        pd = world.puck_pos[None, :, :] - pos[:, None, :]
        pdist = np.hypot(pd[..., 0], pd[..., 1])
        along = pd[..., 0] * heading[:, 0:1] + pd[..., 1] * heading[:, 1:2]
        pmask = (pdist <= c.vision_range) & (along >= pdist * self.cos_half_fov)
        pmask &= (world.puck_state == PuckState.FREE)[None, :]

        # robots: range all round
        rd = pos[None, :, :] - pos[:, None, :]
        rdist = np.hypot(rd[..., 0], rd[..., 1])
        rmask = (rdist <= c.robot_sense_range) & self.not_self
        n = world.n
        return Observation(
            tick=world.tick,
            robot_id=self.ids,
            pose=np.column_stack([pos, th]),
            velocity=world.robot_vel,
            fuel=world.fuel,
            carrying=world.carrying >= 0,
            home=world.home[None, :] - pos,
            puck_offset=pd,
            puck_mask=pmask,
            robot_offset=rd,
            robot_velocity=np.broadcast_to(world.robot_vel[None, :, 0:2], (n, n, 2)),
            robot_signal=np.broadcast_to(world.signal[None, :], (n, n)),
            robot_ids=self.ids_row,
            robot_mask=rmask,
        )
