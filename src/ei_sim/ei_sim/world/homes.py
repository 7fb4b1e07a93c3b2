"""The world's home regions, and each point's nearest home, in O(1) a query.

Pure core, compiled.  A world has one home (the paper's) or several (a large arena at
the paper's density, ``--density``: one per tile of about 5 x 5 m).  A robot senses the
offset to its nearest home and delivers within ``home_radius`` of it; with H homes a
scan of all of them would make a tick O(N x H), which at constant density is O(N^2).  So
the arena is cut into a lookup grid of square cells (four a side per home tile), and
each cell lists, in index order, the homes that can be nearest to some point of it: those
no farther from the cell than the farthest point of the cell is from the home nearest
that point at worst (``min over homes of the cell's farthest distance``, with a margin
against rounding).  :func:`nearest` compares only the homes its point's cell lists,
mostly one or two; ties go to the lower index, as a scan in index order gives them.  A
point outside the arena (none of the world's queries: robots and pucks stay inside)
scans every home.  With one home the answer is that home, computed as before.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ei_sim.world.grid import cell_of

__all__ = ["Homes", "nearest", "nearest_offsets"]

#: lookup cells a side per home tile (sqrt(H) tiles a side): most cells then lie within
#: one home's region and list one home
_CELLS_PER_TILE = 4


def candidates(points: np.ndarray, arena: float, nc: int) -> tuple[np.ndarray, np.ndarray]:
    """For each cell of an ``nc`` x ``nc`` grid over the arena, the homes that can be
    nearest to a point of the cell, ascending, in CSR layout: (start (nc * nc + 1,),
    items).  Home h is listed if its distance to the cell is at most the least, over all
    homes, of the distance to the cell's farthest point from it: the nearest home of any
    point p of the cell is at most that far from p, so at least that near the cell.  The
    cells are grown and the bound raised by a margin (1e-9 of the arena) far above the
    rounding in the queries' arithmetic and in the choice of a point's cell."""
    cell = arena / nc
    eps = 1e-9 * max(arena, 1.0)
    lo = np.arange(nc) * cell - eps
    hi = (np.arange(nc) + 1) * cell + eps
    hx, hy = points[:, 0][:, None], points[:, 1][:, None]  # (H, 1) against (1, nc)
    near_x = np.maximum(np.maximum(lo - hx, hx - hi), 0.0)  # (H, nc): distance to the column
    near_y = np.maximum(np.maximum(lo - hy, hy - hi), 0.0)
    far_x = np.maximum(np.abs(hx - lo), np.abs(hx - hi))
    far_y = np.maximum(np.abs(hy - lo), np.abs(hy - hi))
    # cell c = cy * nc + cx: (H, nc, nc) indexed [h, cy, cx]
    dmin = np.hypot(near_y[:, :, None], near_x[:, None, :])
    dmax = np.hypot(far_y[:, :, None], far_x[:, None, :])
    bound = dmax.min(axis=0)
    ok = (dmin <= bound * (1.0 + 1e-9) + eps).reshape(points.shape[0], nc * nc)
    counts = ok.sum(axis=0)
    start = np.zeros(nc * nc + 1, dtype=np.int64)
    np.cumsum(counts, out=start[1:])
    items = np.nonzero(ok.T)[1].astype(np.int64)  # row-major over (cell, home): each cell's ascending
    return start, items


class Homes:
    """Home points (H, 2) in metres and their lookup grid (:func:`candidates`), as one
    compiled-code argument: (points, (table, cells + 1, cell, nc, arena)), ``table`` the
    grid's start and items in one buffer."""

    def __init__(self, points: list[tuple[float, float]], arena: float):
        self.points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        h = self.points.shape[0]
        nc = 1 if h == 1 else _CELLS_PER_TILE * max(1, round(math.sqrt(h)))
        start, items = candidates(self.points, float(arena), nc)
        table = np.concatenate([start, items])
        self.arrays = (self.points, (table, start.shape[0], float(arena) / nc, nc, float(arena)))

    def __len__(self) -> int:
        return self.points.shape[0]


@njit(cache=True, inline="always")
def nearest(x, y, homes):
    """The index of the home nearest (x, y) (the lowest index among equally near ones)."""
    points, lookup = homes
    if points.shape[0] == 1:
        return 0
    table, size, cell, nc, arena = lookup
    lo, hi = 0, points.shape[0]  # outside the arena: every home
    inside = 0.0 <= x <= arena and 0.0 <= y <= arena
    if inside:
        cx, cy = cell_of(x, y, cell, nc)
        c = cy * nc + cx
        lo, hi = table[c], table[c + 1]
    best, best_d2 = -1, math.inf
    for t in range(lo, hi):
        k = table[size + t] if inside else t
        dx, dy = points[k, 0] - x, points[k, 1] - y
        d2 = dx * dx + dy * dy
        if d2 < best_d2:  # ascending indices: a tie keeps the lower
            best, best_d2 = k, d2
    return best


@njit(cache=True)
def nearest_offsets(pos, homes, out):
    """Each row of ``pos``'s offset to its nearest home, into ``out`` (N, 2)."""
    points = homes[0]
    for i in range(pos.shape[0]):
        k = nearest(pos[i, 0], pos[i, 1], homes)
        out[i, 0], out[i, 1] = points[k, 0] - pos[i, 0], points[k, 1] - pos[i, 1]
    return out
