"""TeamBots' forage control system: the motor schemas of ``Domains/Forage/forage.java``.

The example control system the TeamBots distribution ships for foraging is a Clay
configuration: in each state of its finite-state acceptor (``i_FSA_ba``) the robot's
steering is a weighted sum (``v_StaticWeightedSum_va``) of motor schemas, each a vector
in the robot's own frame (here: world-frame offsets from its centre, the same thing
rotated):

    WANDER   = avoid + noise + swirl(noise, R + 0.1)
    ACQUIRE  = avoid + attraction(puck) + swirl(puck, R + 0.22) + 0.2 noise
    DELIVER  = avoid + attraction(home) + swirl(home, R + 0.22) + 0.2 noise

and the result's direction is both the steering and the turret heading, its length
(clipped to [0, 1]) the speed as a fraction of the base speed.  The obstacles are every
other robot within 3.0 m (``setObstacleMaxRange``), each as the vector to the nearest
point of its rim (``SimpleN150Sim.getClosestPoint``: the centre offset shortened by R);
the arena's bounds are not obstacles in TeamBots (they clamp a robot's position, they
are not objects ``getObstacles`` lists), so they are not here either.

Each schema follows its ``clay/`` source: ``v_Avoid_va``, ``v_Swirl_vav``,
``v_LinearAttraction_v`` and ``v_Noise_`` (whose new heading every 5 s is drawn from
the robot's own stream, its first period of random length as ``v_Noise_``'s ``accum``
starts at a random fraction of it).  The functions are compiled and take one robot's
contacts, so the headless runner and the robot node run the same numbers.
"""

from __future__ import annotations

import math

from numba import njit

#: ``Units.HUGE``: v_Avoid_va's magnitude inside the safety zone
HUGE = 99999999999999.0


@njit(cache=True, inline="always")
def best_turn(start, finish):
    """``Units.BestTurnRad``: the signed turn in (-pi, pi] from ``start`` to ``finish``."""
    rot = (finish - start) % (2.0 * math.pi)
    if rot > math.pi:
        rot -= 2.0 * math.pi
    return rot


@njit(cache=True, inline="always")
def rim(ox, oy, radius):
    """The obstacle vector of a robot whose centre is at offset (ox, oy): its distance to
    the rim (``getClosestPoint``: 0 inside the disc) and its unit direction."""
    d = math.sqrt(ox * ox + oy * oy)
    if d <= 0.0:
        return 0.0, 1.0, 0.0  # Vec2's default direction, +x
    r = d - radius if d >= radius else 0.0
    return r, ox / d, oy / d


@njit(cache=True, inline="always")
def avoid(robot_offset, robot_mask, radius, sphere, safety):
    """``v_Avoid_va(sphere, safety)``: each obstacle pushes away with magnitude 1 at the
    safety zone falling linearly to 0 at the sphere, ``HUGE`` inside the safety zone;
    a sum longer than 1 is cut to the largest single magnitude.  Returns (x, y)."""
    sx, sy, max_mag = 0.0, 0.0, 0.0
    for j in range(robot_offset.shape[0]):
        if robot_mask[j]:
            r, ux, uy = rim(robot_offset[j, 0], robot_offset[j, 1], radius)
            if r < safety:
                mag = HUGE
            elif r < sphere:
                mag = (sphere - r) / (sphere - safety)
            else:
                mag = 0.0
            sx -= mag * ux
            sy -= mag * uy
            max_mag = max(max_mag, mag)
    n = math.sqrt(sx * sx + sy * sy)
    if n > 1.0:
        sx, sy = sx * max_mag / n, sy * max_mag / n
    return sx, sy


@njit(cache=True, inline="always")
def swirl(robot_offset, robot_mask, radius, sphere, safety, ref):
    """``v_Swirl_vav(sphere, safety)`` round the goal direction ``ref`` (rad): every
    obstacle less than 90 deg off the goal adds a vector at right angles to it, on the
    side that passes it towards the goal, of magnitude 1 inside the safety zone falling
    linearly to 0 at the sphere; the sum is set to the largest single magnitude.
    Returns (x, y)."""
    sx, sy, max_mag = 0.0, 0.0, 0.0
    for j in range(robot_offset.shape[0]):
        if robot_mask[j]:
            ox, oy = robot_offset[j, 0], robot_offset[j, 1]
            r, _, _ = rim(ox, oy, radius)
            t = math.atan2(oy, ox)
            turn = -best_turn(ref, t)
            if abs(turn) < math.pi / 2:
                side = t - math.pi / 2 if turn < 0 else t + math.pi / 2
                if r < safety:
                    mag = 1.0
                elif r < sphere:
                    mag = (sphere - r) / (sphere - safety)
                else:
                    mag = 0.0
                sx += mag * math.cos(side)
                sy += mag * math.sin(side)
                max_mag = max(max_mag, mag)
    n = math.sqrt(sx * sx + sy * sy)
    if n > 0.0:
        return sx * max_mag / n, sy * max_mag / n
    return 0.0, 0.0


@njit(cache=True, inline="always")
def attraction(gx, gy, controlled, dead):
    """``v_LinearAttraction_v(controlled, dead)`` towards the goal at offset (gx, gy):
    magnitude 1 outside the controlled zone, falling linearly to 0 at the dead zone."""
    r = math.sqrt(gx * gx + gy * gy)
    if r < dead or r <= 0.0:
        return 0.0, 0.0
    mag = 1.0 if r >= controlled else (r - dead) / (controlled - dead)
    return mag * gx / r, mag * gy / r


@njit(cache=True, inline="always")
def noise_one(r, u_heading, u_phase, period_ticks):
    """``v_Noise_(period)``: count down the robot's noise timer (``r``: its memory
    record); when it runs out draw a new uniform heading from ``u_heading``, the timer
    set to the period, or, on the first tick of the trial (fresh memory), to a random
    fraction ``u_phase`` of it.  Returns how many numbers it read (0 or 2)."""
    r.wander_left -= 1
    if r.wander_left > 0:
        return 0
    first = r.wander_left < 0
    r.wander_heading = u_heading * 2.0 * math.pi
    r.wander_left = 1 + int(u_phase * period_ticks) if first else int(period_ticks)
    return 2


@njit(cache=True, inline="always")
def forage_vector(wander, gx, gy, noise_heading, robot_offset, robot_mask, p):
    """The forage control system's output vector (x, y) for one robot: the WANDER sum if
    ``wander``, else ACQUIRE's or DELIVER's towards the goal at offset (gx, gy) (the
    nearest puck, or home); ``p``: ``fsm.TaskParams``."""
    R = p.grip_offset  # the robot's radius
    ax, ay = avoid(robot_offset, robot_mask, R, p.avoid_sphere, R + p.avoid_safety)
    nx, ny = math.cos(noise_heading), math.sin(noise_heading)
    if wander:
        wx, wy = swirl(robot_offset, robot_mask, R, p.swirl_sphere, R + p.swirl_noise_safety,
                       noise_heading)
        return ax + nx + wx, ay + ny + wy
    tx, ty = attraction(gx, gy, p.slow_radius, 0.0)
    wx, wy = swirl(robot_offset, robot_mask, R, p.swirl_sphere, R + p.swirl_safety,
                   math.atan2(gy, gx))
    k = p.task_noise_weight
    return ax + tx + wx + k * nx, ay + ty + wy + k * ny
