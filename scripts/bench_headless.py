#!/usr/bin/env python3
"""Benchmark: wall time of a headless trial against the bare pymunk physics.

Prints, for a 39-robot, 20-minute trial (12,000 ticks at 10 Hz):
  * the trial's wall time (sensing, controllers, world, physics), after a warm-up
    trial so numba's compiled kernels are loaded from its cache;
  * the time the trial spent inside ``pymunk.Space.step`` (same steps, same contacts);
  * the bare physics: the same world, freshly built with the same seed, stepped the
    same number of times with no controllers (the robots stand still);
and the ratios.  Run: ``.venv/bin/python scripts/bench_headless.py [--robots N]``.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

from ei_coordination.config import TrialConfig
from ei_sim import runner


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robots", type=int, default=39)
    ap.add_argument("--duration", type=float, default=1200.0)
    ap.add_argument("--selector", default="ei")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=3, help="trials timed; the best is reported")
    args = ap.parse_args()
    cfg = TrialConfig(robots=args.robots, selector=args.selector, duration_s=args.duration)
    runner.run_trial(replace(cfg, duration_s=10.0), args.seed)  # warm-up: load compiled kernels

    best_trial, best_inside = float("inf"), float("inf")
    for _ in range(args.repeat):
        inside = [0.0]

        def timed_build(cfg_, seed_, thresholds=None, _orig=runner.build):
            world, sensors, ctrl, batch = _orig(cfg_, seed_, thresholds)
            space_step = world.space.step

            def step(dt):
                t = time.perf_counter()
                space_step(dt)
                inside[0] += time.perf_counter() - t
            world.space.step = step
            return world, sensors, ctrl, batch

        runner.build, saved = timed_build, runner.build
        try:
            t0 = time.perf_counter()
            result = runner.run_trial(cfg, args.seed)
            wall = time.perf_counter() - t0
        finally:
            runner.build = saved
        if wall < best_trial:
            best_trial, best_inside = wall, inside[0]

    world, *_ = runner.build(cfg, args.seed)
    t0 = time.perf_counter()
    for _ in range(cfg.ticks):
        world.space.step(cfg.world.dt)
    bare = time.perf_counter() - t0

    s = result.summary
    print(f"trial: {args.robots} robots, {args.duration:g} s simulated ({cfg.ticks} ticks), "
          f"selector {args.selector}, seed {args.seed}: {s['pucks_delivered']} pucks, {s['conflicts']} conflicts")
    print(f"  trial wall time (best of {args.repeat}):   {best_trial:7.3f} s")
    print(f"  of which pymunk Space.step:        {best_inside:7.3f} s")
    print(f"  bare physics, robots at rest:      {bare:7.3f} s")
    print(f"  trial / physics inside the trial:  {best_trial / best_inside:7.2f} x")
    print(f"  trial / bare physics at rest:      {best_trial / bare:7.2f} x")
    print(f"  real-time factor:                  {args.duration / best_trial:7.0f}")


if __name__ == "__main__":
    main()
