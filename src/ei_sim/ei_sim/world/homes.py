"""The world's home regions, and each point's nearest home, in O(1) a query.

Pure core, compiled.  A world has one home (the paper's) or several (a large arena at
the paper's density, ``--density``: one per tile of about 5 x 5 m).  A robot senses the
offset to its nearest home and delivers within ``home_radius`` of it; with H homes a
scan of all of them would make a tick O(N x H), which at constant density is O(N^2).  So
the homes sit in a uniform grid of about one home a cell (:mod:`ei_sim.world.grid`),
and :func:`nearest` searches rings of cells outward from the point's cell until no
farther ring can hold a nearer home.  Ties go to the lower index, as a scan in index
order gives them; with one home the answer is that home, computed as before.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ei_sim.world.grid import Grid, build, cell_of, unpack

__all__ = ["Homes", "nearest", "nearest_offsets"]


class Homes:
    """Home points (H, 2) in metres and their grid (packed), as one compiled-code argument."""

    def __init__(self, points: list[tuple[float, float]], arena: float):
        self.points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        h = self.points.shape[0]
        grid = Grid(arena, arena / max(1, round(math.sqrt(h))), h)
        build(self.points, np.zeros(h, dtype=np.int64), -1, grid.cell, grid.nc, *grid.arrays)
        self.arrays = (self.points, grid.packed())

    def __len__(self) -> int:
        return self.points.shape[0]


@njit(cache=True, inline="always")
def nearest(x, y, homes):
    """The index of the home nearest (x, y) (the lowest index among equally near ones)."""
    points, packed = homes
    if points.shape[0] == 1:
        return 0
    start, items, _, cell, nc, _ = unpack(packed)
    cx, cy = cell_of(x, y, cell, nc)
    best, best_d2 = -1, math.inf
    for r in range(nc):
        for gy in range(max(cy - r, 0), min(cy + r + 1, nc)):
            ring_row = gy == cy - r or gy == cy + r
            for gx in range(max(cx - r, 0), min(cx + r + 1, nc)):
                if not ring_row and gx != cx - r and gx != cx + r:
                    continue  # inside the ring: searched already
                c = gy * nc + gx
                for t in range(start[c], start[c + 1]):
                    k = items[t]
                    dx, dy = points[k, 0] - x, points[k, 1] - y
                    d2 = dx * dx + dy * dy
                    if d2 < best_d2 or (d2 == best_d2 and k < best):
                        best, best_d2 = k, d2
        # every cell of the next ring is at least r cells from the point's cell
        if best >= 0 and best_d2 <= (r * cell) * (r * cell):
            break
    return best


@njit(cache=True)
def nearest_offsets(pos, homes, out):
    """Each row of ``pos``'s offset to its nearest home, into ``out`` (N, 2)."""
    points = homes[0]
    for i in range(pos.shape[0]):
        k = nearest(pos[i, 0], pos[i, 1], homes)
        out[i, 0], out[i, 1] = points[k, 0] - pos[i, 0], points[k, 1] - pos[i, 1]
    return out
