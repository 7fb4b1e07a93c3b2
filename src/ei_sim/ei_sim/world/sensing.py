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
from typing import NamedTuple

import numpy as np
from ei_coordination.config import WorldConfig
from ei_msgs_py.records import Observation
from numba import njit

from ei_sim.world.grid import cell_of, window
from ei_sim.world.homes import nearest_offsets
from ei_sim.world.solver import PuckState, World

_FREE = int(PuckState.FREE)


@njit(cache=True, inline="always")
def puck_seen(ox, oy, hx, hy, free, vision_range2, cos_half_fov):
    """A puck at offset (ox, oy) from a robot heading (hx, hy): in the camera's cone and range?"""
    if not free:
        return False
    d2 = ox * ox + oy * oy
    return d2 <= vision_range2 and ox * hx + oy * hy >= math.sqrt(d2) * cos_half_fov


@njit(cache=True, inline="always")
def robot_sensed(i, j, ox, oy, sense_range2):
    """Robot j at offset (ox, oy) from robot i: within the all-round robot sensor's range?"""
    return j != i and ox * ox + oy * oy <= sense_range2


@njit(cache=True, inline="always")
def robot_kept(i, j, ox, oy, sense_range2, near2, keep):
    """Robot j at offset (ox, oy), sensed by robot i, and one its controller reads
    (``controller.contacts_read``: within ``near2``, or robot ``keep`` anywhere in range)?
    Without branches (bitwise on the three tests)."""
    d2 = ox * ox + oy * oy
    return (j != i) & ((d2 <= near2) | ((j == keep) & (d2 <= sense_range2)))


@njit(cache=True)
def _sense_kernel(pose, vel, signal, puck_pos, puck_state, vision_range, cos_half_fov, sense_range):
    """Every robot's observation, dense: one column per puck and per robot, masked."""
    n, m = pose.shape[0], puck_pos.shape[0]
    vision_range2, sense_range2 = vision_range * vision_range, sense_range * sense_range
    pd = np.empty((n, m, 2))
    pmask = np.zeros((n, m), dtype=np.bool_)
    rd = np.empty((n, n, 2))
    rv = np.empty((n, n, 2))
    rs = np.empty((n, n))
    rmask = np.zeros((n, n), dtype=np.bool_)
    for i in range(n):
        x, y = pose[i, 0], pose[i, 1]
        hx, hy = math.cos(pose[i, 2]), math.sin(pose[i, 2])
        for k in range(m):
            ox, oy = puck_pos[k, 0] - x, puck_pos[k, 1] - y
            pd[i, k, 0], pd[i, k, 1] = ox, oy
            pmask[i, k] = puck_seen(ox, oy, hx, hy, puck_state[k] == _FREE, vision_range2, cos_half_fov)
        for j in range(n):
            ox, oy = pose[j, 0] - x, pose[j, 1] - y
            rd[i, j, 0], rd[i, j, 1] = ox, oy
            rv[i, j, 0], rv[i, j, 1] = vel[j, 0], vel[j, 1]
            rs[i, j] = signal[j]
            rmask[i, j] = robot_sensed(i, j, ox, oy, sense_range2)
    return pd, pmask, rd, rv, rs, rmask


@njit(cache=True, inline="always")
def sense_one(i, pose, signal, puck_pos, puck_state, vision_range2, cos_half_fov, sense_range2,
              near2, keep, puck_offset, robot_offset, robot_signal, robot_ids):
    """Robot i's contacts, compacted: the offsets of the pucks it sees, and the offsets,
    signals and ids of the robots it senses and its controller reads (:func:`robot_kept`;
    ``near2 = sense_range2``, ``keep = -1``: every robot it senses), in object-index order
    (the dense observation's columns with the masked and unread ones dropped), written to
    the first rows of the out arrays.  Returns their numbers (K, L)."""
    x, y = pose[i, 0], pose[i, 1]
    hx, hy = math.cos(pose[i, 2]), math.sin(pose[i, 2])
    n_pucks = n_robots = 0
    for k in range(puck_pos.shape[0]):
        ox, oy = puck_pos[k, 0] - x, puck_pos[k, 1] - y
        if puck_seen(ox, oy, hx, hy, puck_state[k] == _FREE, vision_range2, cos_half_fov):
            puck_offset[n_pucks, 0], puck_offset[n_pucks, 1] = ox, oy
            n_pucks += 1
    for j in range(pose.shape[0]):
        ox, oy = pose[j, 0] - x, pose[j, 1] - y
        if robot_kept(i, j, ox, oy, sense_range2, near2, keep):
            robot_offset[n_robots, 0], robot_offset[n_robots, 1] = ox, oy
            robot_signal[n_robots] = signal[j]
            robot_ids[n_robots] = j
            n_robots += 1
    return n_pucks, n_robots


