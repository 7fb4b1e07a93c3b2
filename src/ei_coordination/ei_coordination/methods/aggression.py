"""**Aggression** (Vaughan et al. 2000): draw an aggression level in (0, 1] and show it
on the displayed signal.  A robot that sees the robot it is in conflict with display a
higher level concedes: it backs away for ``aggression_backoff_s`` and is then done.
Otherwise it keeps going and is done when clear (as Noise)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ei_coordination.geometry import head_for
from ei_coordination.methods.registry import register

FIELDS = [
    ("level", np.float64),  # the level shown (0 = none)
    ("backoff", np.int64),  # ticks left backing away (0 = not conceding)
    ("backoff_dir", np.float64, (2,)),  # a heading drive: the line it backs away along
]


def begin(st, i, pose, offset, robot, draw) -> None:
    st.backoff[i] = 0
    st.level[i] = 1.0 - draw()  # in (0, 1]


@njit(cache=True, inline="always")
def advance(r, p, x, y, th, fuel, seen, is_clear):
    if r.backoff > 0:  # conceding: back away until the time is up
        r.backoff -= 1
        return r.backoff == 0
    if seen > r.level:
        r.backoff = p.backoff_ticks
        if p.heading_drive:  # back away along the line it faces now
            r.backoff_dir[0], r.backoff_dir[1] = -math.cos(th), -math.sin(th)
        return False
    return is_clear


@njit(cache=True, inline="always")
def command(r, p, theta, target, task_v, task_w, u):
    v, w = task_v, task_w
    if r.backoff > 0:
        if p.heading_drive:  # straight back: the body reverses at once
            v, w = head_for(math.atan2(r.backoff_dir[1], r.backoff_dir[0]), theta,
                            p.backoff_speed * p.max_speed, p.inv_dt)
        else:
            v = -p.backoff_speed * p.max_speed
            w = 0.0
    return v, w, r.level, 0


register("aggression", advance=advance, command=command, begin=begin, fields=FIELDS,
         rate=1.0)  # units/s: ours (docs/configuration.md)
