"""The forage control system: the motor schemas of ``Domains/Forage/forage.java``.

The example control system the paper's simulator ships for foraging (docs/world.md) is a Clay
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
the arena's bounds are not obstacles there (they clamp a robot's position, they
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
#: an obstacle whose direction's cosine with the goal's is below -BEHIND_MARGIN is behind
#: it (more than 90 deg off) beyond any rounding of ``atan2`` and ``best_turn``
BEHIND_MARGIN = 1e-9


@njit(cache=True, inline="always")
def best_turn(start, finish):
    """``Units.BestTurnRad``: the signed turn in (-pi, pi] from ``start`` to ``finish``."""
    rot = (finish - start) % (2.0 * math.pi)
    if rot > math.pi:
        rot -= 2.0 * math.pi
    return rot


@njit(cache=True, inline="always")
def avoid_and_swirl(robot_offset, robot_mask, radius, a_sphere, a_safety, s_sphere, s_safety,
                    ref):
    """``v_Avoid_va(a_sphere, a_safety)`` and ``v_Swirl_vav(s_sphere, s_safety)`` round
    the goal direction ``ref`` (rad), in one pass over the robots
    in view; returns (avoid x, y, swirl x, y).  Each robot is an obstacle at the nearest
    point of its rim (``SimpleN150Sim.getClosestPoint``: r = centre distance - R).

    * avoid: each obstacle pushes directly away with magnitude 1 at the safety zone falling
      linearly to 0 at the sphere, ``HUGE`` inside the safety zone; a sum longer than 1 is
      cut to the largest single magnitude.
    * swirl: each obstacle less than 90 deg off the goal adds a unit vector at right angles
      to it, on the side that passes it (``Units.BestTurnRad``'s sign: one to the left of
      the goal is passed on the right), of magnitude 1 inside the safety zone falling
      linearly to 0 at the sphere; the sum is set to the largest single magnitude.

    An obstacle beyond both spheres, which adds nothing to either, is skipped before any
    square root; and one clearly behind the goal direction (more than 90 deg off it by a
    margin of 1e-9 in the cosine, a million times the rounding of either test) is left out
    of the swirl before its ``atan2``: the exact test would leave it out too, so the sums
    are the same numbers bit for bit (``tests/test_forage.py``), at about half the swirl's
    arc tangents."""
    ax, ay, a_max, sx, sy, s_max = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    reach = max(a_sphere, s_sphere)
    far2 = (reach + radius) * (reach + radius)  # beyond both spheres: no sqrt needed
    rx, ry = math.cos(ref), math.sin(ref)  # the goal direction, for the behind test
    for j in range(robot_offset.shape[0]):
        if not robot_mask[j]:
            continue
        ox, oy = robot_offset[j, 0], robot_offset[j, 1]
        d2 = ox * ox + oy * oy
        if d2 >= far2:
            continue
        d = math.sqrt(d2)
        r = d - radius if d >= radius else 0.0
        if r >= reach:
            continue
        ux, uy = (ox / d, oy / d) if d > 0.0 else (1.0, 0.0)  # Vec2's default direction
        if r < a_sphere:
            mag = HUGE if r < a_safety else (a_sphere - r) / (a_sphere - a_safety)
            ax -= mag * ux
            ay -= mag * uy
            a_max = max(a_max, mag)
        if r < s_sphere and ox * rx + oy * ry >= -BEHIND_MARGIN * d:
            t = math.atan2(oy, ox)
            turn = -best_turn(ref, t)
            if abs(turn) < math.pi / 2:
                side = t - math.pi / 2 if turn < 0 else t + math.pi / 2
                mag = 1.0 if r < s_safety else (s_sphere - r) / (s_sphere - s_safety)
                sx += mag * math.cos(side)
                sy += mag * math.sin(side)
                s_max = max(s_max, mag)
    n = math.sqrt(ax * ax + ay * ay)
    if n > 1.0:
        ax, ay = ax * a_max / n, ay * a_max / n
    n = math.sqrt(sx * sx + sy * sy)
    if n > 0.0:
        sx, sy = sx * s_max / n, sy * s_max / n
    return ax, ay, sx, sy


@njit(cache=True)
def avoid(robot_offset, robot_mask, radius, sphere, safety):
    """``v_Avoid_va(sphere, safety)`` alone (x, y): :func:`avoid_and_swirl`'s first half."""
    ax, ay, _, _ = avoid_and_swirl(robot_offset, robot_mask, radius, sphere, safety, 0.0, 0.0,
                                   0.0)
    return ax, ay


@njit(cache=True)
def swirl(robot_offset, robot_mask, radius, sphere, safety, ref):
    """``v_Swirl_vav(sphere, safety)`` alone (x, y) round the goal direction ``ref`` (rad):
    :func:`avoid_and_swirl`'s second half."""
    _, _, sx, sy = avoid_and_swirl(robot_offset, robot_mask, radius, 0.0, 0.0, sphere, safety, ref)
    return sx, sy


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
    nx, ny = math.cos(noise_heading), math.sin(noise_heading)
    if wander:
        ax, ay, wx, wy = avoid_and_swirl(robot_offset, robot_mask, R, p.avoid_sphere,
                                         R + p.avoid_safety, p.swirl_sphere,
                                         R + p.swirl_noise_safety, noise_heading)
        return ax + nx + wx, ay + ny + wy
    ax, ay, wx, wy = avoid_and_swirl(robot_offset, robot_mask, R, p.avoid_sphere,
                                     R + p.avoid_safety, p.swirl_sphere, R + p.swirl_safety,
                                     math.atan2(gy, gx))
    tx, ty = attraction(gx, gy, p.slow_radius, 0.0)
    k = p.task_noise_weight
    return ax + tx + wx + k * nx, ay + ty + wy + k * ny
