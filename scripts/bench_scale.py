#!/usr/bin/env python3
"""Benchmark: headless cost per tick against the number of robots, at the paper's density.

For each N the world is ``--density paper``'s (``config.at_density``): the arena's side
5 m x sqrt(N / 39), 40 x N / 39 pucks (half of them moving) and one home per tile of
about 5 x 5 m, the density of the paper's 39 robots and 40 pucks in 5 x 5 m.  Each size
is built (timed: the start-up), warmed up (``--warm`` ticks, so numba's kernels are
loaded and the robots have spread), then ``--ticks`` ticks of the headless loop are
timed (sensing, controllers, world, physics).  Prints ms per tick, the real-time factor
(0.1 s of sim per tick), the peak memory the size added per robot, the mean number of
other robots within a robot's sensing range (what the sense kernel reads for it; sampled
after the timed ticks, untimed) and the cost per such robot-neighbour pair, the log-log
slope fitted over the sizes, the issue's ratios, and draws ``docs/figures/scaling.png``
with ``--plot``.  The machine's load average is printed first: other work on the machine
inflates the times.

    .venv/bin/python scripts/bench_scale.py                      # 39 ... 10000
    .venv/bin/python scripts/bench_scale.py --robots 39 100 300 1000 --plot
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from ei_coordination.config import DENSITIES, ConfigError, TrialConfig, at_density
from ei_sim.world.runner import HeadlessLoop, build

ROOT = Path(__file__).resolve().parents[1]
NEIGHBOUR_SAMPLES = 5  # ticks 10 apart after the timed ones


def config_for(n: int, base: TrialConfig) -> TrialConfig:
    cfg = at_density(replace(base, robots=n), DENSITIES["paper"])
    return replace(cfg, duration_s=3600.0, checkpoints_s=()).validate()


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def measure(n: int, ticks: int, warm: int, seed: int) -> dict:
    cfg = config_for(n, replace(TrialConfig(), selector="ei"))
    before = _rss_mb()
    t0 = time.perf_counter()
    world, sensors, ctrl, batch = build(cfg, seed)
    loop = HeadlessLoop(world, sensors, ctrl, batch)
    start_s = time.perf_counter() - t0
    for _ in range(warm):
        loop.tick()
    t = time.perf_counter()
    for _ in range(ticks):
        loop.tick()
    per_tick = (time.perf_counter() - t) / ticks
    neighbours = []
    for _ in range(NEIGHBOUR_SAMPLES):  # untimed: the sensing neighbourhood's size
        for _ in range(10):
            loop.tick()
        tree = cKDTree(world.robot_pose[:, :2])
        neighbours.append((tree.count_neighbors(tree, cfg.world.robot_sense_range) - n) / n)
    mean_nb = float(np.mean(neighbours))
    return {"neighbours": mean_nb, "ns_per_pair": per_tick * 1e9 / (n * max(mean_nb, 1e-9)),
            "robots": n, "arena": cfg.world.arena_size, "pucks": cfg.world.stationary_pucks
            + cfg.world.moving_pucks, "homes": len(cfg.world.homes()), "ms": per_tick * 1e3,
            "rtf": cfg.world.dt / per_tick, "start_s": start_s,
            "kb_per_robot": max(0.0, _rss_mb() - before) * 1024.0 / n}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robots", type=int, nargs="+", default=[39, 100, 300, 1000, 3000, 10000])
    ap.add_argument("--ticks", type=int, default=100, help="timed ticks per size (default 100)")
    ap.add_argument("--warm", type=int, default=50, help="untimed ticks first (default 50)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--plot", action="store_true", help="write docs/figures/scaling.png")
    args = ap.parse_args()
    if any(n < 1 for n in args.robots) or args.ticks < 1 or args.warm < 0:
        print("bench_scale: robots and ticks must be >= 1, warm >= 0", file=sys.stderr)
        return 2
    measure(39, 5, 5, args.seed)  # load the kernels and the modules first: not a size's memory
    rows = []
    import os

    print("load average %.2f %.2f %.2f" % os.getloadavg())
    print(f"{'robots':>7} {'arena m':>8} {'pucks':>6} {'homes':>5} {'start s':>8} {'ms/tick':>9} "
          f"{'x real time':>12} {'KB/robot':>9} {'neighbours':>10} {'ns/pair':>8}")
    for n in sorted(set(args.robots)):
        try:
            r = measure(n, args.ticks, args.warm, args.seed)
        except ConfigError as e:
            print(f"{n:>7} refused: {e}")
            continue
        rows.append(r)
        print(f"{r['robots']:>7} {r['arena']:>8.1f} {r['pucks']:>6} {r['homes']:>5} {r['start_s']:>8.2f} "
              f"{r['ms']:>9.3f} {r['rtf']:>12.1f} {r['kb_per_robot']:>9.1f} {r['neighbours']:>10.1f} "
              f"{r['ns_per_pair']:>8.1f}", flush=True)
    if len(rows) >= 2:
        x = np.log([r["robots"] for r in rows])
        y = np.log([r["ms"] for r in rows])
        slope = float(np.polyfit(x, y, 1)[0])
        print(f"log-log slope of ms/tick against robots: {slope:.2f} (1 = linear)")
        by = {r["robots"]: r["ms"] for r in rows}
        pairs = {r["robots"]: r["robots"] * r["neighbours"] for r in rows}
        if 100 in by and 1000 in by:
            print(f"100 -> 1000 robots: {by[1000] / by[100]:.1f}x the cost per tick (target: at most 12x); "
                  f"{pairs[1000] / pairs[100]:.1f}x the robot-neighbour pairs sensed")
        for n, target in ((1000, 10.0), (10000, 100.0)):
            if n in by:
                print(f"{n} robots: {by[n]:.2f} ms a tick (target: at most {target:g} ms)")
    if args.plot and rows:  # the same drawing as scripts/make_doc_figures.py's, of this run
        sys.path.insert(0, str(ROOT / "scripts"))
        from make_doc_figures import draw_scaling

        out = draw_scaling(rows, ROOT / "docs" / "figures" / "scaling.png")
        print(f"figure: {out.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
