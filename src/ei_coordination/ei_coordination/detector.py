"""The conflict detector: a pending collision with another robot, from the observation.

A conflict is pending when another robot is closer than ``conflict_range`` (centre to
centre) and inside the cone of ``conflict_fov_deg`` ahead of the robot.  The detector
reports the nearest such robot: the one the coordination method deals with.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from numba import njit

from ei_coordination.config import RobotConfig


class DetectParams(NamedTuple):
    conflict_range: float
    cos_half: float
    range2: float  # conflict_range squared (the aligned EI's tracker, ``aligned.track_one``)

    @classmethod
    def from_config(cls, cfg: RobotConfig) -> "DetectParams":
        return cls(cfg.conflict_range, math.cos(math.radians(min(cfg.conflict_fov_deg, 360.0)) / 2),
                   cfg.conflict_range * cfg.conflict_range)


@njit(cache=True, inline="always")
def detect_one(pose, robot_offset, robot_mask, robot_ids, p):
    """One robot's nearest pending collision, from its own observation row (pose (3,),
    the robots it senses (L, 2) with mask and ids (L,)): (pending, other id, offset x,
    offset y)."""
    hx, hy = math.cos(pose[2]), math.sin(pose[2])
    best2 = p.conflict_range * p.conflict_range
    other, bx, by = -1, 0.0, 0.0
    for j in range(robot_offset.shape[0]):
        if robot_mask[j]:
            ox, oy = robot_offset[j, 0], robot_offset[j, 1]
            d2 = ox * ox + oy * oy
            if d2 < best2 and ox * hx + oy * hy >= math.sqrt(d2) * p.cos_half:
                best2, other, bx, by = d2, robot_ids[j], ox, oy
    return other >= 0, other, bx, by
