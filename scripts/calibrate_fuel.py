#!/usr/bin/env python3
"""Calibrate the fuel capacity of the TeamBots world on the fixed methods (T5 in
docs/calibration.md), and print the table as Markdown.

    .venv/bin/python scripts/calibrate_fuel.py > docs/results/calibration/fuel.md

For every capacity of the grid, fixed method (noise, aggression, repel) and group size
(3, 15, 39), runs the calibration seeds under known costs for 20 minutes and records the
tick at which each robot's gauge reaches zero (a robot that never runs dry counts as the
trial's end).  T5 holds for a (method, size) pair when the median of those times lies in
[600, 1200] s.  The rule: the capacity meeting T5 at the most pairs; ties go to the
smaller capacity.  Trials run in parallel processes (``--workers``, default 2); each is a
pure function of (config, seed).
"""

from __future__ import annotations

import argparse
import statistics
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np

CAPACITIES = (100.0, 200.0, 300.0, 500.0, 800.0)
METHODS = ("noise", "aggression", "repel")
SIZES = (3, 15, 39)
SEEDS = (1000, 1001, 1002)


def death_times(job: tuple[float, str, int, int]) -> tuple[tuple[float, str, int, int], list[float], int]:
    """(job, each robot's time of running dry in seconds, deliveries) of one trial."""
    from ei_coordination.config import world_config
    from ei_sim.world.runner import HeadlessLoop, build

    capacity, method, n, seed = job
    base = world_config("teambots")
    cfg = replace(base, robots=n, selector=method, duration_s=1200.0,
                  cost=replace(base.cost, scenario="known", fuel_capacity=capacity)).validate()
    world, sensors, ctrl, batch = build(cfg, seed)
    loop = HeadlessLoop(world, sensors, ctrl, batch)
    dead = np.full(n, cfg.duration_s)
    for k in range(cfg.ticks):
        loop.tick()
        newly = (world.fuel <= 0.0) & (dead == cfg.duration_s)
        dead[newly] = (k + 1) * cfg.world.dt
    return job, dead.tolist(), world.delivered


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    jobs = [(c, m, n, s) for c in CAPACITIES for m in METHODS for n in SIZES for s in SEEDS]
    times: dict[tuple[float, str, int], list[float]] = {}
    delivered: dict[tuple[float, str, int], list[int]] = {}
    with ProcessPoolExecutor(args.workers) as pool:
        for (c, m, n, _), dead, d in pool.map(death_times, jobs):
            times.setdefault((c, m, n), []).extend(dead)
            delivered.setdefault((c, m, n), []).append(d)
    print("# Fuel calibration (T5, docs/calibration.md)\n")
    print("Made by `.venv/bin/python scripts/calibrate_fuel.py`: known costs, fixed methods, "
          f"seeds {', '.join(map(str, SEEDS))}, 20-minute trials.  Each cell: the median time "
          "(s) at which a robot runs out of fuel (1200: never), and in brackets the mean "
          "deliveries at 20 minutes; T5 holds where the median lies in [600, 1200].\n")
    print("| capacity | " + " | ".join(f"{m} {n}" for m in METHODS for n in SIZES) + " | T5 pairs |")
    print("|" + " --- |" * (2 + len(METHODS) * len(SIZES)))
    score = {}
    for c in CAPACITIES:
        cells, met = [], 0
        for m in METHODS:
            for n in SIZES:
                med = statistics.median(times[(c, m, n)])
                ok = 600.0 <= med <= 1200.0
                met += ok
                cells.append(f"{med:.0f}{'' if ok else ' (x)'} [{statistics.mean(delivered[(c, m, n)]):.1f}]")
        score[c] = met
        print(f"| {c:g} | " + " | ".join(cells) + f" | {met} of {len(METHODS) * len(SIZES)} |")
    best = max(score.values())
    chosen = min(c for c in CAPACITIES if score[c] == best)
    print(f"\n(x): T5 does not hold there.  **Chosen**: `cost.fuel_capacity = {chosen:g}` "
          f"(T5 at {best} of {len(METHODS) * len(SIZES)} pairs; ties to the smaller capacity).")


if __name__ == "__main__":
    main()
