"""The conflict detector: a pending collision with another robot, from the observation.

A conflict is pending when another robot is closer than ``conflict_range`` (centre to
centre) and inside the cone of ``conflict_fov_deg`` ahead of the robot.  The detector
reports the nearest such robot: the one the coordination method deals with.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ei_coordination.config import RobotConfig
from ei_msgs_py.records import Observation

from .geometry import in_cone, nearest


@dataclass
class Conflicts:
    pending: np.ndarray  # (B,) bool
    column: np.ndarray  # (B,) robot column of the nearest pending conflict
    other: np.ndarray  # (B,) its robot id (-1 if none)
    offset: np.ndarray  # (B, 2) world offset to it


class ConflictDetector:
    def __init__(self, cfg: RobotConfig):
        self.range = cfg.conflict_range
        self.cos_half = math.cos(math.radians(min(cfg.conflict_fov_deg, 360.0)) / 2)

    def detect(self, obs: Observation, heading: np.ndarray) -> Conflicts:
        ro = obs.robot_offset
        b = obs.size
        if ro.shape[1] == 0:
            return Conflicts(np.zeros(b, dtype=bool), np.zeros(b, dtype=np.int64),
                             np.full(b, -1, dtype=np.int64), np.zeros((b, 2)))
        dist = np.hypot(ro[..., 0], ro[..., 1])
        cand = obs.robot_mask & (dist < self.range) & in_cone(ro, dist, heading, self.cos_half)
        j, d = nearest(np.where(cand, dist, np.inf))
        pending = np.isfinite(d)
        rows = np.arange(b)
        other = np.where(pending, obs.robot_ids[rows, j], -1)
        return Conflicts(pending, j, other, ro[rows, j])
