"""Per-robot random streams that a batch of robots can draw from with array ops.

The determinism contract gives every robot its own ``numpy.random.Generator``.
Drawing from 39 generators one by one each tick would cost a Python loop per tick;
instead each robot keeps a block of uniforms drawn from its own generator and a read
pointer.  A robot's sequence of numbers depends only on its own generator and on the
order in which its own code asks for numbers, so a batch of one (the ROS node) and a
batch of N (the headless runner) see identical streams.
"""

from __future__ import annotations

import numpy as np
from numba import njit


class UniformStreams:
    """Uniform [0, 1) numbers, one independent stream per robot of the batch."""

    def __init__(self, generators: list[np.random.Generator], block: int = 512):
        self.generators = generators
        self.block = block
        self.buf = np.stack([g.random(block) for g in generators]) if generators else np.zeros((0, block))
        self.ptr = np.zeros(len(generators), dtype=np.int64)

    def one(self, i: int) -> float:
        """One number for robot ``i``; leaves at least one unread (the command kernel
        reads one after the selectors have drawn theirs)."""
        p = int(self.ptr[i])
        u = float(self.buf[i, p])
        self.ptr[i] = p + 1
        if p + 1 >= self.block:
            self.refill(i)
        return u

    def ensure(self, k: int) -> None:
        """Make sure every robot has at least ``k`` unread numbers (for compiled kernels
        that read ``buf``/``ptr`` directly)."""
        if _any_above(self.ptr, self.block - k):
            for i in np.flatnonzero(self.ptr > self.block - k):
                self.refill(int(i))

    def refill(self, i: int) -> None:
        """Keep robot i's unread numbers, top up from its generator: the stream a robot
        reads is exactly its generator's sequence, whenever refills happen."""
        p = int(self.ptr[i])
        if p > self.block:
            raise RuntimeError(f"robot {i} read past its random block: a kernel did not ensure()")
        if p:
            self.buf[i, : self.block - p] = self.buf[i, p:]
            self.buf[i, self.block - p:] = self.generators[i].random(p)
            self.ptr[i] = 0


@njit(cache=True)
def _any_above(ptr, limit):
    """``(ptr > limit).any()`` without numpy's per-call overhead (it runs every tick)."""
    for p in ptr:
        if p > limit:
            return True
    return False


def robot_generators(seed: int, n_robots: int) -> tuple[np.random.Generator, list[np.random.Generator]]:
    """The world's generator and one per robot, all spawned from ``SeedSequence(seed)``."""
    ss = np.random.SeedSequence(seed)
    world_ss, *robot_ss = ss.spawn(n_robots + 1)
    return np.random.default_rng(world_ss), [np.random.default_rng(s) for s in robot_ss]


def robot_generator(seed: int, robot: int, n_robots: int) -> np.random.Generator:
    """Robot ``robot``'s generator alone (what a robot node needs)."""
    ss = np.random.SeedSequence(seed)
    return np.random.default_rng(ss.spawn(n_robots + 1)[robot + 1])
