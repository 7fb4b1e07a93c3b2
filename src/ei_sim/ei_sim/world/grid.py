"""A uniform neighbour grid over the arena, for queries "every object within r of a point".

Pure core, compiled.  The arena (side ``arena``) is cut into ``nc x nc`` square cells
of side ``cell``; :func:`build` sorts objects into cells by counting (CSR layout: the
objects of cell ``c`` are ``items[start[c]:start[c + 1]]``), scanning them in index
order, so that **each cell lists its objects in ascending index order**.  A query
visits the cells within ``reach = ceil(r / cell)`` of the point's cell; what it keeps,
it keeps in cell order, and the caller restores index order (a few contacts a robot:
a small sort, :func:`ei_sim.world.sensing.sense_one_grid`).  So the grid's answer is
the all-pairs scan's answer, row for row, in the same order: the consumers (the FSM's nearest puck, the detector's
nearest robot, the gripper's first puck) see the same numbers.

Positions outside the arena (a gripper point R ahead of a robot at the wall, a parked
puck) are clamped into the edge cells; clamping never separates two points by more
cells than their distance does, so no neighbour is missed.

Cost per tick: O(N) to build, O(N x objects per neighbourhood) to query, against the
O(N^2) of all pairs; in a small arena (at most ``GRID_MIN_CELLS`` cells a side, the
paper's 5 m world among them) the scan is faster and :func:`worthwhile` says to scan.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["Grid", "build", "cell_of", "gather", "unpack", "window", "worthwhile"]


class Grid:
    """A grid's arrays for ``n`` objects, allocated once and rebuilt in place.

    ``start``, ``items`` and ``cell_idx`` are views of one buffer, and the kernels called
    every tick take the grid :attr:`packed` as that one buffer and its sizes (``unpack``
    slices it inside the compiled code): numba pays about half a microsecond for every
    array it receives from Python, which for a 39-robot tick of 55 us was measurable."""

    def __init__(self, arena: float, cell: float, n: int):
        if not (cell > 0.0 and math.isfinite(cell)):
            raise ValueError(f"a grid cell must be a positive size, not {cell!r}")
        self.cell = float(cell)
        self.nc = max(1, int(math.ceil(arena / cell)))
        self.size = self.nc * self.nc + 1  # of start
        self.n = max(n, 1)
        self.buf = np.zeros(self.size + 2 * self.n, dtype=np.int64)
        self.start = self.buf[:self.size]
        self.items = self.buf[self.size:self.size + self.n]
        self.cell_idx = self.buf[self.size + self.n:]
        self.xy = np.zeros((self.n, 2))  # positions in ``items`` order (:func:`gather`)

    @property
    def arrays(self) -> tuple:
        """(start, items, cell_idx) for the compiled code."""
        return self.start, self.items, self.cell_idx

    def packed(self, reach: int = 1) -> tuple:
        """(buffer, start's size, objects, cell, nc, reach): :func:`unpack` undoes it."""
        return self.buf, self.size, self.n, self.cell, self.nc, int(reach)


@njit(cache=True, inline="always")
def unpack(packed):
    """``Grid.packed`` -> (start, items, cell_idx, cell, nc, reach)."""
    buf, size, n, cell, nc, reach = packed
    return buf[:size], buf[size:size + n], buf[size + n:size + 2 * n], cell, nc, reach


#: cells a side above which a grid beats scanning every object (measured with
#: ``scripts/bench_scale.py``-sized worlds: at 300 robots, 10 cells of the camera's range
#: a side, the scan still took 0.31 ms of sensing a tick against the grid's 0.38; at
#: 1,000, 18 cells, the grid took half the scan's time; docs/scale.md)
GRID_MIN_CELLS = 6  # cells a side; the robots' cells are 3.25 m since the forage world senses that far


def worthwhile(arena: float, cell: float) -> bool:
    """More than ``GRID_MIN_CELLS`` cells a side: a 3 x 3 neighbourhood holds so small a
    share of the arena's objects that finding them through the grid costs less than
    scanning them all."""
    return math.ceil(arena / cell) > GRID_MIN_CELLS


@njit(cache=True, inline="always")
def cell_of(x, y, cell, nc):
    """The (clamped) cell coordinates of a point."""
    cx = min(max(int(math.floor(x / cell)), 0), nc - 1)
    cy = min(max(int(math.floor(y / cell)), 0), nc - 1)
    return cx, cy


@njit(cache=True, inline="always")
def window(x, y, cell, nc, reach):
    """The cells within ``reach`` of the point's cell: x0, x1, y0, y1 (half-open ranges)."""
    cx, cy = cell_of(x, y, cell, nc)
    return max(cx - reach, 0), min(cx + reach + 1, nc), max(cy - reach, 0), min(cy + reach + 1, nc)


@njit(cache=True)
def build(pos, state, want, cell, nc, start, items, cell_idx):
    """Sort the objects into cells by position, each cell's in ascending index order: all
    of them when ``want < 0``, else those ``k`` with ``state[k] == want``.  Returns how
    many."""
    n = pos.shape[0]
    start[:] = 0
    count = 0
    for k in range(n):
        if want >= 0 and state[k] != want:
            cell_idx[k] = -1
            continue
        cx, cy = cell_of(pos[k, 0], pos[k, 1], cell, nc)
        c = cy * nc + cx
        cell_idx[k] = c
        start[c + 1] += 1
        count += 1
    for c in range(nc * nc):
        start[c + 1] += start[c]
    for c in range(nc * nc - 1, -1, -1):  # start[c] becomes the fill point of cell c
        start[c + 1] = start[c]
    start[0] = 0
    for k in range(n):
        c = cell_idx[k]
        if c >= 0:
            items[start[c + 1]] = k
            start[c + 1] += 1
    return count


@njit(cache=True)
def gather(pos, items, count, xy):
    """The positions of the ``count`` objects listed in ``items`` (after :func:`build`),
    copied into ``xy`` in the same (cell) order: a query then reads the candidates of a
    row of cells from consecutive memory instead of jumping around ``pos`` (at 1,000
    robots ``pos`` and the grids no longer fit the L1 cache, and those jumps were half of
    the sensing's time).  The same numbers, so the same comparisons."""
    for t in range(count):
        k = items[t]
        xy[t, 0], xy[t, 1] = pos[k, 0], pos[k, 1]
