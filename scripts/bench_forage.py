#!/usr/bin/env python3
"""Benchmark: the forage control system's avoid + swirl pass, as shipped (the Clay
source's angles: atan2, BestTurnRad, cos, sin per obstacle) against the same schemas
written with dot and cross products (no trigonometry), on the rows a 39-robot trial
gives (every robot's robots in view, from a headless trial's tick 3000).

    .venv/bin/python scripts/bench_forage.py

Prints the nanoseconds per robot-row of each and their largest difference in output
(they agree to rounding, not bit for bit).  It measures whether the trigonometry is what
the trial pays for (docs/benchmarks.md: it is not; the shipped form stays).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np
from numba import njit

from ei_coordination.config import world_config
from ei_coordination.forage import avoid_and_swirl
from ei_sim.world.runner import HeadlessLoop, build


@njit(cache=True)
def vector_form(off, mask, radius, a_sphere, a_safety, s_sphere, s_safety, ref):
    rx, ry = math.cos(ref), math.sin(ref)
    ax, ay, a_max, sx, sy, s_max = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    far2 = (max(a_sphere, s_sphere) + radius) ** 2
    for j in range(off.shape[0]):
        if not mask[j]:
            continue
        ox, oy = off[j, 0], off[j, 1]
        d2 = ox * ox + oy * oy
        if d2 >= far2:
            continue
        d = math.sqrt(d2)
        r = d - radius if d >= radius else 0.0
        ux, uy = (ox / d, oy / d) if d > 0.0 else (1.0, 0.0)
        if r < a_sphere:
            mag = 1e14 if r < a_safety else (a_sphere - r) / (a_sphere - a_safety)
            ax -= mag * ux
            ay -= mag * uy
            a_max = max(a_max, mag)
        if r < s_sphere and rx * ux + ry * uy > 0.0:
            mag = 1.0 if r < s_safety else (s_sphere - r) / (s_sphere - s_safety)
            if rx * uy - ry * ux > 0.0:
                sx += mag * uy
                sy -= mag * ux
            else:
                sx -= mag * uy
                sy += mag * ux
            s_max = max(s_max, mag)
    n = math.sqrt(ax * ax + ay * ay)
    if n > 1.0:
        ax, ay = ax * a_max / n, ay * a_max / n
    n = math.sqrt(sx * sx + sy * sy)
    if n > 0.0:
        sx, sy = sx * s_max / n, sy * s_max / n
    return ax, ay, sx, sy


@njit(cache=True)
def shipped_form(off, mask, radius, a_sphere, a_safety, s_sphere, s_safety, ref):
    return avoid_and_swirl(off, mask, radius, a_sphere, a_safety, s_sphere, s_safety, ref)


@njit(cache=True)
def loop(fn_id, rows, lens, refs, reps):
    acc = 0.0
    mask = np.ones(rows.shape[1], dtype=np.bool_)
    for _ in range(reps):
        for i in range(rows.shape[0]):
            off = rows[i, :lens[i]]
            if fn_id == 0:
                a, b, c, d = shipped_form(off, mask[:lens[i]], 0.247, 1.5, 0.347, 2.0, 0.467, refs[i])
            else:
                a, b, c, d = vector_form(off, mask[:lens[i]], 0.247, 1.5, 0.347, 2.0, 0.467, refs[i])
            acc += a + b + c + d
    return acc


def rows_of_a_trial():
    cfg = replace(world_config("teambots"), robots=39, selector="repel", duration_s=1200.0)
    world, sensors, ctrl, batch = build(cfg, 1)
    loop_ = HeadlessLoop(world, sensors, ctrl, batch)
    for _ in range(3000):
        loop_.tick()
    pose = world.robot_pose
    n = cfg.robots
    rows, lens = np.zeros((n, n, 2)), np.zeros(n, dtype=np.int64)
    rng = cfg.world.robot_sense_range
    for i in range(n):
        off = pose[:, :2] - pose[i, :2]
        keep = [j for j in range(n) if j != i and math.hypot(*off[j]) <= rng]
        rows[i, :len(keep)] = off[keep]
        lens[i] = len(keep)
    return rows, lens, np.asarray(pose[:, 2])


def main() -> None:
    rows, lens, refs = rows_of_a_trial()
    reps = 2000
    for fn_id in (0, 1):
        loop(fn_id, rows, lens, refs, 1)  # compile
    out = {}
    for name, fn_id in (("shipped (angles)", 0), ("dot/cross products", 1)):
        best = math.inf
        for _ in range(5):
            t = time.perf_counter()
            loop(fn_id, rows, lens, refs, reps)
            best = min(best, time.perf_counter() - t)
        out[name] = best / (reps * rows.shape[0]) * 1e9
    diff = 0.0
    mask = np.ones(rows.shape[1], dtype=np.bool_)
    for i in range(rows.shape[0]):
        a = np.array(shipped_form(rows[i, :lens[i]], mask[:lens[i]], 0.247, 1.5, 0.347, 2.0, 0.467, refs[i]))
        b = np.array(vector_form(rows[i, :lens[i]], mask[:lens[i]], 0.247, 1.5, 0.347, 2.0, 0.467, refs[i]))
        diff = max(diff, float(np.max(np.abs(a - b) / np.maximum(1.0, np.abs(a)))))
    print(f"39 robots, {lens.mean():.1f} robots in view a row (tick 3000, seed 1)")
    for name, ns in out.items():
        print(f"  {name:20s} {ns:8.1f} ns a robot-row")
    print(f"  speed-up {out['shipped (angles)'] / out['dot/cross products']:.2f}x; largest relative "
          f"difference of the outputs {diff:.1e}")


if __name__ == "__main__":
    main()
