"""**Noise**: keep doing the task but with strong random heading noise (uniform in
+-``noise_angle_deg`` each tick) at full speed; collisions are allowed.  Complete when
no collision has been pending for ``clear_ticks`` ticks."""

from __future__ import annotations

from numba import njit

from ei_coordination.geometry import head_for, steer
from ei_coordination.methods.registry import register


@njit(cache=True, inline="always")
def advance(r, p, x, y, th, fuel, seen, is_clear):
    return is_clear


@njit(cache=True, inline="always")
def command(r, p, theta, target, task_v, task_w, u):
    noisy = target + p.noise_angle * (2.0 * u - 1.0)
    if p.heading_drive:
        v, w = head_for(noisy, theta, p.max_speed, p.inv_dt)
    else:
        _, w = steer(noisy, theta, p.gain, p.max_speed, p.max_turn)
        v = p.max_speed
    return v, w, 0.0, 1


register("noise", advance=advance, command=command, rate=0.5)  # units/s: ours (docs/configuration.md)