@njit(cache=True, inline="always")
def puck_in_view(ox, oy, hx, hy, vision_range2, cos_half_fov):
    """``puck_seen`` of a free puck, evaluated without branches (the same operations)."""
    d2 = ox * ox + oy * oy
    return (d2 <= vision_range2) & (ox * hx + oy * hy >= math.sqrt(d2) * cos_half_fov)


@njit(cache=True, inline="always")
def cone_window(x, y, hx, hy, r, cos_half, sin_half, cell, nc):
    """The grid cells (x0, x1, y0, y1, half-open, as ``grid.window``) covering the
    camera's cone: apex (x, y), heading (hx, hy), range ``r``, half-angle of cosine
    ``cos_half`` and sine ``sin_half``.  The cone's bounding box spans its apex, the two
    ends of its arc and every axis direction within the arc; grown by a micrometre
    against rounding.  About 4 cells of the vision range's side instead of the 9 around
    the robot's cell."""
    # the arc's ends: the heading turned by -+ the half-angle
    ax, ay = hx * cos_half + hy * sin_half, hy * cos_half - hx * sin_half
    bx, by = hx * cos_half - hy * sin_half, hy * cos_half + hx * sin_half
    lo_x, hi_x = min(0.0, r * ax, r * bx), max(0.0, r * ax, r * bx)
    lo_y, hi_y = min(0.0, r * ay, r * by), max(0.0, r * ay, r * by)
    if hx >= cos_half:  # the arc holds the +x direction
        hi_x = r
    if -hx >= cos_half:
        lo_x = -r
    if hy >= cos_half:
        hi_y = r
    if -hy >= cos_half:
        lo_y = -r
    eps = 1e-6
    x0, y0 = cell_of(x + lo_x - eps, y + lo_y - eps, cell, nc)
    x1, y1 = cell_of(x + hi_x + eps, y + hi_y + eps, cell, nc)
    return x0, x1 + 1, y0, y1 + 1


@njit(cache=True, inline="always")
def sort_ids(ids, n):
    """Sort ``ids[:n]`` ascending in place (insertion sort: a robot has a few contacts)."""
    for a in range(1, n):
        k = ids[a]
        j = a
        while j > 0 and ids[j - 1] > k:
            ids[j] = ids[j - 1]
            j -= 1
        ids[j] = k


