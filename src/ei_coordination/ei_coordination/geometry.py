"""Scalar geometry shared by the compiled per-tick kernels (numba, nopython)."""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, inline="always")
def wrap(a: float) -> float:
    """An angle to (-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a))


@njit(cache=True, inline="always")
def steer(target: float, theta: float, gain: float, max_speed: float, max_turn: float):
    """Turn toward ``target``; slow down while the heading error is large."""
    err = wrap(target - theta)
    w = min(max(gain * err, -max_turn), max_turn)
    v = max_speed * min(max(math.cos(err), 0.0), 1.0)
    return v, w


@njit(cache=True, inline="always")
def steer_either_way(target: float, theta: float, gain: float, max_speed: float, max_turn: float):
    """Move along ``target`` forwards or backwards, whichever needs less turning."""
    err = wrap(target - theta)
    sign = 1.0
    if abs(err) > math.pi / 2:
        err = wrap(err - math.pi)
        sign = -1.0
    w = min(max(gain * err, -max_turn), max_turn)
    v = sign * max_speed * min(max(math.cos(err), 0.0), 1.0)
    return v, w


@njit(cache=True, inline="always")
def head_for(target: float, theta: float, speed: float, inv_dt: float):
    """A command to a heading drive (``Body.heading_drive``): drive at ``speed`` toward
    the heading ``target``.  The turn ``w`` would face it in one control period; the
    world turns at most ``max_turn_rate`` and drives in reverse when the body is more
    than 90 deg off, as SimpleN150Sim's ``setSteerHeading`` / ``setSpeed`` do."""
    return speed, wrap(target - theta) * inv_dt
