"""**Repel**: move directly away from the other robot (forwards or backwards, whichever
turns less) for a random distance in [``repel_min_distance``, ``repel_max_distance``],
then done."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ei_coordination.geometry import head_for, steer_either_way
from ei_coordination.methods.registry import register

FIELDS = [
    ("repel_dir", np.float64, (2,)),  # unit vector away from the other robot
    ("repel_origin", np.float64, (2,)),
    ("repel_target", np.float64),  # m
]


def begin(st, i, pose, offset, robot, draw) -> None:
    ox, oy = float(offset[0]), float(offset[1])
    d = math.hypot(ox, oy)
    st.repel_dir[i] = (-ox / d, -oy / d) if d > 0 else (1.0, 0.0)
    st.repel_origin[i] = pose[i, 0:2]
    st.repel_target[i] = (robot.repel_min_distance
                          + draw() * (robot.repel_max_distance - robot.repel_min_distance))


@njit(cache=True, inline="always")
def advance(r, p, x, y, th, fuel, seen, is_clear):
    return math.hypot(x - r.repel_origin[0], y - r.repel_origin[1]) >= r.repel_target


@njit(cache=True, inline="always")
def command(r, p, theta, target, task_v, task_w, u):
    away = math.atan2(r.repel_dir[1], r.repel_dir[0])
    if p.heading_drive:  # the body drives in reverse where that turns less
        v, w = head_for(away, theta, p.max_speed, p.inv_dt)
    else:
        v, w = steer_either_way(away, theta, p.gain, p.max_speed, p.max_turn)
    return v, w, 0.0, 0


register("repel", advance=advance, command=command, begin=begin, fields=FIELDS,
         rate=2.0)  # units/s: ours (docs/configuration.md)