@njit(cache=True, inline="always")
def sense_one_grid(i, pose, signal, puck_pos, vision_range2, cos_half_fov, sense_range2,
                   near2, keep, robot_grid, puck_grid, puck_offset, robot_offset, robot_signal,
                   robot_ids, puck_ids):
    """``sense_one`` through the neighbour grids (:mod:`ei_sim.world.grid`): the same
    rows in the same (index) order.  ``robot_grid`` and ``puck_grid`` are (start, items,
    xy, cell, nc, reach), ``xy`` the objects' positions in ``items`` order
    (:func:`ei_sim.world.grid.gather`), the puck grid holding the free pucks only;
    ``puck_ids`` is scratch.  The candidates are tested on ``xy`` (the same numbers as
    ``pose``'s and ``puck_pos``'s, read in order), the contacts' indices collected, sorted
    into ascending order, then their rows written (the same subtractions as the
    scan's).  The headless runner has this loop written out (``runner._sense_and_perceive``,
    which says why); this function is the reference the tests hold it to."""
    x, y = pose[i, 0], pose[i, 1]
    hx, hy = math.cos(pose[i, 2]), math.sin(pose[i, 2])
    start, items, xy, cell, nc, reach = puck_grid
    x0, x1, y0, y1 = cone_window(x, y, hx, hy, math.sqrt(vision_range2), cos_half_fov,
                                 math.sqrt(max(0.0, 1.0 - cos_half_fov * cos_half_fov)), cell, nc)
    n_pucks = 0
    for row in range(y0 * nc, y1 * nc, nc):  # a row's cells x0..x1 are one run of items
        for t in range(start[row + x0], start[row + x1]):
            # every candidate is written, and kept (counted) only if seen: no branch to
            # mispredict on a test that fails for four candidates in five
            puck_ids[n_pucks] = items[t]
            n_pucks += puck_in_view(xy[t, 0] - x, xy[t, 1] - y, hx, hy, vision_range2, cos_half_fov)
    start, items, xy, cell, nc, reach = robot_grid
    x0, x1, y0, y1 = window(x, y, cell, nc, reach)
    n_robots = 0
    for row in range(y0 * nc, y1 * nc, nc):
        for t in range(start[row + x0], start[row + x1]):
            k = items[t]
            robot_ids[n_robots] = k
            n_robots += robot_kept(i, k, xy[t, 0] - x, xy[t, 1] - y, sense_range2, near2, keep)
    sort_ids(puck_ids, n_pucks)
    sort_ids(robot_ids, n_robots)
    for j in range(n_pucks):
        k = puck_ids[j]
        puck_offset[j, 0], puck_offset[j, 1] = puck_pos[k, 0] - x, puck_pos[k, 1] - y
    for j in range(n_robots):
        k = robot_ids[j]
        robot_offset[j, 0], robot_offset[j, 1] = pose[k, 0] - x, pose[k, 1] - y
        robot_signal[j] = signal[k]
    return n_pucks, n_robots


class SenseRanges(NamedTuple):
    """The constants ``sense_one`` takes, as a float64 array read at the ``R_*`` indices."""
    vision_range2: float  # the camera's range, squared (m^2)
    cos_half_fov: float  # cos of half the camera's field of view
    sense_range2: float  # the robot sensor's range, squared (m^2)


R_VISION2, R_COS_HALF_FOV, R_SENSE2 = (SenseRanges._fields.index(f) for f in (
    "vision_range2", "cos_half_fov", "sense_range2"))


class Sensors:
    """All robots' observations of a world, one compiled loop per tick."""

    def __init__(self, cfg: WorldConfig, n_robots: int, n_pucks: int):
        self.cfg = cfg
        self.cos_half_fov = math.cos(math.radians(cfg.vision_fov_deg) / 2)
        self.ids = np.arange(n_robots)
        self.ids_row = np.broadcast_to(self.ids, (n_robots, n_robots))

    @property
    def ranges(self) -> np.ndarray:
        """The constants ``sense_one`` takes (:class:`SenseRanges`)."""
        c = self.cfg
        return np.array(SenseRanges(c.vision_range ** 2, self.cos_half_fov, c.robot_sense_range ** 2),
                        dtype=np.float64)

    def observe(self, world: World) -> Observation:
        c = self.cfg
        pd, pmask, rd, rv, rs, rmask = _sense_kernel(
            world.robot_pose, world.robot_vel, world.signal, world.puck_pos, world.puck_state,
            c.vision_range, self.cos_half_fov, c.robot_sense_range)
        return Observation(
            tick=world.tick,
            robot_id=self.ids,
            pose=world.robot_pose.copy(),
            velocity=world.robot_vel.copy(),
            fuel=world.fuel.copy(),
            carrying=world.carrying >= 0,
            home=nearest_offsets(world.robot_pos, world.homes.arrays, np.empty((world.n, 2))),
            puck_offset=pd,
            puck_mask=pmask,
            robot_offset=rd,
            robot_velocity=rv,
            robot_signal=rs,
            robot_ids=self.ids_row,
            robot_mask=rmask,
        )

